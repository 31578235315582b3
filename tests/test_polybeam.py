"""Tests of nonred.instrument.polybeam: the fitted HERA voltage beam, its perturbations, widths and solid angles."""

import numpy as np
import pytest
import scipy.integrate
import xarray as xr
from numpy.polynomial import chebyshev

from nonred.instrument import polybeam as pb
from nonred.instrument.polybeam import (
    FAGNONI19_COEFFS,
    MAX_FREQ_HZ,
    PERTURBATION_LEVELS,
    PolyBeams,
    direction_angles,
    draw_poly_perturbations,
    poly_fwhm_deg,
    poly_omega_p,
    poly_omega_pp,
    poly_voltage,
    width_scale,
)

FREQS = np.array([50e6, 100e6, 150e6, 200e6, 250e6])


def lm_of(za, az):
    return np.sin(za) * np.cos(az), np.sin(za) * np.sin(az)


def beams(n_ant=1, **kw):
    """PolyBeams with every parameter neutral except those given (scalars broadcast to n_ant)."""
    args = {
        "mainlobe_scale": np.ones(n_ant),
        "xstretch": np.ones(n_ant),
        "ystretch": np.ones(n_ant),
        "rotation_deg": np.zeros(n_ant),
        "perturb_coeffs": np.zeros((n_ant, 8)),
    }
    for k, v in kw.items():
        args[k] = np.broadcast_to(v, np.shape(args[k])).copy() if k in args else v
    return PolyBeams(**args)


def sky(n=3000, seed=1):
    rng = np.random.default_rng(seed)
    za = np.arccos(rng.uniform(0.0, 1.0, n))
    az = rng.uniform(0, 2 * np.pi, n)
    return lm_of(za, az)


def test_formula_matches_chebyshev_definition():
    za = np.linspace(0.0, np.pi / 2, 101)
    for f in FREQS:
        s = (f / 1e8) ** -0.6975
        expected = chebyshev.chebval(2 * np.sin(za / s) - 1, FAGNONI19_COEFFS) / chebyshev.chebval(-1, FAGNONI19_COEFFS)
        np.testing.assert_allclose(poly_voltage(za, f, exact=True), expected, rtol=0, atol=1e-15)
    assert MAX_FREQ_HZ == pytest.approx(270.137e6, rel=1e-5)


def test_table_accuracy():
    # the cubic table against chebval on u = theta / s in [0, pi]: max error 2.5e-11 measured
    u = np.concatenate([np.random.default_rng(0).uniform(0, np.pi, 400_000), np.linspace(0, np.pi, 40_001)])
    za, f = u / 2.0, 1e8 * 2.0 ** (-1 / 0.6975)  # s = 1/2 covers u up to pi
    err = np.abs(poly_voltage(za, f) - poly_voltage(za, f, exact=True))
    assert err.max() < 1e-10


def test_unity_at_zenith():
    assert poly_voltage(np.zeros((2, 3)), FREQS).shape == poly_voltage(np.zeros((2, 3)), FREQS, exact=True).shape
    assert poly_voltage(np.zeros((2, 3)), FREQS).shape == (FREQS.size, 2, 3)
    np.testing.assert_array_equal(poly_voltage(0.0, FREQS), 1.0)
    np.testing.assert_array_equal(poly_voltage(0.0, FREQS, exact=True), 1.0)
    kw = dict(mainlobe=0.02, stretch=0.02, rotation="uniform", outlier=0)
    v = draw_poly_perturbations(5, sidelobe=0.0, rng=np.random.default_rng(3), **kw).voltage([0.0], [0.0], FREQS)
    np.testing.assert_array_equal(v, 1.0)
    # hera_sim's sidelobe step is not exactly zero at zenith: w(0) = 6.1e-6, |p| <= 1.5
    v = draw_poly_perturbations(5, sidelobe=0.2, rng=np.random.default_rng(3), **kw).voltage([0.0], [0.0], FREQS)
    w0 = 0.5 * (1 + np.tanh(-0.3 / 0.05))
    assert np.max(np.abs(v - 1.0)) <= 0.2 * 1.5 * w0 + 1e-15


def test_width_scales_as_s():
    s = width_scale(FREQS)
    fw = np.array([poly_fwhm_deg(f) for f in FREQS])
    np.testing.assert_allclose(fw / s, fw[0] / s[0], rtol=1e-10)
    assert poly_fwhm_deg(150e6) == pytest.approx(10.93, abs=0.01)
    # half power at the solved width
    assert poly_voltage(np.radians(fw[2] / 2), FREQS[2], exact=True) ** 2 == pytest.approx(0.5, abs=1e-12)
    # the whole pattern, not only its half-power point: A(s theta, nu) does not depend on nu
    u = np.linspace(0, np.pi / 2 / s.max(), 50)
    vals = np.array([poly_voltage(u * sf, f, exact=True) for f, sf in zip(FREQS, s)])
    np.testing.assert_allclose(vals, np.broadcast_to(vals[0], vals.shape), rtol=0, atol=1e-12)


def test_neutral_parameters_give_fitted_beam_exactly():
    l, m = sky()
    za, _ = direction_angles(l, m)
    ref = poly_voltage(za, FREQS)
    nominal = PolyBeams.nominal(4).voltage(l, m, FREQS)
    assert nominal.shape == (FREQS.size, 4, l.size)
    np.testing.assert_array_equal(nominal, np.broadcast_to(ref[:, None, :], nominal.shape))
    # a rotation without a stretch and a sidelobe scale without coefficients are neutral too
    neutral = beams(4, rotation_deg=[0.0, 30.0, 90.0, 200.0], perturb_scale=0.5).voltage(l, m, FREQS)
    np.testing.assert_array_equal(neutral, nominal)
    zero = draw_poly_perturbations(
        4, mainlobe=0.0, stretch=0.0, rotation=0.0, sidelobe=0.0, outlier=None, rng=np.random.default_rng(5)
    )
    np.testing.assert_array_equal(zero.voltage(l, m, FREQS), nominal)


def test_stretch_along_east_widens_east_west_cut():
    x = 1.2
    za = np.linspace(0.0, 1.0, 200)
    b = beams(xstretch=x)
    for f in (100e6, 180e6):
        ref = poly_voltage(za, f)
        east = b.voltage(*lm_of(x * za, 0.0), [f])[0, 0]
        west = b.voltage(*lm_of(x * za, np.pi), [f])[0, 0]
        north = b.voltage(*lm_of(za, np.pi / 2), [f])[0, 0]
        np.testing.assert_allclose(east, ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(west, ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(north, ref, rtol=0, atol=1e-12)


def test_rotation_of_90_deg_swaps_axes():
    za = np.linspace(0.0, 1.2, 200)
    b0 = beams(xstretch=1.15, ystretch=0.9, rotation_deg=0.0)
    b90 = beams(xstretch=1.15, ystretch=0.9, rotation_deg=90.0)
    f = [150e6]
    east0, north0 = (b0.voltage(*lm_of(za, az), f) for az in (0.0, np.pi / 2))
    east90, north90 = (b90.voltage(*lm_of(za, az), f) for az in (0.0, np.pi / 2))
    np.testing.assert_allclose(north90, east0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(east90, north0, rtol=0, atol=1e-12)
    assert np.max(np.abs(east0 - north0)) > 0.05  # the beam is elliptical indeed


def test_rotation_sense_follows_hera_sim():
    # the xstretch axis lies at azimuth -rotation (hera_sim's X_s = (X cos a - Y sin a) / xstretch)
    za = np.linspace(0.0, 0.5, 50)
    b = beams(xstretch=1.3, rotation_deg=30.0)
    along = b.voltage(*lm_of(1.3 * za, np.radians(-30.0)), [120e6])[0, 0]
    np.testing.assert_allclose(along, poly_voltage(za, 120e6), rtol=0, atol=1e-12)


def test_shrunk_beam_is_clipped_at_the_horizon():
    b = beams(xstretch=0.8)
    v = b.voltage(*lm_of(np.array([np.pi / 2 * 0.8, 1.4, np.pi / 2]), 0.0), [150e6])[0, 0]
    np.testing.assert_allclose(v, poly_voltage(np.pi / 2, 150e6), rtol=0, atol=1e-12)


def test_sidelobe_modulation_small_in_main_lobe():
    rng = np.random.default_rng(7)
    b = draw_poly_perturbations(50, mainlobe=0, stretch=0, rotation=0, sidelobe=0.2, outlier=None, rng=rng)
    za = np.linspace(0.0, 0.1, 200)
    l, m = lm_of(za, rng.uniform(0, 2 * np.pi, za.size))
    v = b.voltage(l, m, FREQS[:4])
    ref = PolyBeams.nominal(50).voltage(l, m, FREQS[:4])
    assert np.max(np.abs(v - ref)) < 1e-4
    # and it does change the sidelobes
    far = lm_of(np.full(10, 1.0), np.linspace(0, 6, 10))
    assert np.max(np.abs(b.voltage(*far, [150e6]) - PolyBeams.nominal(50).voltage(*far, [150e6]))) > 1e-3


def test_sidelobe_series_rescaled_as_hera_sim():
    # on hera_sim's grid of 1000 angles in [0, pi/2] its formula maps p to [-0.5, 1.5]
    rng = np.random.default_rng(11)
    b = beams(3, perturb_coeffs=rng.standard_normal((3, 8)), perturb_scale=0.1)
    scale, zero, active = b._sidelobe_normalisation()
    grid = np.linspace(0, np.pi / 2, 1000)
    p = pb._sidelobe_series(b.perturb_coeffs, np.broadcast_to(grid, (3, grid.size))) * scale[:, None] + zero[:, None]
    np.testing.assert_allclose(p.min(axis=1), -0.5, atol=1e-12)
    np.testing.assert_allclose(p.max(axis=1), 1.5, atol=1e-12)
    assert active.all()
    # the modulation formula: A = A0 (1 + w perturb_scale p) with the step w
    za = np.array([0.2, 0.5, 0.9, 1.3])
    w = 0.5 * (1 + np.tanh((za - 0.3) / 0.05))
    pz = pb._sidelobe_series(b.perturb_coeffs, np.broadcast_to(za, (3, za.size))) * scale[:, None] + zero[:, None]
    expected = poly_voltage(za, 130e6)[None, :] * (1 + w * 0.1 * pz)
    np.testing.assert_allclose(b.voltage(*lm_of(za, 0.4), [130e6])[0], expected, rtol=0, atol=1e-14)


def test_mainlobe_scale_formula():
    za = np.array([0.0, 0.05, 0.1, 0.2, 0.3, 0.6])
    b = beams(mainlobe_scale=1.1)
    sigma = 0.15
    w = 0.5 * (1 + np.tanh((za - 0.3) / 0.05))
    extra = (1 - w) * (np.exp(-0.5 * (za / (1.1 * sigma)) ** 2) - np.exp(-0.5 * (za / sigma) ** 2))
    np.testing.assert_allclose(b.voltage(*lm_of(za, 1.0), [160e6])[0, 0], poly_voltage(za, 160e6) + extra, atol=1e-14)
    # a wider main lobe: more response at 0.1 rad, none added at zenith
    assert extra[0] == 0 and extra[2] > 0.01


def test_omega_p_matches_direct_integral():
    for f in (100e6, 150e6, 200e6):

        def integrand(theta, phi, power):
            return poly_voltage(theta, f, exact=True) ** power * np.sin(theta)

        for power, fn in ((2, poly_omega_p), (4, poly_omega_pp)):
            direct, _ = scipy.integrate.dblquad(
                integrand, 0, 2 * np.pi, 0, np.pi / 2, args=(power,), epsabs=1e-12, epsrel=1e-10
            )
            assert fn(f)[0] == pytest.approx(direct, rel=1e-9)


def test_draws_reproducible_and_distributed():
    kw = dict(mainlobe=0.02, stretch=0.01, rotation=10.0, sidelobe=0.05, outlier=None)
    a = draw_poly_perturbations(20000, rng=np.random.default_rng(42), **kw)
    b = draw_poly_perturbations(20000, rng=np.random.default_rng(42), **kw)
    for k in ("mainlobe_scale", "xstretch", "ystretch", "rotation_deg", "perturb_coeffs"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert np.std(a.mainlobe_scale) == pytest.approx(0.02, rel=0.03)
    assert np.std(a.xstretch) == pytest.approx(0.01, rel=0.03)
    assert np.std(a.rotation_deg) == pytest.approx(10.0, rel=0.03)
    assert np.std(a.perturb_coeffs) == pytest.approx(1.0, rel=0.03)
    assert a.perturb_scale == 0.05
    # each error type's draws do not depend on the others' levels
    c = draw_poly_perturbations(20000, rng=np.random.default_rng(42), **(kw | {"mainlobe": 0.0}))
    np.testing.assert_array_equal(c.xstretch, a.xstretch)
    np.testing.assert_array_equal(c.mainlobe_scale, 1.0)
    u = draw_poly_perturbations(
        1000, mainlobe=0, stretch=0.02, rotation="uniform", sidelobe=0, outlier=7, rng=np.random.default_rng(1)
    )
    assert 0 <= u.rotation_deg.min() and u.rotation_deg.max() < 360 and u.rotation_deg.max() > 350
    assert u.xstretch[7] == u.ystretch[7] == pb.OUTLIER_STRETCH
    np.testing.assert_array_equal(u.perturb_coeffs, 0.0)


def test_levels_are_valid_draw_arguments():
    """Each level of PERTURBATION_LEVELS draws, and the draws are the level times the stream's normals."""
    n_ant = 5
    for level in ("low", "fiducial", "high"):
        kw = {k: v[level] for k, v in PERTURBATION_LEVELS.items()}
        b = draw_poly_perturbations(n_ant, outlier=None, rng=np.random.default_rng(0), **kw)
        # the same stream in draw order: main-lobe scale, x stretch, y stretch, rotation, sidelobe coefficients
        rng = np.random.default_rng(0)
        z_main, z_x, z_y = (rng.standard_normal(n_ant) for _ in range(3))
        rotation = kw["rotation"]
        rot = 360.0 * rng.random(n_ant) if rotation == "uniform" else rotation * rng.standard_normal(n_ant)
        np.testing.assert_allclose(b.mainlobe_scale, 1.0 + kw["mainlobe"] * z_main, rtol=0, atol=1e-15)
        np.testing.assert_allclose(b.xstretch, 1.0 + kw["stretch"] * z_x, rtol=0, atol=1e-15)
        np.testing.assert_allclose(b.ystretch, 1.0 + kw["stretch"] * z_y, rtol=0, atol=1e-15)
        np.testing.assert_allclose(b.rotation_deg, rot, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(b.perturb_coeffs, rng.standard_normal((n_ant, b.perturb_coeffs.shape[1])))
        assert b.perturb_scale == kw["sidelobe"]
    # the high rotation level is uniform over the circle
    assert PERTURBATION_LEVELS["rotation"]["high"] == "uniform"


def test_dataset_round_trip():
    b = draw_poly_perturbations(
        6, mainlobe=0.02, stretch=0.02, rotation="uniform", sidelobe=0.2, outlier=2, rng=np.random.default_rng(9)
    )
    ds = xr.Dataset(**b.to_dataset_vars())
    assert ds["beam_perturb_coeffs"].dims == ("ant", "coeff")
    assert ds["beam_xstretch"].dims == ("ant",)
    assert ds.attrs["beam_perturb_scale"] == 0.2
    assert ds.attrs["beam_mainlobe_width_rad"] == 0.3 and ds.attrs["beam_transition_width_rad"] == 0.05
    back = PolyBeams.from_dataset(ds)
    l, m = sky(200)
    np.testing.assert_array_equal(back.voltage(l, m, FREQS), b.voltage(l, m, FREQS))
    with pytest.raises(ValueError, match="beam_xstretch"):
        PolyBeams.from_dataset(ds.drop_vars("beam_xstretch"))


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="positive"):
        poly_voltage(0.1, -1.0)
    with pytest.raises(ValueError, match="MHz"):
        poly_voltage(0.1, 300e6)
    with pytest.raises(ValueError, match="zenith"):
        poly_voltage(2.0, 150e6)
    with pytest.raises(ValueError, match="shape"):
        PolyBeams(np.ones(3), np.ones(2), np.ones(3), np.zeros(3), np.zeros((3, 8)))
    with pytest.raises(ValueError, match="perturb_coeffs"):
        PolyBeams(np.ones(3), np.ones(3), np.ones(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="xstretch"):
        beams(xstretch=0.0)
    with pytest.raises(ValueError, match="perturb_scale"):
        beams(perturb_scale=1.0)
    with pytest.raises(ValueError, match="1-D"):
        PolyBeams.nominal(2).voltage(np.zeros((2, 2)), np.zeros((2, 2)), [1e8])
    rng = np.random.default_rng(0)
    common = dict(mainlobe=0.0, stretch=0.0, sidelobe=0.0, outlier=None, rng=rng)
    with pytest.raises(ValueError, match="rotation"):
        draw_poly_perturbations(3, rotation="gaussian", **common)
    with pytest.raises(ValueError, match="outlier"):
        draw_poly_perturbations(3, rotation=0.0, **(common | {"outlier": 3}))
    with pytest.raises(ValueError, match="stretch"):
        draw_poly_perturbations(3, rotation=0.0, **(common | {"stretch": -0.1}))
    with pytest.raises(ValueError, match="n_ant"):
        PolyBeams.nominal(0)
    with pytest.raises(ValueError, match="quadrature"):
        poly_omega_p(1e8, n=4)

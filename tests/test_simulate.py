"""Tests of nonred.simulate.visibilities and the figure-2 scatter (nonred.report.plots.visibility)."""

import numpy as np
import pytest
from matplotlib.figure import Figure

from nonred.analyse.metrics import redundancy_scatter
from nonred.calibrate.redcal.model import model_visibilities
from nonred.instrument import gains
from nonred.instrument.antennas import AntennaErrors, draw_antennas, draw_gains
from nonred.instrument.beams import C_LIGHT, power_beam
from nonred.instrument.gains import apply_gains
from nonred.instrument.layout import build_layout
from nonred.names import DEFAULT_LEVELS, ERROR_TYPES, LEVELS, parse_errors
from nonred.report.plots.visibility import fig02_redundancy_scatter
from nonred.simulate.visibilities import simulate_redundant, simulate_scenario, simulate_visibilities

FREQS = np.linspace(140e6, 160e6, 12)
HEX3 = build_layout(3, 14.6, split=False)  # 19 antennas, 30 groups


def random_sky(n_src, freqs, *, seed, max_theta_deg=80.0):
    """Sources spread over a cap of the sky with power-law fluxes (Jy)."""
    rng = np.random.default_rng(seed)
    n = rng.uniform(np.cos(np.radians(max_theta_deg)), 1.0, n_src)
    phi = rng.uniform(0, 2 * np.pi, n_src)
    s = np.sqrt(1 - n**2)
    lmn = np.column_stack([s * np.cos(phi), s * np.sin(phi), n])
    s151 = rng.uniform(15.0, 100.0, n_src)
    alpha = rng.normal(-0.8, 0.2, n_src)
    return lmn, s151 * (freqs[:, None] / 151e6) ** alpha


def sim(layout, freqs, lmn, flux, ants, beam="airy", **kw):
    return simulate_visibilities(
        layout.antpos + ants.dpos,
        freqs,
        lmn,
        flux,
        beam=beam,
        aperture_x=ants.aperture_x,
        aperture_y=ants.aperture_y,
        pointing_l=ants.pointing_l,
        pointing_m=ants.pointing_m,
        ant1=layout.ant1,
        ant2=layout.ant2,
        **kw,
    )


@pytest.mark.parametrize("beam", ["airy", "gaussian"])
def test_zenith_source_gives_unit_visibility(beam):
    lmn = np.array([[0.0, 0.0, 1.0]])
    flux = np.ones((FREQS.size, 1))
    v = sim(HEX3, FREQS, lmn, flux, AntennaErrors.ideal(HEX3.n_ant), beam=beam)
    assert v.shape == (FREQS.size, HEX3.n_bl) and v.dtype == np.complex128
    np.testing.assert_allclose(v, 1.0, rtol=0, atol=1e-12)


def test_source_at_known_direction_has_geometric_phase_and_beam_amplitude():
    l, m = 0.3, -0.2
    lmn = np.array([[l, m, np.sqrt(1 - l * l - m * m)]])
    flux = np.full((FREQS.size, 1), 2.5)
    v = sim(HEX3, FREQS, lmn, flux, AntennaErrors.ideal(HEX3.n_ant))
    b = HEX3.antpos[HEX3.ant2] - HEX3.antpos[HEX3.ant1]
    expected_phase = -2 * np.pi * FREQS[:, None] * (b @ lmn[0])[None, :] / C_LIGHT
    beam = power_beam("airy", l, m, FREQS, a_x=6.0, a_y=6.0)
    np.testing.assert_allclose(v, 2.5 * beam[:, None] * np.exp(1j * expected_phase), rtol=1e-12, atol=0)
    # the phase of one eastward baseline, explicitly: -2 pi nu b_x l / c
    east = np.flatnonzero((np.abs(b[:, 1]) < 1e-9) & (np.abs(b[:, 0] - 14.6) < 1e-9))[0]
    np.testing.assert_allclose(np.angle(v[:, east] * np.exp(2j * np.pi * FREQS * 14.6 * l / C_LIGHT)), 0.0, atol=1e-12)


@pytest.mark.parametrize("beam", ["airy", "gaussian"])
def test_no_errors_groups_are_redundant_and_match_simulate_redundant(beam):
    lmn, flux = random_sky(30, FREQS, seed=1)
    v = sim(HEX3, FREQS, lmn, flux, AntennaErrors.ideal(HEX3.n_ant), beam=beam)
    red = simulate_redundant(HEX3.group_vector, FREQS, lmn, flux, beam=beam)
    assert red.shape == (FREQS.size, HEX3.n_group)
    scale = np.abs(red[:, HEX3.bl_group])
    assert np.all(scale > 1e-3 * np.abs(red).max())  # no accidental near-zero group
    np.testing.assert_array_less(np.abs(v - red[:, HEX3.bl_group]), 1e-12 * scale)


def test_baseline_beam_is_symmetric_and_geometric_mean():
    ants = draw_antennas(HEX3.n_ant, sigmas=parse_errors("fiducial", DEFAULT_LEVELS), seed=3)
    pos = HEX3.antpos + ants.dpos
    kw = dict(
        beam="airy",
        aperture_x=ants.aperture_x,
        aperture_y=ants.aperture_y,
        pointing_l=ants.pointing_l,
        pointing_m=ants.pointing_m,
    )
    lmn, flux = random_sky(1, FREQS, seed=2, max_theta_deg=20.0)
    v12 = simulate_visibilities(pos, FREQS, lmn, flux, ant1=HEX3.ant1, ant2=HEX3.ant2, **kw)
    v21 = simulate_visibilities(pos, FREQS, lmn, flux, ant1=HEX3.ant2, ant2=HEX3.ant1, **kw)
    np.testing.assert_allclose(v21, np.conj(v12), rtol=1e-13, atol=0)
    b_ant = power_beam(
        "airy",
        lmn[:, 0],
        lmn[:, 1],
        FREQS,
        a_x=ants.aperture_x,
        a_y=ants.aperture_y,
        l_pc=ants.pointing_l,
        m_pc=ants.pointing_m,
    )[:, :, 0]
    expected = np.sqrt(b_ant[:, HEX3.ant1] * b_ant[:, HEX3.ant2]) * flux
    np.testing.assert_allclose(np.abs(v12), expected, rtol=1e-12)


def test_gram_product_equals_direct_sum_with_errors():
    layout = build_layout(2, 14.6, split=False)  # 7 antennas
    ants = draw_antennas(layout.n_ant, sigmas={"position": 0.1, "beamsize": 0.5, "pointing": 1.0}, seed=4)
    freqs = np.linspace(140e6, 160e6, 5)
    lmn, flux = random_sky(9, freqs, seed=5)
    v = sim(layout, freqs, lmn, flux, ants, chunk=2)
    pos = layout.antpos + ants.dpos
    ref = np.zeros_like(v)
    for f in range(freqs.size):
        for b in range(layout.n_bl):
            i, j = layout.ant1[b], layout.ant2[b]
            for n in range(lmn.shape[0]):
                bi = power_beam(
                    "airy",
                    lmn[n, 0],
                    lmn[n, 1],
                    freqs[f],
                    a_x=ants.aperture_x[i],
                    a_y=ants.aperture_y[i],
                    l_pc=ants.pointing_l[i],
                    m_pc=ants.pointing_m[i],
                )
                bj = power_beam(
                    "airy",
                    lmn[n, 0],
                    lmn[n, 1],
                    freqs[f],
                    a_x=ants.aperture_x[j],
                    a_y=ants.aperture_y[j],
                    l_pc=ants.pointing_l[j],
                    m_pc=ants.pointing_m[j],
                )
                phase = -2 * np.pi * freqs[f] * np.dot(pos[j] - pos[i], lmn[n]) / C_LIGHT
                ref[f, b] += np.sqrt(bi * bj) * flux[f, n] * np.exp(1j * phase)
    np.testing.assert_allclose(v, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    # and against a vectorised einsum of the same sum
    bm = power_beam(
        "airy",
        lmn[:, 0],
        lmn[:, 1],
        freqs,
        a_x=ants.aperture_x,
        a_y=ants.aperture_y,
        l_pc=ants.pointing_l,
        m_pc=ants.pointing_m,
    )
    bij = np.sqrt(bm[:, layout.ant1] * bm[:, layout.ant2])
    fr = np.exp(-2j * np.pi * freqs[:, None, None] * ((pos[layout.ant2] - pos[layout.ant1]) @ lmn.T) / C_LIGHT)
    np.testing.assert_allclose(v, np.einsum("fbn,fn->fb", bij * fr, flux), rtol=0, atol=1e-12 * np.abs(ref).max())


def test_chunking_does_not_change_the_result():
    ants = draw_antennas(HEX3.n_ant, sigmas=parse_errors("fiducial", DEFAULT_LEVELS), seed=6)
    lmn, flux = random_sky(20, FREQS, seed=7)
    ref = sim(HEX3, FREQS, lmn, flux, ants, chunk=FREQS.size)
    scale = np.abs(ref).max()
    for chunk in (1, 5, 7, 100):
        np.testing.assert_allclose(sim(HEX3, FREQS, lmn, flux, ants, chunk=chunk), ref, rtol=0, atol=1e-14 * scale)
    red = simulate_redundant(HEX3.group_vector, FREQS, lmn, flux, beam="airy", chunk=FREQS.size)
    np.testing.assert_allclose(
        simulate_redundant(HEX3.group_vector, FREQS, lmn, flux, beam="airy", chunk=3), red, rtol=0, atol=1e-14 * scale
    )


def test_apply_gains():
    rng = np.random.default_rng(8)
    vis = rng.normal(size=(4, HEX3.n_bl)) + 1j * rng.normal(size=(4, HEX3.n_bl))
    g = draw_gains(FREQS[:4], HEX3.n_ant, seed=1)
    out = apply_gains(vis, g, HEX3.ant1, HEX3.ant2)
    for b in (0, 17, HEX3.n_bl - 1):
        i, j = HEX3.ant1[b], HEX3.ant2[b]
        np.testing.assert_allclose(out[:, b], g[:, i] * np.conj(g[:, j]) * vis[:, b], rtol=1e-15)
    with pytest.raises(ValueError, match="n_freq"):
        apply_gains(vis, g[:3], HEX3.ant1, HEX3.ant2)
    with pytest.raises(ValueError, match="ant1 and ant2"):
        apply_gains(vis, g, HEX3.ant1[:-1], HEX3.ant2)


def test_one_gain_application():
    """The simulator and redcal's model apply the gains with the one function, bit for bit."""
    assert apply_gains is gains.apply_gains
    rng = np.random.default_rng(9)
    g = draw_gains(FREQS[:3], HEX3.n_ant, seed=2)
    v = rng.normal(size=(3, HEX3.n_group)) + 1j * rng.normal(size=(3, HEX3.n_group))
    oriented = np.where(HEX3.bl_sign < 0, np.conj(v[:, HEX3.bl_group]), v[:, HEX3.bl_group])
    model = model_visibilities(g, v, ant1=HEX3.ant1, ant2=HEX3.ant2, bl_group=HEX3.bl_group, bl_sign=HEX3.bl_sign)
    np.testing.assert_array_equal(model, apply_gains(oriented, g, HEX3.ant1, HEX3.ant2))


def test_scenario_dataset_contract():
    lmn, flux = random_sky(10, FREQS, seed=9)
    ants = draw_antennas(HEX3.n_ant, sigmas=parse_errors("fiducial", DEFAULT_LEVELS), seed=1)
    gains = draw_gains(FREQS, HEX3.n_ant, seed=1)
    ds = simulate_scenario(HEX3, freqs=FREQS, lmn=lmn, flux=flux, beam="airy", antennas=ants, gains=gains)
    expected = {
        "vis_true": (("freq", "bl"), "Jy"),
        "vis_redundant": (("freq", "group"), "Jy"),
        "vis_obs": (("freq", "bl"), "Jy"),
        "gain_true": (("freq", "ant"), "1"),
        "antpos_true": (("ant", "enu"), "m"),
        "aperture_x": (("ant",), "m"),
        "aperture_y": (("ant",), "m"),
        "pointing_l": (("ant",), "1"),
        "pointing_m": (("ant",), "1"),
        "source_lmn": (("source", "lmn"), "1"),
        "source_flux": (("freq", "source"), "Jy"),
        "source_kind": (("source",), "1"),
        "ant1": (("bl",), "1"),
        "ant2": (("bl",), "1"),
        "bl_group": (("bl",), "1"),
        "bl_sign": (("bl",), "1"),
    }
    assert set(ds.data_vars) == set(expected)
    for name, (dims, units) in expected.items():
        assert ds[name].dims == dims, name
        assert ds[name].attrs["units"] == units, name
    for name in ds.variables:
        assert "units" in ds[name].attrs, name
    assert ds.sizes == {"freq": 12, "bl": HEX3.n_bl, "ant": 19, "group": 30, "enu": 3, "source": 10, "lmn": 3}
    np.testing.assert_array_equal(ds["freq"].values, FREQS)
    assert ds["freq"].attrs["units"] == "Hz"
    assert ds["vis_true"].dtype == np.complex128
    np.testing.assert_array_equal(ds["vis_obs"].values, apply_gains(ds["vis_true"].values, gains, HEX3.ant1, HEX3.ant2))
    np.testing.assert_array_equal(ds["antpos_true"].values, HEX3.antpos + ants.dpos)
    np.testing.assert_array_equal(
        ds["vis_redundant"].values, simulate_redundant(HEX3.group_vector, FREQS, lmn, flux, beam="airy")
    )


def test_position_errors_change_vis_true_not_groups():
    lmn, flux = random_sky(10, FREQS, seed=10)
    gains = draw_gains(FREQS, HEX3.n_ant, seed=1)
    kw = dict(freqs=FREQS, lmn=lmn, flux=flux, beam="airy", gains=gains)
    ds0 = simulate_scenario(HEX3, antennas=draw_antennas(19, sigmas=parse_errors("none", DEFAULT_LEVELS), seed=1), **kw)
    ds1 = simulate_scenario(
        HEX3, antennas=draw_antennas(19, sigmas=parse_errors("position-fiducial", DEFAULT_LEVELS), seed=1), **kw
    )
    np.testing.assert_array_equal(ds1["bl_group"].values, HEX3.bl_group)
    np.testing.assert_array_equal(ds1["vis_redundant"].values, ds0["vis_redundant"].values)
    rel = np.abs(ds1["vis_true"].values - ds0["vis_true"].values) / np.abs(ds0["vis_true"].values)
    assert np.median(rel) > 1e-3
    red = ds0["vis_redundant"].values[:, HEX3.bl_group]
    np.testing.assert_array_less(np.abs(ds0["vis_true"].values - red), 1e-12 * np.abs(red))


def test_negative_bl_sign_measures_conjugate():
    # Antennas listed north to south: x[ant2] - x[ant1] points south, opposite
    # to the canonical (northward) group vectors, so bl_sign is -1.
    pos = HEX3.antpos[::-1].copy()
    layout = build_layout(3, 14.6, antpos=pos)
    assert np.any(layout.bl_sign < 0)
    lmn, flux = random_sky(8, FREQS, seed=11)
    ds = simulate_scenario(
        layout,
        freqs=FREQS,
        lmn=lmn,
        flux=flux,
        beam="airy",
        antennas=AntennaErrors.ideal(layout.n_ant),
        gains=np.ones((FREQS.size, layout.n_ant), complex),
    )
    red = ds["vis_redundant"].values[:, layout.bl_group]
    expected = np.where(layout.bl_sign[None, :] < 0, np.conj(red), red)
    np.testing.assert_allclose(ds["vis_true"].values, expected, rtol=1e-12)
    assert np.max(redundancy_scatter(ds, 0)) < 1e-12


def test_bad_sky_and_options_raise():
    ants = AntennaErrors.ideal(HEX3.n_ant)
    flux = np.ones((FREQS.size, 1))
    with pytest.raises(ValueError, match="below the horizon"):
        sim(HEX3, FREQS, np.array([[1.0, 0.0, 0.0]]), flux, ants)
    with pytest.raises(ValueError, match="below the horizon"):
        sim(HEX3, FREQS, np.array([[0.0, 0.6, -0.8]]), flux, ants)
    with pytest.raises(ValueError, match="unit vectors"):
        sim(HEX3, FREQS, np.array([[0.1, 0.0, 0.9]]), flux, ants)
    with pytest.raises(ValueError, match="flux must have shape"):
        sim(HEX3, FREQS, np.array([[0.0, 0.0, 1.0]]), flux[:3], ants)
    with pytest.raises(ValueError, match="non-negative"):
        sim(HEX3, FREQS, np.array([[0.0, 0.0, 1.0]]), -flux, ants)
    with pytest.raises(ValueError, match="unknown beam kind"):
        sim(HEX3, FREQS, np.array([[0.0, 0.0, 1.0]]), flux, ants, beam="dipole")
    with pytest.raises(ValueError, match="chunk"):
        sim(HEX3, FREQS, np.array([[0.0, 0.0, 1.0]]), flux, ants, chunk=0)
    with pytest.raises(ValueError, match="antennas describe 7"):
        simulate_scenario(
            HEX3,
            freqs=FREQS,
            lmn=np.array([[0.0, 0.0, 1.0]]),
            flux=flux,
            beam="airy",
            antennas=AntennaErrors.ideal(7),
            gains=np.ones((FREQS.size, 19)),
        )


def _scatter_dataset(layout, errors, seed=1, freqs=FREQS, sigmas=None):
    lmn, flux = random_sky(15, freqs, seed=12)
    sig = parse_errors(errors, DEFAULT_LEVELS) if sigmas is None else sigmas
    return simulate_scenario(
        layout,
        freqs=freqs,
        lmn=lmn,
        flux=flux,
        beam="airy",
        antennas=draw_antennas(layout.n_ant, sigmas=sig, seed=seed),
        gains=draw_gains(freqs, layout.n_ant, seed=seed),
    )


def test_redundancy_scatter_zero_without_errors_and_linear_in_small_errors():
    layout = build_layout(4, 14.6)  # 33 antennas, group 0 has 22 baselines
    r0 = redundancy_scatter(_scatter_dataset(layout, "none"), 0)
    assert r0.shape == (FREQS.size,)
    assert np.max(r0) < 1e-12
    tiny = {"position": 1e-5, "beamsize": 0.0, "pointing": 0.0}
    r1 = redundancy_scatter(_scatter_dataset(layout, "", sigmas=tiny), 0)
    r2 = redundancy_scatter(_scatter_dataset(layout, "", sigmas={**tiny, "position": 2e-5}), 0)
    assert np.all(r1 > 1e-7)
    np.testing.assert_allclose(r2 / r1, 2.0, rtol=1e-3)
    # the reference value: the rms deviation from the group mean over |V_red|
    ds = _scatter_dataset(layout, "pointing-fiducial")
    members = np.flatnonzero(layout.bl_group == 0)
    v = ds["vis_true"].values[:, members]
    expected = np.sqrt(np.mean(np.abs(v - v.mean(axis=1, keepdims=True)) ** 2, axis=1))
    np.testing.assert_allclose(
        redundancy_scatter(ds, 0), expected / np.abs(ds["vis_redundant"].values[:, 0]), rtol=1e-12
    )
    with pytest.raises(ValueError, match="group must lie"):
        redundancy_scatter(ds, layout.n_group)


def test_fig02_builds_three_log_panels():
    layout = build_layout(2, 14.6, split=False)
    freqs = np.linspace(140e6, 160e6, 6)
    datasets = {(t, lv): _scatter_dataset(layout, f"{t}-{lv}", freqs=freqs) for t in ERROR_TYPES for lv in LEVELS}
    fig = fig02_redundancy_scatter(datasets, group=0)
    assert isinstance(fig, Figure)
    axes = fig.axes
    assert len(axes) == 3
    for ax in axes:
        assert ax.get_yscale() == "log"
        assert len(ax.get_lines()) == 3
        np.testing.assert_allclose(ax.get_lines()[0].get_xdata(), freqs / 1e6)
    np.testing.assert_allclose(
        axes[1].get_lines()[2].get_ydata(), redundancy_scatter(datasets[("beamsize", "high")], 0)
    )
    with pytest.raises(ValueError, match="unknown"):
        fig02_redundancy_scatter({("tilt", "low"): datasets[("position", "low")]}, group=0)


def test_voltage_baseline_beam_keeps_the_sign_of_sidelobes():
    """A_i A_j equals sqrt(B_i B_j) where both beams share a sign, and differs only in sign elsewhere."""
    from nonred.instrument.beams import power_beam, voltage_beam
    from nonred.simulate.visibilities import simulate_visibilities

    freqs = np.array([150e6])
    # one source between the first nulls of a 6.0 m and a 6.6 m Airy beam
    # (first null at k a sin(theta) = 3.8317): A has opposite signs there
    k = 2 * np.pi * freqs[0] / 299792458.0
    s = 3.8317 / (k * 6.3)
    lmn = np.array([[s, 0.0, np.sqrt(1 - s * s)]])
    flux = np.ones((1, 1))
    antpos = np.array([[0.0, 0.0, 0.0], [14.6, 0.0, 0.0]])
    kw = dict(
        beam="airy",
        aperture_x=np.array([6.0, 6.6]),
        aperture_y=np.array([6.0, 6.6]),
        pointing_l=np.zeros(2),
        pointing_m=np.zeros(2),
        ant1=np.array([0]),
        ant2=np.array([1]),
    )
    v_pow = simulate_visibilities(antpos, freqs, lmn, flux, **kw)
    v_volt = simulate_visibilities(antpos, freqs, lmn, flux, baseline_beam="voltage", **kw)
    a = voltage_beam("airy", lmn[:, 0], lmn[:, 1], freqs, a_x=np.array([6.0, 6.6]), a_y=np.array([6.0, 6.6]))
    assert a[0, 0, 0] * a[0, 1, 0] < 0
    np.testing.assert_allclose(v_volt, -v_pow, rtol=1e-12)
    b = power_beam("airy", lmn[:, 0], lmn[:, 1], freqs, a_x=6.0, a_y=6.0)
    np.testing.assert_allclose(voltage_beam("airy", lmn[:, 0], lmn[:, 1], freqs, a_x=6.0, a_y=6.0) ** 2, b, rtol=1e-12)
    # identical beams: both forms agree exactly
    same = dict(kw, aperture_x=np.array([6.0, 6.0]), aperture_y=np.array([6.0, 6.0]))
    np.testing.assert_allclose(
        simulate_visibilities(antpos, freqs, lmn, flux, baseline_beam="voltage", **same),
        simulate_visibilities(antpos, freqs, lmn, flux, **same),
        rtol=1e-12,
    )
    with pytest.raises(ValueError, match="baseline_beam"):
        simulate_visibilities(antpos, freqs, lmn, flux, baseline_beam="amplitude", **kw)


# ---------------------------------------------------------------- thermal noise
def _scenario(**kw):
    lmn, flux = random_sky(10, FREQS, seed=9)
    ants = draw_antennas(HEX3.n_ant, sigmas=parse_errors("fiducial", DEFAULT_LEVELS), seed=1)
    gains = draw_gains(FREQS, HEX3.n_ant, seed=1)
    return simulate_scenario(HEX3, freqs=FREQS, lmn=lmn, flux=flux, beam="airy", antennas=ants, gains=gains, **kw)


def test_default_scenario_is_noise_free_and_unchanged():
    ds = _scenario()
    # the attributes of the noise-free file: the earlier three, plus the noise ones at 0
    assert ds.attrs == {
        "beam": "airy",
        "nominal_aperture_m": 6.0,
        "baseline_beam": "sqrt_power",
        "noise_std": 0.0,
        "noise_sefd_jy": 0.0,
        "noise_integration_s": 0.0,
    }
    np.testing.assert_array_equal(
        ds["vis_obs"].values, apply_gains(ds["vis_true"].values, ds["gain_true"].values, HEX3.ant1, HEX3.ant2)
    )
    assert ds["vis_obs"].attrs == {"units": "Jy", "long_name": "g_i conj(g_j) vis_true"}
    # explicit zero noise draws nothing and changes nothing
    assert _scenario(noise_std=0.0, rng=np.random.default_rng(1)).identical(ds)


def test_noise_goes_into_vis_obs_only():
    from nonred.instrument.noise import noise_rng, noise_std

    clean = _scenario()
    n = noise_std(sefd_jy=11_000.0, channel_width_hz=FREQS[1] - FREQS[0], integration_s=100.0)
    noisy = _scenario(noise_std=n, rng=noise_rng(1), noise_sefd_jy=11_000.0, noise_integration_s=100.0)
    for name in clean.data_vars:
        if name != "vis_obs":
            np.testing.assert_array_equal(noisy[name].values, clean[name].values, err_msg=name)
    diff = noisy["vis_obs"].values - clean["vis_obs"].values
    # exactly the deviates of the noise stream, real parts then imaginary parts
    z = noise_rng(1).standard_normal((2,) + diff.shape)
    np.testing.assert_allclose(diff, n * (z[0] + 1j * z[1]), rtol=0, atol=1e-12 * np.abs(clean["vis_obs"]).max())
    assert noisy.attrs["noise_std"] == n
    assert noisy.attrs["noise_sefd_jy"] == 11_000.0 and noisy.attrs["noise_integration_s"] == 100.0
    assert noisy["vis_obs"].attrs["long_name"].endswith("+ noise")


def test_noise_options_are_checked():
    with pytest.raises(ValueError, match="needs rng"):
        _scenario(noise_std=0.1)
    with pytest.raises(ValueError, match="non-negative"):
        _scenario(noise_std=-0.1, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="scalar"):
        _scenario(noise_std=np.ones(3), rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="does not follow from noise_sefd_jy"):
        _scenario(noise_std=0.1, rng=np.random.default_rng(0), noise_sefd_jy=1e4, noise_integration_s=10.0)


def _full_product(antpos, freqs, lmn, flux, beams, ant1, ant2):
    """Reference: Z Z^H with every source at once by a plain (zgemm) matmul, exact Bessel beams."""
    amp = beams.voltage(lmn[:, 0], lmn[:, 1], freqs)
    z = amp * np.sqrt(flux)[:, None, :] * np.exp(2j * np.pi * freqs[:, None, None] * (antpos @ lmn.T) / C_LIGHT)
    gram = z @ np.conj(np.swapaxes(z, 1, 2))
    return gram[:, ant1, ant2]


@pytest.mark.parametrize("baseline", ["sqrt_power", "voltage"])
def test_chunked_hermitian_product_matches_the_full_product(baseline):
    from nonred.instrument.beams import AnalyticBeams

    ants = draw_antennas(HEX3.n_ant, sigmas=parse_errors("fiducialx5", DEFAULT_LEVELS), seed=21)
    lmn, flux = random_sky(300, FREQS, seed=22, max_theta_deg=89.0)
    pos = HEX3.antpos + ants.dpos
    kw = dict(a_x=ants.aperture_x, a_y=ants.aperture_y, l_pc=ants.pointing_l, m_pc=ants.pointing_m, baseline=baseline)
    exact = AnalyticBeams("airy", tabulated=False, **kw)
    ref = _full_product(pos, FREQS, lmn, flux, exact, HEX3.ant1, HEX3.ant2)
    scale = np.abs(ref).max()
    for source_chunk, chunk in ((300, 12), (7, 5), (64, 1)):
        v = simulate_visibilities(
            pos,
            FREQS,
            lmn,
            flux,
            beams=AnalyticBeams("airy", **kw),
            ant1=HEX3.ant1,
            ant2=HEX3.ant2,
            source_chunk=source_chunk,
            chunk=chunk,
        )
        np.testing.assert_allclose(v, ref, rtol=0, atol=1e-12 * scale)
    # both orientations of a baseline, and the autocorrelations, from the one triangle
    a1 = np.array([0, 5, 3, 3])
    a2 = np.array([5, 0, 3, 7])
    v = simulate_visibilities(pos, FREQS, lmn, flux, beams=exact, ant1=a1, ant2=a2)
    np.testing.assert_allclose(v, _full_product(pos, FREQS, lmn, flux, exact, a1, a2), rtol=0, atol=1e-12 * scale)
    # a non-uniform grid takes the direct fringe
    freqs = np.array([140e6, 141e6, 150e6, 159.5e6])
    v = simulate_visibilities(pos, freqs, lmn, flux[:4], beams=exact, ant1=HEX3.ant1, ant2=HEX3.ant2)
    ref4 = _full_product(pos, freqs, lmn, flux[:4], exact, HEX3.ant1, HEX3.ant2)
    np.testing.assert_allclose(v, ref4, rtol=0, atol=1e-12 * scale)


def test_single_precision_error_is_below_its_stated_bound():
    """Single precision: error below 3e-6 of the largest |V| (measured ~5e-7 on the full HERA core)."""
    ants = draw_antennas(HEX3.n_ant, sigmas=parse_errors("fiducial", DEFAULT_LEVELS), seed=23)
    lmn, flux = random_sky(2000, FREQS, seed=24, max_theta_deg=89.0)
    ref = sim(HEX3, FREQS, lmn, flux, ants)
    single = sim(HEX3, FREQS, lmn, flux, ants, precision="single")
    err = np.abs(single - ref).max() / np.abs(ref).max()
    assert 1e-10 < err < 3e-6


def test_beams_object_reproduces_the_classic_keywords_and_is_checked():
    from nonred.instrument.beams import AnalyticBeams

    ants = draw_antennas(HEX3.n_ant, sigmas=parse_errors("fiducial", DEFAULT_LEVELS), seed=25)
    lmn, flux = random_sky(30, FREQS, seed=26)
    kw = dict(a_x=ants.aperture_x, a_y=ants.aperture_y, l_pc=ants.pointing_l, m_pc=ants.pointing_m)
    for beam in ("airy", "gaussian"):
        for baseline in ("sqrt_power", "voltage"):
            old = sim(HEX3, FREQS, lmn, flux, ants, beam=beam, baseline_beam=baseline)
            new = simulate_visibilities(
                HEX3.antpos + ants.dpos,
                FREQS,
                lmn,
                flux,
                beams=AnalyticBeams(beam, baseline=baseline, **kw),
                ant1=HEX3.ant1,
                ant2=HEX3.ant2,
            )
            np.testing.assert_array_equal(new, old)
    with pytest.raises(ValueError, match="not both"):
        sim(HEX3, FREQS, lmn, flux, ants, beams=AnalyticBeams("airy", **kw))

    class Wrong:
        def voltage(self, l, m, freqs):
            return np.ones((freqs.size, 3, l.size))

    with pytest.raises(ValueError, match="beams.voltage returned shape"):
        simulate_visibilities(HEX3.antpos, FREQS, lmn, flux, beams=Wrong(), ant1=HEX3.ant1, ant2=HEX3.ant2)
    with pytest.raises(ValueError, match="precision"):
        sim(HEX3, FREQS, lmn, flux, ants, precision="half")
    with pytest.raises(ValueError, match="source_chunk"):
        sim(HEX3, FREQS, lmn, flux, ants, source_chunk=0)

"""Tests of nonred.instrument.beams: Airy and Gaussian power beams, widths and solid angles."""

import numpy as np
import pytest
import scipy.integrate
import scipy.special

from nonred.instrument.beams import (
    C_LIGHT,
    airy_power,
    aperture_for_fwhm,
    fwhm_deg,
    gaussian_power,
    half_power_argument,
    omega_p,
    omega_pp,
    power_beam,
)

FREQS = np.array([140e6, 150e6, 160e6])


def k_of(freq):
    return 2.0 * np.pi * freq / C_LIGHT


def test_half_power_argument():
    xh = half_power_argument()
    assert xh == pytest.approx(1.61634, abs=1e-5)
    # B at x_h (a = 1/k so that x = l) is one half
    f = 150e6
    b = airy_power(xh, 0.0, f, a_x=1.0 / k_of(f), a_y=1.0 / k_of(f))
    assert b == pytest.approx(0.5, abs=1e-13)


def test_airy_unity_at_centre_and_continuous_limit():
    b0 = airy_power(0.0, 0.0, FREQS, a_x=6.0, a_y=6.0)
    np.testing.assert_array_equal(b0, 1.0)
    # Just off the centre, the series 1 - x^2/4 of [2 J1(x)/x]^2 holds
    l = 1e-7
    x = k_of(FREQS) * 6.0 * l
    np.testing.assert_allclose(airy_power(l, 0.0, FREQS, a_x=6.0, a_y=6.0), 1.0 - x**2 / 4.0, rtol=0, atol=1e-15)


def test_airy_formula_and_first_null():
    f = 150e6
    l = np.linspace(0.01, 0.9, 50)
    x = k_of(f) * 6.0 * l
    expected = (2.0 * scipy.special.j1(x) / x) ** 2
    # near the sidelobe nulls round-off in k*rho is amplified, hence 1e-12
    np.testing.assert_allclose(airy_power(l, 0.0, f, a_x=6.0, a_y=6.0), expected, rtol=1e-12, atol=1e-20)
    null = scipy.special.jn_zeros(1, 1)[0] / (k_of(f) * 6.0)
    assert airy_power(null, 0.0, f, a_x=6.0, a_y=6.0) < 1e-25


def test_airy_fwhm_matches_paper():
    fw = fwhm_deg("airy", 150e6, aperture=6.0)
    assert fw == pytest.approx(9.8, abs=0.05)
    # the rounded relation 1.03 c / (2 a nu)
    assert fw == pytest.approx(np.degrees(1.03 * C_LIGHT / (2 * 6.0 * 150e6)), abs=0.01)
    # B is one half at the solved width
    half = np.sin(np.radians(fw / 2.0))
    assert airy_power(half, 0.0, 150e6, a_x=6.0, a_y=6.0) == pytest.approx(0.5, abs=1e-10)


def test_gaussian_has_same_fwhm_and_chromaticity():
    for f in FREQS:
        assert fwhm_deg("gaussian", f) == pytest.approx(fwhm_deg("airy", f), abs=1e-8)
    # width scales as 1/nu: nu sin(FWHM/2) is constant
    s = [f * np.sin(np.radians(fwhm_deg("gaussian", f)) / 2.0) for f in FREQS]
    np.testing.assert_allclose(s, s[0], rtol=1e-10)
    # and it is a Gaussian in the scaled offset
    f = 150e6
    l = np.linspace(0.0, 0.5, 40)
    x = k_of(f) * 6.0 * l
    expected = np.exp(-np.log(2.0) * (x / half_power_argument()) ** 2)
    np.testing.assert_allclose(gaussian_power(l, 0.0, f, a_x=6.0, a_y=6.0), expected, rtol=1e-14)
    # the wings are far lower than the Airy sidelobes
    assert gaussian_power(0.8, 0.0, f, a_x=6.0, a_y=6.0) < 1e-20 < airy_power(0.8, 0.0, f, a_x=6.0, a_y=6.0)


@pytest.mark.parametrize("kind", ["airy", "gaussian"])
def test_aperture_for_fwhm_inverts_fwhm(kind):
    for a in (3.0, 6.0, 7.5):
        for f in (120e6, 150e6, 180e6):
            assert aperture_for_fwhm(kind, fwhm_deg(kind, f, aperture=a), f) == pytest.approx(a, rel=1e-10)
    arr = aperture_for_fwhm(kind, np.array([9.0, 10.0]), 150e6)
    assert arr.shape == (2,) and arr[0] > arr[1]


@pytest.mark.parametrize("kind", ["airy", "gaussian"])
def test_pointed_beam_peaks_at_its_offset(kind):
    f = 150e6
    lpc, mpc = np.sin(np.radians(1.3)), np.sin(np.radians(-0.7))
    assert power_beam(kind, lpc, mpc, f, a_x=6.0, a_y=6.0, l_pc=lpc, m_pc=mpc) == 1.0
    step = 1e-4
    grid = np.arange(-40, 41) * step
    ll, mm = np.meshgrid(lpc + grid, mpc + grid, indexing="ij")
    b = power_beam(kind, ll, mm, f, a_x=6.0, a_y=5.0, l_pc=lpc, m_pc=mpc)
    i, j = np.unravel_index(np.argmax(b), b.shape)
    assert (i, j) == (40, 40)
    # symmetric about the pointing centre
    np.testing.assert_allclose(b, b[::-1, ::-1], rtol=1e-12)
    # zenith response drops for a pointed beam
    assert power_beam(kind, 0.0, 0.0, f, a_x=6.0, a_y=6.0, l_pc=lpc, m_pc=mpc) < 0.99


@pytest.mark.parametrize(
    "func",
    [
        airy_power,
        gaussian_power,
        lambda *a, **k: power_beam("airy", *a, **k),
        lambda *a, **k: power_beam("gaussian", *a, **k),
    ],
)
def test_elliptical_half_power_points(func):
    f = 150e6
    ax, ay = 6.3, 5.7
    xh = half_power_argument()
    bl = func(xh / (k_of(f) * ax), 0.0, f, a_x=ax, a_y=ay)
    bm = func(0.0, xh / (k_of(f) * ay), f, a_x=ax, a_y=ay)
    assert bl == pytest.approx(0.5, abs=1e-13)
    assert bm == pytest.approx(0.5, abs=1e-13)


def test_broadcast_shape_freq_antenna_source():
    rng = np.random.default_rng(3)
    l = rng.uniform(-0.3, 0.3, 7)
    m = rng.uniform(-0.3, 0.3, 7)
    ax = rng.uniform(5.8, 6.2, 4)
    b = airy_power(l, m, FREQS, a_x=ax, a_y=6.0, l_pc=np.zeros(4), m_pc=0.01)
    assert b.shape == (3, 4, 7)
    # one element against the scalar call
    assert b[1, 2, 5] == pytest.approx(
        float(airy_power(l[5], m[5], FREQS[1], a_x=ax[2], a_y=6.0, l_pc=0.0, m_pc=0.01)), rel=1e-15
    )
    assert airy_power(l, m, FREQS, a_x=6.0, a_y=6.0).shape == (3, 7)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="unknown beam kind 'cosine'"):
        power_beam("cosine", 0.0, 0.0, 150e6, a_x=6.0, a_y=6.0)
    with pytest.raises(ValueError, match="aperture"):
        airy_power(0.0, 0.0, 150e6, a_x=-6.0, a_y=6.0)
    with pytest.raises(ValueError, match="frequencies"):
        airy_power(0.0, 0.0, -1.0, a_x=6.0, a_y=6.0)
    with pytest.raises(ValueError, match="FWHM"):
        aperture_for_fwhm("airy", 0.0, 150e6)
    with pytest.raises(ValueError, match="half-power"):
        fwhm_deg("airy", 1e6, aperture=1.0)
    with pytest.raises(ValueError, match="unknown beam kind"):
        omega_p("tophat", FREQS)


def _gauss_sigma(freqs, a=6.0):
    """Width in sin(theta) of the Gaussian beam: B = exp(-s^2 / (2 sigma^2))."""
    return half_power_argument() / (k_of(freqs) * a * np.sqrt(2.0 * np.log(2.0)))


def test_gaussian_solid_angles_against_analytic():
    # With s = sin(theta), ds = cos(theta) d(theta), the hemisphere integral of
    # exp(-s^2/(2 sigma^2)) is 2 pi sqrt(2) sigma D(1/(sqrt(2) sigma)), D = Dawson.
    sig = _gauss_sigma(FREQS)
    exp_p = 2.0 * np.pi * np.sqrt(2.0) * sig * scipy.special.dawsn(1.0 / (np.sqrt(2.0) * sig))
    exp_pp = 2.0 * np.pi * sig * scipy.special.dawsn(1.0 / sig)
    np.testing.assert_allclose(omega_p("gaussian", FREQS), exp_p, rtol=1e-10)
    np.testing.assert_allclose(omega_pp("gaussian", FREQS), exp_pp, rtol=1e-10)
    # narrow-beam (flat-sky) limits 2 pi sigma^2 and pi sigma^2, good to ~1 % here
    np.testing.assert_allclose(omega_p("gaussian", FREQS), 2 * np.pi * sig**2, rtol=0.01)
    np.testing.assert_allclose(omega_pp("gaussian", FREQS), np.pi * sig**2, rtol=0.01)


def test_airy_solid_angles_against_adaptive_quadrature():
    for f in (140e6, 160e6):

        def integrand(theta, power):
            return float(airy_power(np.sin(theta), 0.0, f, a_x=6.0, a_y=6.0)) ** power * np.sin(theta)

        ref_p = 2 * np.pi * scipy.integrate.quad(integrand, 0, np.pi / 2, args=(1,), limit=400, epsabs=1e-14)[0]
        ref_pp = 2 * np.pi * scipy.integrate.quad(integrand, 0, np.pi / 2, args=(2,), limit=400, epsabs=1e-14)[0]
        assert omega_p("airy", f)[0] == pytest.approx(ref_p, rel=1e-9)
        assert omega_pp("airy", f)[0] == pytest.approx(ref_pp, rel=1e-9)
    # Airy solid angle is close to lambda^2 / (pi a^2) (the flat-sky value), within 1 %
    lam = C_LIGHT / FREQS
    np.testing.assert_allclose(omega_p("airy", FREQS), lam**2 / (np.pi * 36.0), rtol=0.01)


def test_solid_angle_dense_2d_grid():
    # Independent check of the polar reduction: a midpoint rule on a fine
    # (l, m) grid of the disc, dOmega = dl dm / n, for a Gaussian beam whose
    # integrand vanishes long before the horizon singularity.
    f = 150e6
    h = 2.0e-3
    g = (np.arange(-200, 200) + 0.5) * h  # |l|, |m| < 0.4
    ll, mm = np.meshgrid(g, g, indexing="ij")
    n = np.sqrt(1.0 - ll**2 - mm**2)
    b = gaussian_power(ll, mm, f, a_x=6.0, a_y=6.0)
    assert np.sum(b**2 / n) * h * h == pytest.approx(omega_pp("gaussian", f)[0], rel=1e-6)


@pytest.mark.parametrize("kind", ["airy", "gaussian"])
@pytest.mark.parametrize("baseline", ["sqrt_power", "voltage"])
def test_tabulated_beams_match_the_exact_profile_to_rounding(kind, baseline):
    """Cubic Hermite table (h = 2^-10): below 2e-15 absolute of the exact pattern, sidelobes included."""
    from nonred.instrument.beams import AnalyticBeams

    rng = np.random.default_rng(8)
    n_ant = 9
    kw = dict(
        a_x=rng.normal(6.0, 0.2, n_ant),
        a_y=rng.normal(6.0, 0.2, n_ant),
        l_pc=rng.normal(0.0, 0.02, n_ant),
        m_pc=rng.normal(0.0, 0.02, n_ant),
        baseline=baseline,
    )
    theta = np.arccos(rng.uniform(0.0, 1.0, 3000))
    phi = rng.uniform(0.0, 2 * np.pi, 3000)
    l, m = np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi)
    freqs = np.linspace(100e6, 200e6, 7)
    got = AnalyticBeams(kind, **kw).voltage(l, m, freqs)
    exact = AnalyticBeams(kind, tabulated=False, **kw).voltage(l, m, freqs)
    assert got.shape == (7, n_ant, 3000)
    np.testing.assert_allclose(got, exact, rtol=0, atol=2e-15)
    if baseline == "voltage" and kind == "airy":
        assert got.min() < -0.01  # signed sidelobes
    zenith = AnalyticBeams(kind, a_x=np.full(2, 6.0), a_y=np.full(2, 6.0)).voltage([0.0], [0.0], freqs)
    np.testing.assert_array_equal(zenith, 1.0)


def test_analytic_beams_check_their_parameters():
    from nonred.instrument.beams import AnalyticBeams

    with pytest.raises(ValueError, match="unknown beam kind"):
        AnalyticBeams("dipole", a_x=[6.0], a_y=[6.0])
    with pytest.raises(ValueError, match="unknown baseline"):
        AnalyticBeams("airy", a_x=[6.0], a_y=[6.0], baseline="power")
    with pytest.raises(ValueError, match="a_y must have shape"):
        AnalyticBeams("airy", a_x=[6.0, 6.0], a_y=[6.0, 6.0, 6.0])
    with pytest.raises(ValueError, match="positive"):
        AnalyticBeams("airy", a_x=[6.0], a_y=[-6.0])

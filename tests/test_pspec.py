"""Tests of nonred.analyse.pspec: delay transform, cosmology, normalisation, binning."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.constants as sc
import xarray as xr
from astropy.cosmology import WMAP9, Planck18

from nonred.analyse import pspec

FREQS = np.linspace(140e6, 160e6, 100)
DNU = FREQS[1] - FREQS[0]
DTAU = 1.0 / (FREQS.size * DNU)
C = sc.c


def _bh_symmetric(n: int) -> np.ndarray:
    """4-term Blackman-Harris, symmetric, written out by hand."""
    a = (0.35875, 0.48829, 0.14128, 0.01168)
    x = 2 * np.pi * np.arange(n) / (n - 1)
    return a[0] - a[1] * np.cos(x) + a[2] * np.cos(2 * x) - a[3] * np.cos(3 * x)


# ---------------------------------------------------------------- transform
def test_delay_transform_matches_direct_sum():
    rng = np.random.default_rng(1)
    vis = rng.normal(size=(100, 3)) + 1j * rng.normal(size=(100, 3))
    delays, vt = pspec.delay_transform(vis, FREQS)
    w = _bh_symmetric(100)
    direct = np.exp(2j * np.pi * delays[:, None] * FREQS[None, :]) @ (w[:, None] * vis) * DNU
    np.testing.assert_allclose(vt, direct, rtol=0, atol=1e-10 * np.abs(direct).max())
    # fftshifted, increasing, zero at n//2
    assert np.all(np.diff(delays) > 0)
    assert delays[50] == 0.0
    np.testing.assert_allclose(np.diff(delays), DTAU, rtol=1e-12)


@pytest.mark.parametrize("m", [-50, -17, -1, 0, 3, 49])
def test_on_grid_tone_untapered_is_a_single_bin(m):
    tau0 = m * DTAU
    delays, vt = pspec.delay_transform(np.exp(-2j * np.pi * FREQS * tau0), FREQS, taper=None)
    k = int(np.argmax(np.abs(vt)))
    assert delays[k] == pytest.approx(tau0, abs=1e-6 * DTAU)
    # integral of exp(0) over the band = n dnu exactly, zero elsewhere
    assert vt[k] == pytest.approx(FREQS.size * DNU, rel=1e-10)  # phase round-off ~1e-11
    others = np.delete(vt, k)
    assert np.abs(others).max() < 1e-10 * FREQS.size * DNU


@pytest.mark.parametrize("tau0", [-812.3e-9, -40e-9, 0.0, 123.4e-9, 1.7e-6])
def test_tone_peaks_at_nearest_delay_bin(tau0):
    delays, vt = pspec.delay_transform(np.exp(-2j * np.pi * FREQS * tau0), FREQS)
    assert abs(delays[np.argmax(np.abs(vt))] - tau0) <= 0.5 * DTAU + 1e-18


def test_flat_point_source_stays_inside_horizon():
    b = 87.6  # m
    for l_src in (-1.0, -0.55, 0.0, 0.3, 0.999):
        vis = 20.0 * np.exp(-2j * np.pi * FREQS * b * l_src / C)
        delays, vt = pspec.delay_transform(vis, FREQS)
        p = np.abs(vt) ** 2
        outside = np.abs(delays) > b / C + 4 * DTAU
        assert outside.any()
        assert p[outside].max() < 1e-8 * p.max()
        assert abs(delays[np.argmax(p)]) <= b / C + 0.5 * DTAU


def test_smooth_power_law_leaks_below_1e8_beyond_horizon_plus_main_lobe():
    b = 43.8
    spec = 30.0 * (FREQS / 151e6) ** -0.8
    for tau_src in (0.0, 0.4 * b / C, -b / C):
        delays, vt = pspec.delay_transform(spec * np.exp(-2j * np.pi * FREQS * tau_src), FREQS)
        p = np.abs(vt) ** 2
        outside = np.abs(delays) > b / C + 4 * DTAU
        assert p[outside].max() / p.max() < 1e-8
        # and an untapered transform does leak: the taper is what keeps it in
        _, vt0 = pspec.delay_transform(spec * np.exp(-2j * np.pi * FREQS * tau_src), FREQS, taper=None)
        p0 = np.abs(vt0) ** 2
        assert p0[outside].max() / p0.max() > 1e-6


def test_delay_transform_bad_input():
    with pytest.raises(ValueError, match="uniformly"):
        pspec.delay_transform(np.ones(4), np.array([1e8, 1.1e8, 1.3e8, 1.4e8]))
    with pytest.raises(ValueError, match="shape"):
        pspec.delay_transform(np.ones((99, 2)), FREQS)
    with pytest.raises(ValueError, match="taper"):
        pspec.delay_transform(np.ones(100), FREQS, taper="no-such-window")
    with pytest.raises(ValueError, match="increase"):
        pspec.delay_transform(np.ones(100), FREQS[::-1])


# ---------------------------------------------------------------- cosmology
def test_cosmo_factors_match_astropy_distances():
    nu0 = 150e6
    fac = pspec.cosmo_factors(nu0)
    z = 1420.405751768e6 / nu0 - 1
    assert fac["z"] == pytest.approx(z, rel=1e-14)
    assert fac["z"] == pytest.approx(8.4694, abs=1e-4)
    h = Planck18.h
    assert fac["cosmology"] == "Planck18"
    assert fac["X"] == pytest.approx(Planck18.comoving_transverse_distance(z).to_value("Mpc") * h, rel=1e-12)
    hz_si = Planck18.H(z).to_value("km/(s Mpc)") * 1e3  # m/s per Mpc
    y = C * (1 + z) ** 2 / (hz_si * 1420.405751768e6) * h
    assert fac["Y"] == pytest.approx(y, rel=1e-12)
    assert fac["X2Y"] == pytest.approx(fac["X"] ** 2 * fac["Y"], rel=1e-12)
    # the parameter is honoured
    fw = pspec.cosmo_factors(nu0, cosmology="WMAP9")
    assert fw["cosmology"] == "WMAP9"
    assert fw["X"] == pytest.approx(WMAP9.comoving_transverse_distance(z).to_value("Mpc") * WMAP9.h, rel=1e-12)
    assert abs(fw["X"] / fac["X"] - 1) > 1e-3
    assert pspec.cosmo_factors(nu0, cosmology=WMAP9)["X"] == fw["X"]


def test_k_conversions():
    nu0 = 150e6
    fac = pspec.cosmo_factors(nu0)
    tau = np.array([-1e-6, 0.0, 2.5e-7])
    np.testing.assert_allclose(pspec.k_parallel(tau, nu0), 2 * np.pi * tau / fac["Y"], rtol=1e-14)
    b = np.array([14.6, 29.2, 292.0])
    lam = C / nu0
    kperp = pspec.k_perp(b, nu0)
    np.testing.assert_allclose(kperp, 2 * np.pi * (b / lam) / fac["X"], rtol=1e-13)
    # 14.6 m at 150 MHz is ~0.0073 h/Mpc for Planck18
    assert kperp[0] == pytest.approx(0.00735, rel=0.01)
    hor = pspec.horizon_kpar(b, nu0)
    np.testing.assert_allclose(hor, pspec.k_parallel(b / C, nu0), rtol=1e-14)
    # wedge slope: horizon / kperp = X / (Y nu0)
    np.testing.assert_allclose(hor / kperp, fac["X"] / (fac["Y"] * nu0), rtol=1e-12)


def test_cosmology_bad_input():
    with pytest.raises(ValueError, match="unknown cosmology"):
        pspec.cosmo_factors(150e6, cosmology="Planck99")
    with pytest.raises(ValueError, match="freq_center"):
        pspec.cosmo_factors(2e9)


# ---------------------------------------------------------------- normalisation
def test_power_scalar_independent_float_calculation():
    omega_pp = 0.0123
    got = pspec.power_scalar(FREQS, omega_pp=omega_pp)
    nu0 = 150e6
    z = 1420.405751768e6 / nu0 - 1
    h = Planck18.h
    d_m = Planck18.comoving_transverse_distance(z).value  # Mpc
    hz = Planck18.H(z).value  # km/s/Mpc
    x = d_m * h
    y = sc.c * (1 + z) ** 2 / (hz * 1e3 * 1420.405751768e6) * h
    rj = sc.c**2 / (2 * sc.k * nu0**2) * 1e-26 * 1e3  # mK per (Jy/sr)
    b_pp = np.sum(_bh_symmetric(100) ** 2) * (20e6 / 99)
    expected = rj**2 * x**2 * y / (omega_pp * b_pp)
    assert got == pytest.approx(expected, rel=1e-10)
    # scales as 1/Omega_pp, and with the taper's B_pp
    assert pspec.power_scalar(FREQS, omega_pp=2 * omega_pp) == pytest.approx(got / 2, rel=1e-14)
    flat = pspec.power_scalar(FREQS, omega_pp=omega_pp, taper=None)
    assert flat == pytest.approx(expected * b_pp / (100 * 20e6 / 99), rel=1e-10)
    with pytest.raises(ValueError, match="omega_pp"):
        pspec.power_scalar(FREQS, omega_pp=-1.0)


# ---------------------------------------------------------------- binning
def test_length_bins_tolerance_and_order():
    lengths = np.array([20.0, 14.6, 1.0000005 + 1e-12, 1.0000005 - 1e-12, 14.6 + 5e-7, 14.6 + 3e-6])
    idx, blen = pspec.length_bins(lengths)
    assert np.all(np.diff(blen) > 0)
    assert idx[2] == idx[3]  # straddling a rounding boundary, same bin
    assert idx[1] == idx[4]
    assert idx[1] != idx[5]
    assert blen.size == 4
    with pytest.raises(ValueError, match="positive"):
        pspec.length_bins(np.array([0.0, 14.6]))


def test_cylindrical_power_bins_fold_and_normalise(small_layout):
    lay = small_layout
    rng = np.random.default_rng(7)
    n_bl = lay.n_bl
    lengths = lay.bl_length
    omega = 0.05
    scalar = pspec.power_scalar(FREQS, omega_pp=omega, taper=None)
    # each baseline: a flat part (delay 0) and an on-grid tone at +m or -m
    amp0 = rng.uniform(0.5, 2.0, n_bl)
    amp1 = rng.uniform(0.5, 2.0, n_bl)
    sign = rng.choice([-1, 1], n_bl)
    m = 7
    vis = amp0[None, :] + amp1[None, :] * np.exp(-2j * np.pi * FREQS[:, None] * sign[None, :] * m * DTAU)
    # and a Nyquist tone (-n/2 bins) on every baseline
    vis = vis + 0.3 * np.exp(2j * np.pi * FREQS[:, None] * 50 * DTAU)
    ds = pspec.cylindrical_power(vis, FREQS, lengths, omega_pp=omega, taper=None, chunk=17)

    # one kperp bin per distinct group length; n_bl summed over its groups
    glen = np.round(lay.group_length, 6)
    uniq = np.unique(glen)
    assert ds.sizes["kperp"] == uniq.size
    expected_counts = np.array([lay.group_count[glen == L].sum() for L in uniq])
    np.testing.assert_array_equal(ds["n_bl"].values, expected_counts)
    assert int(ds["n_bl"].sum()) == n_bl
    np.testing.assert_allclose(ds["bl_length"].values, uniq, atol=1e-6)

    # kpar: 0 .. n/2 bins, non-negative
    assert ds.sizes["kpar"] == 51
    np.testing.assert_allclose(ds["delay"].values, np.arange(51) * DTAU, rtol=1e-12)
    assert np.all(ds["kpar"].values >= 0)

    band2 = (FREQS.size * DNU) ** 2
    bin_of = np.searchsorted(uniq, np.round(lengths, 6))
    for i in range(uniq.size):
        sel = bin_of == i
        p0 = scalar * band2 * np.mean(amp0[sel] ** 2)
        p7 = scalar * band2 * 0.5 * np.mean(amp1[sel] ** 2)  # folded: half at |tau|
        pn = scalar * band2 * 0.09  # Nyquist kept alone
        row = ds["power"].values[i]
        assert row[0] == pytest.approx(p0, rel=1e-10)
        assert row[m] == pytest.approx(p7, rel=1e-10)
        assert row[50] == pytest.approx(pn, rel=1e-10)
        quiet = np.delete(row, [0, m, 50])
        assert quiet.max() < 1e-20 * p0

    # chunking does not change the answer
    ds_big = pspec.cylindrical_power(vis, FREQS, lengths, omega_pp=omega, taper=None, chunk=100000)
    np.testing.assert_allclose(ds_big["power"].values, ds["power"].values, rtol=1e-12, atol=0)


def test_cylindrical_power_dataset_contract(small_layout):
    lay = small_layout
    rng = np.random.default_rng(3)
    vis = rng.normal(size=(100, lay.n_bl)) + 1j * rng.normal(size=(100, lay.n_bl))
    ds = pspec.cylindrical_power(vis, FREQS, lay.bl_length, omega_pp=0.02)
    assert ds["power"].dims == ("kperp", "kpar")
    for name in ("power", "horizon", "n_bl", "bl_length", "delay", "kperp", "kpar"):
        assert "units" in ds[name].attrs, name
    assert ds["power"].attrs["units"] == "mK^2 (Mpc/h)^3"
    assert ds["kperp"].attrs["units"] == "h/Mpc"
    for key in ("X2Y", "Omega_pp", "B_pp", "z", "cosmology", "taper", "freq_center"):
        assert key in ds.attrs, key
    assert ds.attrs["cosmology"] == "Planck18"
    assert ds.attrs["taper"] == "blackmanharris"
    assert ds.attrs["B_pp"] == pytest.approx(np.sum(_bh_symmetric(100) ** 2) * DNU, rel=1e-12)
    np.testing.assert_allclose(ds["kperp"].values, pspec.k_perp(ds["bl_length"].values, 150e6), rtol=1e-12)
    np.testing.assert_allclose(ds["horizon"].values, pspec.horizon_kpar(ds["bl_length"].values, 150e6), rtol=1e-12)
    assert np.all(np.diff(ds["kperp"].values) > 0)
    # white noise: expected power = scalar * E|V~|^2 = scalar * 2 sigma^2 * B_pp * dnu
    expected = ds.attrs["power_scalar"] * 2.0 * ds.attrs["B_pp"] * DNU
    mean_power = float((ds["power"] * ds["n_bl"]).sum() / ds["n_bl"].sum() / ds.sizes["kpar"])
    assert mean_power == pytest.approx(expected, rel=0.05)


def test_cylindrical_power_bad_input(small_layout):
    lay = small_layout
    vis = np.ones((100, lay.n_bl), complex)
    with pytest.raises(ValueError, match="bl_length"):
        pspec.cylindrical_power(vis, FREQS, lay.bl_length[:-1], omega_pp=0.02)
    with pytest.raises(ValueError, match="non-finite"):
        bad = vis.copy()
        bad[3, 4] = np.nan
        pspec.cylindrical_power(bad, FREQS, lay.bl_length, omega_pp=0.02)
    with pytest.raises(ValueError, match="omega_pp"):
        pspec.cylindrical_power(vis, FREQS, lay.bl_length, omega_pp=0.0)


# ---------------------------------------------------------------- figures
def _toy_pspec(seed: int, kperp_max: float = 0.1) -> xr.Dataset:
    rng = np.random.default_rng(seed)
    kperp = np.linspace(0.01, kperp_max, 12)
    kpar = np.linspace(0.0, 1.3, 26)
    horizon = 3.5 * kperp
    # wedge 1e12, window 10**U(0, 4)
    power = np.where(kpar[None, :] <= horizon[:, None], 1e12, 10 ** rng.uniform(0, 4, (12, 26)))
    return xr.Dataset(
        {
            "power": (("kperp", "kpar"), power, {"units": "mK^2 (Mpc/h)^3"}),
            "horizon": ("kperp", horizon, {"units": "h/Mpc"}),
            "bl_length": ("kperp", kperp / kperp[0] * 14.6, {"units": "m"}),
        },
        coords={"kperp": kperp, "kpar": kpar},
    )


def _toy_signal():
    k = np.logspace(-2.5, 1.0, 40)
    return xr.Dataset({"power": ("k", 2 * np.pi**2 * 10.0 / k**3)}, coords={"k": k})


def test_pspec_figures_build():
    from matplotlib.collections import QuadMesh
    from matplotlib.figure import Figure

    from nonred.report.plots import pspec as pp

    sig = _toy_signal()
    a, b = _toy_pspec(1), _toy_pspec(2)

    fig = pp.fig04_beams(a, b, signal=sig)
    assert isinstance(fig, Figure)
    meshes = [c for ax in fig.axes for c in ax.collections if isinstance(c, QuadMesh)]
    # full range: the decade above 1e12 down to the decade below the minimum
    vmin, vmax = meshes[0].get_clim()
    assert vmax == 12.0 and vmin == float(np.floor(np.log10(min(a.power.min(), b.power.min()))))
    assert [ax.get_title() for ax in fig.axes[:2]] == ["Gaussian beam", "Airy beam"]
    assert "k_\\perp" in fig.axes[0].get_xlabel() and "h" in fig.axes[0].get_xlabel()

    fig = pp.fig06_fiducial(a, b, signal=sig)
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert len(panels) == 3
    # compressed range from the signal in the window
    from nonred.analyse.metrics import signal_on_grid, window_mask

    s = signal_on_grid(a, sig).values[window_mask(a).values]
    clim = [c for c in panels[0].collections if isinstance(c, QuadMesh)][0].get_clim()
    assert clim == (np.floor(np.log10(s.min())) - pp.COMPRESS_BELOW, np.ceil(np.log10(s.max())) + pp.COMPRESS_ABOVE)
    # difference panel: negative cells masked (drawn white)
    diff_mesh = [c for c in panels[2].collections if isinstance(c, QuadMesh)][0]
    d = b.power.values - a.power.values
    np.testing.assert_array_equal(np.ma.getmaskarray(diff_mesh.get_array()).reshape(26, 12).T, ~(d > 0))

    grid = {
        (t, lv): _toy_pspec(i) for i, (t, lv) in enumerate([(t, lv) for t in pp.ERROR_TYPES for lv in pp.ERROR_LEVELS])
    }
    fig = pp.fig07_error_grid(grid, signal=sig)
    assert len([ax for ax in fig.axes if ax.get_title()]) == 9
    del grid[("pointing", "high")]
    with pytest.raises(ValueError, match="missing"):
        pp.fig07_error_grid(grid, signal=sig)

    fig = pp.fig08_array_sizes(_toy_pspec(3, 0.05), a, _toy_pspec(4, 0.2), signal=sig)
    assert fig.axes[0].get_xlim()[1] > 0.2  # shared, widest range

    cuts = {k: _toy_pspec(i) for i, k in enumerate(["nocut", "cut12", "cut3", "cut6", "cut15", "cut9"])}
    fig = pp.fig11_cutoffs(cuts, signal=sig)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles[-1] == "no cutoff" and titles[0].startswith("3") and titles[3].startswith("12")

    fig = pp.fig12_cutoff_comparison(a, b, a, signal=None)
    assert len([ax for ax in fig.axes if ax.get_title()]) == 4


def test_pspec_panel_contours_and_errors():
    from matplotlib.contour import ContourSet

    from nonred.report.plots import pspec as pp
    from nonred.report.plots.style import new_figure

    fig, ax = new_figure(width=3, height=3)
    pp.pspec_panel(ax, _toy_pspec(5), signal=_toy_signal(), vmin=0, vmax=10)
    colors = {tuple(np.round(cs.get_edgecolor()[0][:3], 3)) for cs in ax.collections if isinstance(cs, ContourSet)}
    assert (0.0, 1.0, 1.0) in colors  # cyan: foreground = signal
    assert (1.0, 0.647, 0.0) in colors  # orange: foreground = 0.1 x signal
    with pytest.raises(ValueError, match="vmin"):
        pp.pspec_panel(ax, _toy_pspec(5), vmin=3, vmax=1)
    with pytest.raises(ValueError, match="grid"):
        pp.power_difference(_toy_pspec(1), _toy_pspec(1, 0.2))


def test_squared_blackman_harris_taper_lowers_far_leakage():
    from nonred.analyse.pspec import delay_transform, taper_window

    n = 100
    freqs = np.linspace(140e6, 160e6, n)
    np.testing.assert_allclose(taper_window("blackmanharris2", n), taper_window("blackmanharris", n) ** 2, rtol=0)
    # a smooth spectrum (power law through a fringe inside the horizon)
    vis = (freqs / 150e6) ** -0.8 * np.exp(-2j * np.pi * freqs * 30e-9)
    far = {}
    for taper in ("blackmanharris", "blackmanharris2"):
        delays, vt = delay_transform(vis, freqs, taper=taper)
        power = np.abs(vt) ** 2 / np.max(np.abs(vt) ** 2)
        far[taper] = power[np.abs(delays) > 30e-9 + 12 * (1 / (freqs[1] - freqs[0]) / n)].max()
    assert far["blackmanharris"] > 1e-13
    assert far["blackmanharris2"] < 1e-16


# ---------------------------------------------------------------- noise power
@pytest.mark.parametrize("taper", ["blackmanharris", None])
def test_noise_power_equals_monte_carlo_mean_of_pure_noise(taper):
    """Mean cylindrical power of pure noise on many baselines = noise_power."""
    rng = np.random.default_rng(2024)
    n_bl, std, omega = 3000, 0.8, 0.02
    # 20 baseline lengths of 150 baselines each
    lengths = np.repeat(14.6 * np.arange(1, 21), n_bl // 20).astype(float)
    noise = std * (rng.standard_normal((FREQS.size, n_bl)) + 1j * rng.standard_normal((FREQS.size, n_bl)))
    ds = pspec.cylindrical_power(noise, FREQS, lengths, omega_pp=omega, taper=taper)
    expected = pspec.noise_power(std, freqs=FREQS, omega_pp=omega, taper=taper)
    # every cell is an exponential variate of mean `expected`; 3000 x 100 of
    # them (correlated over ~2 delay bins by the taper): the grand mean has
    # a relative error of ~0.3 %.
    assert ds["power"].values.mean() == pytest.approx(expected, rel=0.02)
    # each delay (mean over 20 x 150 baselines, 2 x that folded): error ~ 2 %
    per_delay = ds["power"].values.mean(axis=0)
    np.testing.assert_allclose(per_delay, expected, rtol=0.1)
    # and the raw delay spectra: E|V~|^2 * scalar
    _, vt = pspec.delay_transform(noise, FREQS, taper=taper)
    scalar = pspec.power_scalar(FREQS, omega_pp=omega, taper=taper)
    assert np.mean(np.abs(vt) ** 2) * scalar == pytest.approx(expected, rel=0.02)


def test_noise_power_closed_form_and_scaling():
    omega = 0.0123
    p = pspec.noise_power(0.5, freqs=FREQS, omega_pp=omega)
    # 2 N^2 dnu (c^2 / (2 k nu0^2))^2 X^2 Y / Omega (taper-independent), by hand
    fac = pspec.cosmo_factors(150e6)
    rj = (C**2 / (2 * sc.k * 150e6**2)) * 1e-26 * 1e3  # mK per Jy/sr
    hand = 2 * 0.25 * DNU * rj**2 * fac["X2Y"] / omega
    assert p == pytest.approx(hand, rel=1e-10)
    assert pspec.noise_power(0.5, freqs=FREQS, omega_pp=omega, taper=None) == pytest.approx(p, rel=1e-12)
    assert pspec.noise_power(1.0, freqs=FREQS, omega_pp=omega) == pytest.approx(4 * p, rel=1e-14)
    assert pspec.noise_power(0.0, freqs=FREQS, omega_pp=omega) == 0.0
    # per-channel noise: weighted by the squared taper
    std = np.where(np.arange(FREQS.size) < 50, 0.5, 0.0)
    half = pspec.noise_power(std, freqs=FREQS, omega_pp=omega, taper=None)
    assert half == pytest.approx(p / 2, rel=1e-12)
    with pytest.raises(ValueError, match="shape"):
        pspec.noise_power(np.ones(3), freqs=FREQS, omega_pp=omega)
    with pytest.raises(ValueError, match="non-negative"):
        pspec.noise_power(-1.0, freqs=FREQS, omega_pp=omega)

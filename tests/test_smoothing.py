"""Tests of nonred.calibrate.smoothing: DPSS smoothing over frequency, Gaussian over time, the cal dataset."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal.windows
import xarray as xr

from nonred.calibrate.smoothing import (
    dpss_basis,
    fit_delay,
    smooth_gains_freq,
    smooth_gains_time,
    smoothed_calibration,
    time_kernel_matrix,
)

FREQS = np.linspace(140e6, 160e6, 101)[:-1]  # 100 channels of 200 kHz
DNU = FREQS[1] - FREQS[0]
OPTS = {"freq_scale_mhz": 10.0, "eigenval_cutoff": 1.0e-9}


def _in_span(n_ant: int, seed: int, *, opts=OPTS) -> tuple[np.ndarray, np.ndarray]:
    """Gains that are a positive combination of the kept DPSS modes times a phase and a delay, and the delays."""
    rng = np.random.default_rng(seed)
    basis, _ = dpss_basis(FREQS, **opts)
    coef = rng.normal(0.0, 0.05, (basis.shape[1], n_ant))
    amp = basis @ (coef + basis.T @ np.ones((FREQS.size, 1)))  # ~1 + 5 % ripple, exactly in the span
    assert amp.min() > 0
    tau = rng.uniform(-300e-9, 300e-9, n_ant)
    phase = rng.uniform(0, 2 * np.pi, n_ant)
    return amp * np.exp(1j * phase + 2j * np.pi * np.outer(FREQS, tau)), tau


# --- DPSS basis --------------------------------------------------------------------------------------------------


def test_dpss_basis_keeps_the_modes_above_the_cutoff_orthonormal():
    basis, lam = dpss_basis(FREQS, **OPTS)
    nw = FREQS.size * DNU * 100e-9  # 10 MHz -> 100 ns; NW = 2
    _, all_lam = scipy.signal.windows.dpss(FREQS.size, nw, 40, return_ratios=True)
    k = basis.shape[1]
    assert k == np.count_nonzero(all_lam > OPTS["eigenval_cutoff"]) == 11  # 2 NW = 4, plus the transition
    assert np.all(lam > 1e-9) and all_lam[k] <= 1e-9
    np.testing.assert_allclose(basis.T @ basis, np.eye(k), atol=1e-12)
    assert dpss_basis(FREQS, freq_scale_mhz=30.0, eigenval_cutoff=1e-12)[0].shape == (100, 8)


# --- delay -------------------------------------------------------------------------------------------------------


def test_fit_delay_recovers_a_pure_delay_with_its_sign():
    rng = np.random.default_rng(1)
    tau0 = rng.uniform(-0.45 / DNU, 0.45 / DNU, 50)  # up to +-2.25 us
    gains = 1.3 * np.exp(2j * np.pi * np.outer(FREQS, tau0) + 0.4j)
    np.testing.assert_allclose(fit_delay(gains, FREQS), tau0, rtol=0, atol=1e-15)  # 1e-6 ns
    w = rng.uniform(0.2, 1.0, gains.shape)
    np.testing.assert_allclose(fit_delay(gains, FREQS, weights=w), tau0, rtol=0, atol=1e-15)
    assert abs(fit_delay(gains[:, 0], FREQS) - tau0[0]) < 1e-15


# --- frequency smoothing -----------------------------------------------------------------------------------------


def test_a_gain_in_the_span_times_a_delay_is_returned_unchanged():
    gains, tau = _in_span(320, seed=2)
    res = smooth_gains_freq(gains, FREQS, **OPTS)
    assert res.n_modes == 11
    np.testing.assert_allclose(res.gain, gains, rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.delay_s, tau, rtol=0, atol=1e-15)
    assert res.weight.shape == (100,)


def test_white_noise_shrinks_by_sqrt_k_over_n():
    truth, _ = _in_span(320, seed=3)
    rng = np.random.default_rng(4)
    ratios = []
    for _ in range(5):
        noise = 1e-3 * (rng.normal(size=truth.shape) + 1j * rng.normal(size=truth.shape)) / np.sqrt(2)
        res = smooth_gains_freq(truth + noise, FREQS, **OPTS)
        ratios.append(np.sqrt(np.mean(np.abs(res.gain - truth) ** 2) / np.mean(np.abs(noise) ** 2)))
    expected = np.sqrt(res.n_modes / FREQS.size)  # projection onto K of N dimensions
    assert np.mean(ratios) == pytest.approx(expected, rel=0.05)


def test_a_zero_weight_channel_does_not_enter_and_is_interpolated():
    truth, _ = _in_span(40, seed=5)
    w = np.ones(FREQS.size)
    w[37] = 0.0
    bad = truth.copy()
    bad[37] = 1e3  # garbage in the flagged channel
    res = smooth_gains_freq(bad, FREQS, **OPTS, weights=w)
    np.testing.assert_allclose(res.gain, truth, rtol=0, atol=1e-10)  # including channel 37
    other = truth.copy()
    other[37] = -5.0
    np.testing.assert_allclose(smooth_gains_freq(other, FREQS, **OPTS, weights=w).gain, res.gain, rtol=0, atol=1e-12)


def test_per_antenna_weights_match_one_antenna_at_a_time():
    truth, _ = _in_span(12, seed=6)
    rng = np.random.default_rng(7)
    gains = truth + 1e-2 * rng.normal(size=truth.shape)
    patterns = rng.uniform(0.1, 1.0, (FREQS.size, 3))
    w = patterns[:, rng.integers(0, 3, truth.shape[1])]
    w[10:14, 4] = 0.0
    res = smooth_gains_freq(gains, FREQS, **OPTS, weights=w)
    assert res.weight.shape == w.shape
    for a in range(truth.shape[1]):
        one = smooth_gains_freq(gains[:, [a]], FREQS, **OPTS, weights=w[:, a])
        np.testing.assert_allclose(res.gain[:, a], one.gain[:, 0], rtol=0, atol=1e-12)
    shared = smooth_gains_freq(gains, FREQS, **OPTS, weights=np.ones_like(w))
    np.testing.assert_allclose(shared.gain, smooth_gains_freq(gains, FREQS, **OPTS).gain, rtol=0, atol=1e-12)


def test_structure_beyond_the_window_keeps_only_its_projection_on_the_modes():
    """A 1e-3 ripple at 300 ns (a cable reflection) lies outside the 100 ns window.

    The fit is linear: what stays of the ripple is its projection on the kept
    modes. Untapered over 20 MHz that is 40 % of its rms (its sidelobes reach
    into the window); at 2 us only 7 % stays.
    """
    basis, _ = dpss_basis(FREQS, **OPTS)
    flat = smooth_gains_freq(np.ones((FREQS.size, 1), complex), FREQS, **OPTS).gain
    for delay, kept in ((300e-9, 0.40), (2e-6, 0.07)):
        ripple = 1e-3 * np.exp(2j * np.pi * FREQS * delay)[:, None]
        res = smooth_gains_freq(1 + ripple, FREQS, **OPTS)
        assert abs(res.delay_s[0]) < 1e-11  # the ripple barely moves the delay peak
        retained = np.linalg.norm(res.gain - flat) / np.linalg.norm(ripple)
        assert retained == pytest.approx(np.linalg.norm(basis.T @ ripple) / np.linalg.norm(ripple), rel=1e-3)
        assert retained == pytest.approx(kept, abs=0.01)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"freq_scale_mhz": 0.0, "eigenval_cutoff": 1e-9}, "freq_scale_mhz must be positive"),
        ({"freq_scale_mhz": -10.0, "eigenval_cutoff": 1e-9}, "freq_scale_mhz must be positive"),
        ({"freq_scale_mhz": 10.0, "eigenval_cutoff": 0.0}, r"eigenval_cutoff must lie in \(0, 1\)"),
        ({"freq_scale_mhz": 10.0, "eigenval_cutoff": 1.0}, r"eigenval_cutoff must lie in \(0, 1\)"),
        ({"freq_scale_mhz": 0.1, "eigenval_cutoff": 1e-9}, "Nyquist"),
    ],
)
def test_bad_smoothing_options_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        smooth_gains_freq(np.ones((100, 2), complex), FREQS, **kwargs)


def test_bad_shapes_and_weights_raise():
    g = np.ones((100, 3), complex)
    with pytest.raises(ValueError, match=r"gains must be \(n_freq, n_ant\)"):
        smooth_gains_freq(g[:, 0], FREQS, **OPTS)
    with pytest.raises(ValueError, match=r"freqs must have shape \(100,\)"):
        smooth_gains_freq(g, FREQS[:50], **OPTS)
    with pytest.raises(ValueError, match="weights must have shape"):
        smooth_gains_freq(g, FREQS, **OPTS, weights=np.ones(50))
    with pytest.raises(ValueError, match="weights are all zero for all"):
        smooth_gains_freq(g, FREQS, **OPTS, weights=np.zeros(100))
    w = np.ones((100, 3))
    w[:, 1] = 0
    with pytest.raises(ValueError, match=r"weights are all zero for antennas \[1\]"):
        smooth_gains_freq(g, FREQS, **OPTS, weights=w)
    with pytest.raises(ValueError, match="non-negative"):
        smooth_gains_freq(g, FREQS, **OPTS, weights=-np.ones(100))
    few = np.zeros(100)
    few[:5] = 1
    with pytest.raises(ValueError, match="cannot constrain 11 DPSS modes"):
        smooth_gains_freq(g, FREQS, **OPTS, weights=few)
    with pytest.raises(ValueError, match="uniformly spaced"):
        smooth_gains_freq(g, np.sort(np.random.default_rng(0).uniform(140e6, 160e6, 100)), **OPTS)


# --- time smoothing ----------------------------------------------------------------------------------------------

TIMES = np.arange(60) * 120.0  # 2 h in 2-min steps


def test_constant_gains_pass_the_time_smoothing_unchanged():
    g = np.full((TIMES.size, 5, 4), 0.8 - 0.3j)
    np.testing.assert_allclose(smooth_gains_time(g, TIMES, fwhm_s=1800.0), g, rtol=0, atol=1e-14)
    w = np.random.default_rng(8).uniform(0.0, 1.0, g.shape)
    np.testing.assert_allclose(smooth_gains_time(g, TIMES, fwhm_s=1800.0, weights=w), g, rtol=0, atol=1e-14)


def test_white_noise_in_time_shrinks_by_the_kernel_factor():
    rng = np.random.default_rng(9)
    noise = rng.normal(size=(TIMES.size, 100, 320)) + 1j * rng.normal(size=(TIMES.size, 100, 320))
    out = smooth_gains_time(noise, TIMES, fwhm_s=1800.0)
    kern = time_kernel_matrix(TIMES, fwhm_s=1800.0)
    for i in (0, 30):  # an edge (mirrored) and the middle
        w = kern[i] / kern[i].sum()
        expected = np.sqrt(np.sum(w**2))  # 0.23 in the middle (sigma = 6.4 samples)
        measured = np.std(out[i]) / np.std(noise[i])
        assert measured == pytest.approx(expected, rel=0.03)  # 32,000 complex samples: ~0.4 % scatter


def test_the_mirror_matches_an_explicit_reflected_padding():
    """hera_cal's time_filter with one mirror: [g[n-1..1], g, g[n-2..0]] convolved with the Gaussian."""
    rng = np.random.default_rng(10)
    g = rng.normal(size=TIMES.size) + 1j * rng.normal(size=TIMES.size)
    padded = np.concatenate([g[:0:-1], g, g[-2::-1]])
    n = TIMES.size
    dt = (np.arange(padded.size) - (n - 1))[None, :] - np.arange(n)[:, None]
    sigma = 600.0 / 120.0 / (2 * np.sqrt(2 * np.log(2)))  # FWHM 600 s in samples: images beyond one mirror ~ 0
    k = np.exp(-0.5 * (dt / sigma) ** 2)
    expected = (k @ padded) / k.sum(axis=1)
    np.testing.assert_allclose(smooth_gains_time(g, TIMES, fwhm_s=600.0), expected, rtol=0, atol=1e-13)


def test_zero_time_weights_drop_a_sample():
    g = np.ones((TIMES.size, 2), complex)
    g[20] = 100.0
    w = np.ones_like(g.real)
    w[20] = 0.0
    np.testing.assert_allclose(smooth_gains_time(g, TIMES, fwhm_s=1800.0, weights=w), 1.0, rtol=0, atol=1e-14)


def test_bad_time_inputs_raise():
    g = np.ones((TIMES.size, 3), complex)
    with pytest.raises(ValueError, match="fwhm_s must be positive"):
        smooth_gains_time(g, TIMES, fwhm_s=0.0)
    with pytest.raises(ValueError, match=r"times_s must have shape \(60,\)"):
        smooth_gains_time(g, TIMES[:10], fwhm_s=1800.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        smooth_gains_time(g, TIMES[::-1], fwhm_s=1800.0)
    with pytest.raises(ValueError, match="all zero over time"):
        smooth_gains_time(g, TIMES, fwhm_s=1800.0, weights=np.zeros(3))
    with pytest.raises(ValueError, match="do not broadcast"):
        smooth_gains_time(g, TIMES, fwhm_s=1800.0, weights=np.ones(4))


# --- the cal dataset ---------------------------------------------------------------------------------------------


def _cal(n_ant: int = 20) -> xr.Dataset:
    """A cal dataset with the variables and attributes of redcal.cutoff._calibration_dataset."""
    gains, _ = _in_span(n_ant, seed=11)
    gains = gains + 1e-3 * np.random.default_rng(12).normal(size=gains.shape)
    n_freq, n_grp, n_bl = FREQS.size, 7, 30
    ds = xr.Dataset(
        {
            "gain": (("freq", "ant"), gains, {"units": "1", "long_name": "gain solution"}),
            "vis_sol": (("freq", "group"), np.ones((n_freq, n_grp), complex), {"units": "Jy"}),
            "chisq": ("freq", np.zeros(n_freq), {"units": "Jy^2"}),
            "n_iter": ("freq", np.ones(n_freq, int), {"units": "1"}),
            "bl_used": ("bl", np.ones(n_bl, bool), {"units": "1"}),
            "bl_weight": ("bl", np.ones(n_bl), {"units": "1"}),
        },
        coords={"freq": ("freq", FREQS, {"units": "Hz"})},
        attrs={"cutoff": "none", "n_bl_used": n_bl, "n_group_used": n_grp, "config_sha256": "abc", "array": "hera"},
    )
    return ds


def test_smoothed_calibration_has_the_contract_variables_with_units(tmp_path):
    cal = _cal()
    out = smoothed_calibration(cal, name="dpss10", **OPTS)
    for var in ("gain", "gain_unsmoothed", "smooth_delay_s", "smooth_weight"):
        assert var in out
    assert out["smooth_delay_s"].dims == ("ant",) and out["smooth_delay_s"].attrs["units"] == "s"
    assert out["smooth_weight"].dims == ("freq",)
    assert all("units" in out[v].attrs for v in out.data_vars)
    assert out.attrs["smoothing"] == "dpss10"
    assert out.attrs["smooth_freq_scale_mhz"] == 10.0 and out.attrs["smooth_eigenval_cutoff"] == 1e-9
    assert out.attrs["smooth_n_modes"] == 11
    for key, value in cal.attrs.items():
        assert out.attrs[key] == value
    for var in ("vis_sol", "chisq", "n_iter", "bl_used", "bl_weight"):
        xr.testing.assert_identical(out[var], cal[var])
    np.testing.assert_array_equal(out["gain_unsmoothed"].values, cal["gain"].values)
    expected = smooth_gains_freq(cal["gain"].values, FREQS, **OPTS).gain
    np.testing.assert_allclose(out["gain"].values, expected, rtol=0, atol=1e-14)
    assert "gain_unsmoothed" not in cal  # the input is not modified
    w = np.ones((FREQS.size, cal.sizes["ant"]))
    assert smoothed_calibration(cal, FREQS, name="x", **OPTS, weights=w)["smooth_weight"].dims == ("freq", "ant")
    path = tmp_path / "cal_smooth.nc"
    out.to_netcdf(path, engine="netcdf4", auto_complex=True)
    with xr.open_dataset(path, engine="netcdf4", auto_complex=True) as back:
        np.testing.assert_array_equal(back["gain"].values, out["gain"].values)


def test_smoothed_calibration_refuses_bad_input():
    cal = _cal()
    with pytest.raises(ValueError, match="already smoothed"):
        smoothed_calibration(smoothed_calibration(cal, name="a", **OPTS), name="b", **OPTS)
    with pytest.raises(ValueError, match="freqs differ"):
        smoothed_calibration(cal, FREQS + 1e3, name="a", **OPTS)
    with pytest.raises(ValueError, match="no 'freq' coordinate"):
        smoothed_calibration(cal.drop_vars("freq"), name="a", **OPTS)
    with pytest.raises(ValueError, match="'gain' with dims"):
        smoothed_calibration(cal.drop_vars("gain"), name="a", **OPTS)
    with pytest.raises(ValueError, match="non-empty string"):
        smoothed_calibration(cal, name="", **OPTS)

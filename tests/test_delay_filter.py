"""Tests of nonred.analyse.delay_filter: the DAYENU matrix, its suppression, grouping of baselines, flags."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal.windows
from scipy.constants import c

from nonred.analyse.delay_filter import WIDTH_ROUND_S, dayenu_filter, filter_half_width, filter_matrix

FREQS = np.linspace(140e6, 160e6, 101)[:-1]  # 100 channels of 200 kHz, 20 MHz
OPTS = {"horizon": 1.0, "standoff_ns": 15.0, "tol": 1.0e-9}


def _power(x):
    return float(np.sum(np.abs(x) ** 2))


def test_half_width_is_horizon_plus_standoff():
    w = filter_half_width(np.array([14.6, -100.0]), horizon=1.0, standoff_ns=15.0)
    np.testing.assert_allclose(w, [14.6 / c + 15e-9, 100.0 / c + 15e-9], rtol=1e-15)


def test_filter_matrix_is_the_inverse_of_identity_plus_sinc_over_tol():
    width, tol = 200e-9, 1e-3  # a tolerance at which the direct inverse is well conditioned
    cov = np.sinc(2 * width * (FREQS[:, None] - FREQS[None, :]))
    expected = np.linalg.inv(np.eye(FREQS.size) + cov / tol)
    np.testing.assert_allclose(filter_matrix(FREQS, half_width_s=width, tol=tol), expected, rtol=0, atol=1e-10)


@pytest.mark.parametrize("length_m", [14.6, 100.0])
@pytest.mark.parametrize("tol", [1e-9, 1e-6])
def test_a_smooth_source_inside_the_window_is_suppressed_below_tol(length_m, tol):
    """Residual power / input power of a power-law source at delays within the window: measured 1e-3 to 1e-2 tol."""
    width = filter_half_width(length_m, horizon=1.0, standoff_ns=15.0)
    r = filter_matrix(FREQS, half_width_s=width, tol=tol)
    for frac in (0.0, 0.5, 0.9):
        x = (FREQS / 150e6) ** -2.5 * np.exp(2j * np.pi * FREQS * frac * width)
        ratio = _power(r @ x) / _power(x)
        assert ratio < 0.05 * tol  # 9e-13 ... 1.6e-11 for tol = 1e-9; 1.4e-9 ... 1.2e-8 for tol = 1e-6


def test_a_delay_mode_well_outside_the_window_is_unchanged():
    """A Blackman-Harris-tapered tone 500 ns beyond the edge of the window: changed by < 1 % (2e-4 measured)."""
    taper = scipy.signal.windows.blackmanharris(FREQS.size)
    for length_m in (14.6, 100.0):
        width = filter_half_width(length_m, horizon=1.0, standoff_ns=15.0)
        r = filter_matrix(FREQS, half_width_s=width, tol=1e-9)
        for delay in (width + 500e-9, -(width + 1e-6)):
            x = taper * np.exp(2j * np.pi * FREQS * delay)
            assert np.sqrt(_power(r @ x - x) / _power(x)) < 1e-3


def test_grouped_filtering_equals_one_baseline_at_a_time():
    rng = np.random.default_rng(1)
    lengths = rng.choice([14.6, 25.3, 29.2, 38.6, 100.0], 40)
    vis = rng.normal(size=(FREQS.size, 40)) + 1j * rng.normal(size=(FREQS.size, 40))
    out = dayenu_filter(vis, FREQS, lengths, **OPTS)
    for b in range(lengths.size):
        w = np.round(filter_half_width(lengths[b], horizon=1.0, standoff_ns=15.0) / WIDTH_ROUND_S) * WIDTH_ROUND_S
        expected = filter_matrix(FREQS, half_width_s=w, tol=1e-9) @ vis[:, b]
        np.testing.assert_allclose(out[:, b], expected, rtol=0, atol=1e-12)


def test_flagged_channels_are_zero_and_ignored():
    rng = np.random.default_rng(2)
    vis = rng.normal(size=(FREQS.size, 6)) + 1j * rng.normal(size=(FREQS.size, 6))
    lengths = np.full(6, 29.2)
    w = np.ones(FREQS.size)
    w[[10, 55, 56]] = 0
    out = dayenu_filter(vis, FREQS, lengths, **OPTS, weights=w)
    assert np.all(out[w == 0] == 0)
    garbage = vis.copy()
    garbage[w == 0] = 1e6
    np.testing.assert_allclose(dayenu_filter(garbage, FREQS, lengths, **OPTS, weights=w), out, rtol=0, atol=1e-12)
    # on the kept channels: DAYENU of the unflagged frequencies alone
    width = np.round(filter_half_width(29.2, horizon=1.0, standoff_ns=15.0) / WIDTH_ROUND_S) * WIDTH_ROUND_S
    sub = filter_matrix(FREQS[w > 0], half_width_s=width, tol=1e-9)
    np.testing.assert_allclose(out[w > 0], sub @ vis[w > 0], rtol=0, atol=1e-12)
    # per-baseline flags: the same as filtering each flag pattern on its own
    w2 = np.ones((FREQS.size, 6))
    w2[:, :3] = w[:, None]
    out2 = dayenu_filter(vis, FREQS, lengths, **OPTS, weights=w2)
    np.testing.assert_allclose(out2[:, :3], out[:, :3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out2[:, 3:], dayenu_filter(vis[:, 3:], FREQS, lengths[3:], **OPTS), rtol=0, atol=1e-12)


def test_bad_filter_inputs_raise():
    vis = np.ones((FREQS.size, 3), complex)
    lengths = np.ones(3)
    with pytest.raises(ValueError, match=r"tol must lie in \(0, 1\)"):
        dayenu_filter(vis, FREQS, lengths, horizon=1.0, standoff_ns=15.0, tol=0.0)
    with pytest.raises(ValueError, match="horizon must be"):
        dayenu_filter(vis, FREQS, lengths, horizon=-1.0, standoff_ns=15.0, tol=1e-9)
    with pytest.raises(ValueError, match="standoff_ns must be"):
        dayenu_filter(vis, FREQS, lengths, horizon=1.0, standoff_ns=-1.0, tol=1e-9)
    with pytest.raises(ValueError, match=r"vis must be \(n_freq, n_bl\)"):
        dayenu_filter(vis[:, 0], FREQS, lengths, **OPTS)
    with pytest.raises(ValueError, match=r"bl_length_m must have shape \(3,\)"):
        dayenu_filter(vis, FREQS, np.ones(4), **OPTS)
    with pytest.raises(ValueError, match=r"freqs must have shape \(100,\)"):
        dayenu_filter(vis, FREQS[:50], lengths, **OPTS)
    with pytest.raises(ValueError, match="0 \\(flagged\\) or 1"):
        dayenu_filter(vis, FREQS, lengths, **OPTS, weights=np.full(FREQS.size, 0.5))
    with pytest.raises(ValueError, match="weights are all zero"):
        dayenu_filter(vis, FREQS, lengths, **OPTS, weights=np.zeros(FREQS.size))
    with pytest.raises(ValueError, match="weights must have shape"):
        filter_matrix(FREQS, half_width_s=1e-7, tol=1e-9, weights=np.ones((FREQS.size, 2)))
    with pytest.raises(ValueError, match="half_width_s must be"):
        filter_matrix(FREQS, half_width_s=-1e-7, tol=1e-9)


def test_filter_matrices_are_reused_and_the_output_unchanged():
    """A second filtering of the same baselines reuses the cached matrices and gives the same bytes."""
    from nonred.analyse import delay_filter
    from nonred.instrument.layout import build_layout

    layout = build_layout(3, 14.6, split=True)
    freqs = np.linspace(140e6, 160e6, 32)
    rng = np.random.default_rng(5)
    vis = rng.normal(size=(32, layout.n_bl)) + 1j * rng.normal(size=(32, layout.n_bl))
    kw = {"horizon": 1.0, "standoff_ns": 15.0, "tol": 1e-9}
    delay_filter._cached_matrices.cache_clear()
    first = delay_filter.dayenu_filter(vis, freqs, layout.bl_length, **kw)
    misses = delay_filter._cached_matrices.cache_info().misses
    second = delay_filter.dayenu_filter(vis, freqs, layout.bl_length, **kw)
    info = delay_filter._cached_matrices.cache_info()
    assert info.misses == misses and info.hits >= misses > 0
    np.testing.assert_array_equal(first, second)

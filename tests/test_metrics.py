"""Tests of nonred.analyse.metrics on synthetic spectra with known answers."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from nonred.analyse import metrics

KPERP = np.array([0.01, 0.02, 0.04, 0.08])
KPAR = np.linspace(0.0, 1.0, 11)  # 0, 0.1, ..., 1.0
HORIZON = np.array([0.05, 0.1, 0.2, 0.4])  # exactly on a kpar value for 0.1, 0.2, 0.4


def _signal(k=None, amp=100.0, slope=-2.0):
    k = np.logspace(-2.5, 1.0, 30) if k is None else k
    return xr.Dataset({"power": ("k", amp * k**slope, {"units": "mK^2 (Mpc/h)^3"})}, coords={"k": k})


def _pspec(power):
    return xr.Dataset(
        {
            "power": (("kperp", "kpar"), power, {"units": "mK^2 (Mpc/h)^3"}),
            "horizon": ("kperp", HORIZON, {"units": "h/Mpc"}),
        },
        coords={"kperp": KPERP, "kpar": KPAR},
    )


def _kgrid():
    return np.hypot(KPERP[:, None], KPAR[None, :])


def test_signal_on_grid_power_law_exact():
    sig = _signal()
    ds = _pspec(np.ones((4, 11)))
    got = metrics.signal_on_grid(ds, sig)
    assert got.dims == ("kperp", "kpar")
    assert got.attrs["units"] == "mK^2 (Mpc/h)^3"
    np.testing.assert_allclose(got.values, 100.0 * _kgrid() ** -2.0, rtol=1e-12)


def test_signal_on_grid_outside_range():
    # table only covers 0.05 .. 0.5: both ends are exceeded by the grid
    sig = _signal(k=np.logspace(np.log10(0.05), np.log10(0.5), 12), slope=-3.0)
    ds = _pspec(np.ones((4, 11)))
    k = _kgrid()
    ext = metrics.signal_on_grid(ds, sig, outside="extrapolate").values
    np.testing.assert_allclose(ext, 100.0 * k**-3.0, rtol=1e-10)  # power law continued
    clip = metrics.signal_on_grid(ds, sig, outside="clip").values
    expected = 100.0 * np.clip(k, 0.05, 0.5) ** -3.0
    np.testing.assert_allclose(clip, expected, rtol=1e-10)
    np.testing.assert_array_equal(metrics.signal_on_grid(ds, sig).values, clip)  # default
    assert np.all(np.isfinite(ext)) and np.all(np.isfinite(clip))


def test_signal_on_grid_bad_signal():
    ds = _pspec(np.ones((4, 11)))
    bad = _signal()
    bad["power"][3] = -1.0
    with pytest.raises(ValueError, match="positive"):
        metrics.signal_on_grid(ds, bad)
    with pytest.raises(ValueError, match="outside"):
        metrics.signal_on_grid(ds, _signal(), outside="nan")
    with pytest.raises(ValueError, match="power"):
        metrics.signal_on_grid(ds, xr.Dataset(coords={"k": [0.1, 0.2]}))


def test_window_mask_is_strictly_above_horizon():
    mask = metrics.window_mask(_pspec(np.ones((4, 11)))).values
    expected = KPAR[None, :] > HORIZON[:, None]
    np.testing.assert_array_equal(mask, expected)
    # cells exactly on the horizon (kpar = 0.1, 0.2, 0.4 for rows 1..3) are excluded
    assert not mask[1, 1] and not mask[2, 2] and not mask[3, 4]
    assert mask[1, 2] and mask[3, 5]
    assert mask.sum() == 10 + 9 + 8 + 6
    assert not mask[:, 0].any()


def test_window_metrics_known_fractions():
    sig = _signal()
    s = 100.0 * _kgrid() ** -2.0
    win = KPAR[None, :] > HORIZON[:, None]
    n_window = int(win.sum())
    # all window cells at 10x the signal except a known set at 0.01x and 0.5x
    power = 10.0 * s
    power[~win] = 1e12  # the wedge does not count
    very_clean = [(0, 3), (0, 4), (1, 5), (2, 9), (3, 10)]  # 0.01 x signal
    half = [(0, 1), (1, 2), (3, 6)]  # 0.5 x signal: below 1x, not below 0.1x
    for c in very_clean:
        power[c] = 0.01 * s[c]
    for c in half:
        power[c] = 0.5 * s[c]
    out = metrics.window_metrics(_pspec(power), sig)
    assert set(out) == {"n_window", "f_clean_1", "f_clean_0.1", "f_clean_lowk_1", *metrics.LEAK_COLUMNS}
    assert out["n_window"] == n_window == 33
    assert out["f_clean_1"] == pytest.approx(8 / 33, rel=1e-15)
    assert out["f_clean_0.1"] == pytest.approx(5 / 33, rel=1e-15)
    # low-k corner: kperp < 0.05 (rows 0..2) and kpar < 0.5 (cols 0..4), in the window
    lowk = win & (KPERP[:, None] < 0.05) & (KPAR[None, :] < 0.5)
    assert lowk.sum() == 4 + 3 + 2
    # clean ones there: (0,3), (0,4), (0,1), (1,2)
    assert out["f_clean_lowk_1"] == pytest.approx(4 / 9, rel=1e-15)
    # thresholds are keyword options
    wide = metrics.window_metrics(_pspec(power), sig, lowk_kperp=1.0, lowk_kpar=2.0)
    assert wide["f_clean_lowk_1"] == pytest.approx(out["f_clean_1"], rel=1e-15)


def test_window_metrics_strict_threshold_and_empty_corner():
    sig = _signal()
    s = metrics.signal_on_grid(_pspec(np.ones((4, 11))), sig).values
    out = metrics.window_metrics(_pspec(s.copy()), sig)  # exactly equal: not clean
    assert out["f_clean_1"] == 0.0
    out = metrics.window_metrics(_pspec(0.999 * s), sig, lowk_kperp=0.001)
    assert out["f_clean_1"] == 1.0
    assert math.isnan(out["f_clean_lowk_1"])  # no cell in the corner
    assert math.isnan(out["leak_lowk"]) and math.isnan(out["medratio_lowk"])
    assert out["leak_window"] == pytest.approx(math.log10(0.999), abs=1e-14)


def test_leakage_known_values():
    """Constructed cells: the summed ratio and the median log ratio, and what the clean fraction misses."""
    sig = np.array([1.0, 1.0, 2.0, 4.0])
    region = np.array([True, True, True, True])
    # ratios 10, 1e-3, 1e-3, 1e-3: one bright cell sets the sum, the median is the typical cell
    power = np.array([10.0, 1e-3, 2e-3, 4e-3])
    leak, med = metrics.leakage(power, sig, region)
    assert leak == pytest.approx(math.log10((10.0 + 1e-3 + 2e-3 + 4e-3) / 8.0), rel=1e-14)
    assert med == pytest.approx(-3.0, abs=1e-12)
    # the region restricts the cells
    leak2, med2 = metrics.leakage(power, sig, np.array([False, True, True, False]))
    assert leak2 == pytest.approx(math.log10(3e-3 / 3.0), rel=1e-14) and med2 == pytest.approx(-3.0, abs=1e-12)
    # an empty region: NaN; no foreground in a cell: -inf for that cell, the median still finite
    assert all(math.isnan(x) for x in metrics.leakage(power, sig, np.zeros(4, bool)))
    _, med0 = metrics.leakage(np.array([0.0, 1.0, 1.0]), np.ones(3), np.ones(3, bool))
    assert med0 == 0.0
    with pytest.raises(ValueError, match="positive 21 cm power"):
        metrics.leakage(power, -sig, region)


def test_leakage_tells_apart_what_the_clean_fraction_ties():
    """Spectra the clean fraction ties (0) have leakage statistics two decades apart.

    Every window cell 100x or 1e4x above the signal; a spectrum 10x below everywhere has leak = medratio = -1.
    """
    sig = _signal()
    s = metrics.signal_on_grid(_pspec(np.ones((4, 11))), sig).values
    a = metrics.window_metrics(_pspec(100.0 * s), sig)
    b = metrics.window_metrics(_pspec(1.0e4 * s), sig)
    assert a["f_clean_1"] == b["f_clean_1"] == 0.0
    assert a["leak_window"] == pytest.approx(2.0, abs=1e-12) and b["leak_window"] == pytest.approx(4.0, abs=1e-12)
    assert a["medratio_lowk"] == pytest.approx(2.0, abs=1e-12) and b["medratio_lowk"] == pytest.approx(4.0, abs=1e-12)
    c = metrics.window_metrics(_pspec(0.1 * s), sig)
    for key in metrics.LEAK_COLUMNS:
        assert c[key] == pytest.approx(-1.0, abs=1e-12), key


def _row(**kw):
    base = dict(
        array="hera",
        beam="airy",
        errors="fiducial",
        seed=1,
        cut="nocut",
        n_window=10,
        f_clean_1=0.5,
        **{"f_clean_0.1": 0.25},
        f_clean_lowk_1=0.75,
        noise="none",
        field="lst10h",
        gains="smooth",
    )
    base.update(kw)
    return base


def test_metrics_table_columns_and_order():
    rows = [
        _row(cut="nocut"),
        _row(cut="cut12", extra="ignored"),
        _row(cut="cut3"),
        _row(errors="none", cut="cut6"),
        _row(array="half", seed=2),
        _row(array="half", seed=10),
    ]
    df = metrics.metrics_table(rows)
    assert list(df.columns) == [
        "array",
        "beam",
        "errors",
        "seed",
        "cut",
        "n_window",
        "f_clean_1",
        "f_clean_0.1",
        "f_clean_lowk_1",
        "noise",
        "field",
        "gains",
        "weighting",
        "weighting_kind",
        "smoothing",
        "filter",
        "diffuse",
        *metrics.LEAK_COLUMNS,
    ]
    assert list(df["weighting"]) == list(df["cut"])  # the name, as in results/study/window.csv
    assert list(df["weighting_kind"][2:]) == ["binary", "binary", "uniform", "binary"]
    assert list(df["array"]) == ["half", "half", "hera", "hera", "hera", "hera"]
    assert list(df["seed"])[:2] == [2, 10]
    assert list(df["cut"])[2:] == ["cut3", "cut12", "nocut", "cut6"]
    assert list(df.index) == list(range(6))
    # deterministic whatever the input order
    df2 = metrics.metrics_table(rows[::-1])
    pd.testing.assert_frame_equal(df, df2)


def test_metrics_table_orders_weightings_and_axes():
    rows = [
        _row(cut="gauss3"),
        _row(cut="nocut"),
        _row(cut="cut3"),
        _row(cut="gauss1.5"),
        _row(noise="season"),
        _row(field="lst4h"),
    ]
    df = metrics.metrics_table(rows)
    # nonred.names.weighting_order: effective length, binary before Gaussian, nocut last
    assert list(df["cut"])[:4] == ["gauss1.5", "cut3", "gauss3", "nocut"]
    assert list(df["field"])[:4] == ["lst10h"] * 4 and list(df["noise"])[-1] == "season"
    # same scenario except one axis: not a duplicate
    assert len(metrics.metrics_table([_row(), _row(gains="ripple3")])) == 2


def test_metrics_table_rejects_missing_and_duplicate():
    bad = _row()
    del bad["f_clean_0.1"]
    with pytest.raises(ValueError, match="f_clean_0.1"):
        metrics.metrics_table([bad])
    with pytest.raises(ValueError, match="repeat"):
        metrics.metrics_table([_row(), _row()])


# ---------------------------------------------------------------- the signal through the delay filter


def _filtered_pspec(vis, freqs, lengths, *, standoff_ns, horizon=1.0, tol=1e-9, filtered=True):
    """A cylindrical spectrum of ``vis`` through DAYENU (as rule pspec forms it) with the filter's attributes."""
    from nonred.analyse.delay_filter import dayenu_filter
    from nonred.analyse.pspec import cylindrical_power

    data = dayenu_filter(vis, freqs, lengths, horizon=horizon, standoff_ns=standoff_ns, tol=tol) if filtered else vis
    ps = cylindrical_power(data, freqs, lengths, omega_pp=0.01)
    if filtered:
        ps.attrs.update(filter_kind="dayenu", filter_horizon=horizon, filter_standoff_ns=standoff_ns, filter_tol=tol)
    return ps


def test_signal_transfer_matches_filtered_noise_like_signal():
    """White signal-like visibilities of one baseline length, filtered: their power ratio is the transfer."""
    rng = np.random.default_rng(11)
    freqs = np.linspace(140e6, 160e6, 64)
    n_bl = 4000
    lengths = np.full(n_bl, 14.6)
    vis = rng.standard_normal((64, n_bl)) + 1j * rng.standard_normal((64, n_bl))
    raw = _filtered_pspec(vis, freqs, lengths, standoff_ns=100.0, filtered=False)
    kept = _filtered_pspec(vis, freqs, lengths, standoff_ns=100.0)
    flat = np.ones((1, kept.sizes["kpar"]))  # a flat delay spectrum
    transfer = metrics.signal_transfer(kept, flat)
    assert transfer.shape == (1, kept.sizes["kpar"]) and metrics.signal_transfer(raw, flat) is None
    measured = kept["power"].values[0] / raw["power"].values[0]
    delay = kept["delay"].values
    width = 100e-9 + 14.6 / 299792458.0
    inside, outside = delay < 0.5 * width, delay > width + 4 / (64 * (freqs[1] - freqs[0]))
    assert np.all(transfer[0, inside] < 1e-6) and np.all(measured[inside] < 1e-6)
    assert np.all(np.abs(transfer[0, outside] - 1) < 0.02)
    # everywhere the measured ratio scatters about the transfer by the sampling error of 4000 baselines
    np.testing.assert_allclose(measured[~inside], transfer[0, ~inside], rtol=0.1)


def test_a_filter_that_removes_everything_leaves_no_clean_cell():
    """The signal goes with the foregrounds: weak foregrounds after a filter wider than the band are not clean."""
    freqs = np.linspace(140e6, 160e6, 32)
    lengths = np.array([14.6, 14.6, 29.2, 29.2, 43.8])
    vis = np.ones((32, 5), complex) * 1e-3
    ps = _filtered_pspec(vis, freqs, lengths, standoff_ns=2000.0)  # past the 775 ns Nyquist delay of 32 x 645 kHz
    sig = _signal()
    ps["power"] = 1e-3 * metrics.signal_on_grid(ps, sig)  # foregrounds a thousandth of the signal
    transfer = metrics.signal_transfer(ps, metrics.signal_on_grid(ps, sig).values)
    assert np.all(transfer < 1e-6)  # the filter leaves (to its tolerance) none of the signal
    out = metrics.window_metrics(ps, sig)
    assert out["n_window"] > 0 and out["f_clean_1"] == 0.0
    unfiltered = ps.assign_attrs(filter_kind="")
    assert metrics.window_metrics(unfiltered, sig)["f_clean_1"] == 1.0  # the same numbers counted clean before

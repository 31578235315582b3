"""How much of the EoR window the foregrounds leave to the 21 cm signal.

The contours of Orosz et al. (2019), Figs. 6-12 (foreground power equal to
1x and 0.1x a fiducial 21 cm power spectrum) are summarised as numbers: the
fraction of the EoR-window cells of a cylindrical power spectrum (cells with
``k_par`` above the horizon line of their ``k_perp`` bin) in which the
foreground power stays below 1x and 0.1x the signal, over the whole window
and in its low-k corner (``k_perp < 0.05``, ``k_par < 0.5`` h/Mpc by
default), where a compact array is most sensitive.
"""

from __future__ import annotations

import math
from typing import Iterable, Mapping

import numpy as np
import pandas as pd
import xarray as xr

from nonred.analyse.delay_filter import WIDTH_ROUND_S, filter_half_width, filter_matrix
from nonred.analyse.pspec import fold_delays, taper_window
from nonred.calibrate.redcal.diagnostics import gain_error_delay_fraction, relative_gain_error
from nonred.names import LATER_AXIS_DEFAULTS, weighting_kind, weighting_order

__all__ = [
    "LEAK_COLUMNS",
    "signal_transfer",
    "leakage",
    "signal_on_grid",
    "window_mask",
    "window_metrics",
    "METRIC_COLUMNS",
    "SCENARIO_COLUMNS",
    "metrics_table",
    "redundancy_scatter",
    "scatter_table",
    "gain_metrics",
    "paper_field_rows",
]

#: Columns of results/metrics/window.csv, in order.
METRIC_COLUMNS = (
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
    # appended (the columns before them keep their places)
    "leak_window",
    "leak_lowk",
    "medratio_window",
    "medratio_lowk",
)
#: Columns :func:`metrics_table` derives from ``cut``.
_DERIVED = ("weighting", "weighting_kind")
#: The columns that name a scenario (its axes).
SCENARIO_COLUMNS = (
    "array", "beam", "errors", "seed", "cut", "noise", "field", "gains", "smoothing", "filter", "diffuse",
)  # fmt: skip
#: Columns a row may leave out, with the paper's value (rows written before the axis existed).
_OPTIONAL = LATER_AXIS_DEFAULTS


def _check_pspec(pspec: xr.Dataset) -> None:
    for name in ("power", "horizon"):
        if name not in pspec:
            raise ValueError(f"pspec dataset has no {name!r} variable")
    if pspec["power"].dims != ("kperp", "kpar"):
        raise ValueError(f"pspec power must have dims ('kperp', 'kpar'), got {pspec['power'].dims}")
    for dim in ("kperp", "kpar"):
        if dim not in pspec.coords:
            raise ValueError(f"pspec dataset has no {dim!r} coordinate")


def signal_on_grid(pspec: xr.Dataset, signal: xr.Dataset, *, outside: str = "clip") -> xr.DataArray:
    """The 21 cm power spectrum read on a cylindrical ``(k_perp, k_par)`` grid.

    The spherically averaged ``P(k)`` of ``signal`` is interpolated linearly
    in ``(log k, log P)`` at ``k = sqrt(k_par^2 + k_perp^2)``.

    Parameters
    ----------
    pspec : xarray.Dataset
        With coordinates ``kperp`` and ``kpar`` (h/Mpc).
    signal : xarray.Dataset
        With dim ``k`` (h/Mpc) and variable ``power`` (mK^2 (Mpc/h)^3), all
        positive and finite, at least two distinct ``k``.
    outside : {"clip", "extrapolate"}, optional
        What to do at ``k`` outside the tabulated range: ``"clip"``
        (default) holds the end values constant; ``"extrapolate"``
        continues the first/last tabulated segment as a power law (a
        straight line in log-log). Either way the result is finite
        everywhere. Clipping is the default because the end shells of a
        simulated box hold few modes (the lowest-k shell of the committed
        21cmFAST table has 6), so the slope of the end segment is noisy; on
        the paper's grids only a few low-``k_perp`` window cells, at
        ``k`` just below the first shell, are affected.

    Returns
    -------
    xarray.DataArray
        Dims (kperp, kpar), mK^2 (Mpc/h)^3.
    """
    _check_pspec(pspec)
    if "power" not in signal or "k" not in signal.variables:
        raise ValueError("signal dataset needs a 'k' coordinate and a 'power' variable")
    if signal["power"].dims != ("k",):
        raise ValueError(f"signal power must have the single dim 'k', got {signal['power'].dims}")
    if outside not in ("extrapolate", "clip"):
        raise ValueError(f"outside must be 'extrapolate' or 'clip', got {outside!r}")
    k_tab = np.asarray(signal["k"].values, dtype=float)
    p_tab = np.asarray(signal["power"].values, dtype=float)
    if not (np.all(np.isfinite(k_tab)) and np.all(np.isfinite(p_tab))):
        raise ValueError("signal k and power must be finite")
    if np.any(k_tab <= 0) or np.any(p_tab <= 0):
        raise ValueError("signal k and power must be positive for log-log interpolation")
    order = np.argsort(k_tab)
    k_tab, p_tab = k_tab[order], p_tab[order]
    if np.any(np.diff(k_tab) <= 0):
        raise ValueError("signal k values must be distinct")
    if k_tab.size < 2:
        raise ValueError("signal needs at least two k values")
    lk, lp = np.log(k_tab), np.log(p_tab)

    kperp = np.asarray(pspec["kperp"].values, dtype=float)
    kpar = np.asarray(pspec["kpar"].values, dtype=float)
    k = np.hypot(kperp[:, None], kpar[None, :])
    if np.any(k <= 0):
        raise ValueError("the pspec grid contains k = 0, where the signal is undefined")
    x = np.log(k)
    y = np.interp(x, lk, lp)  # clips at the ends
    if outside == "extrapolate":
        lo, hi = x < lk[0], x > lk[-1]
        slope_lo = (lp[1] - lp[0]) / (lk[1] - lk[0])
        slope_hi = (lp[-1] - lp[-2]) / (lk[-1] - lk[-2])
        y[lo] = lp[0] + slope_lo * (x[lo] - lk[0])
        y[hi] = lp[-1] + slope_hi * (x[hi] - lk[-1])
    return xr.DataArray(
        np.exp(y),
        dims=("kperp", "kpar"),
        coords={"kperp": pspec["kperp"], "kpar": pspec["kpar"]},
        name="signal",
        attrs={"units": "mK^2 (Mpc/h)^3", "long_name": "21 cm power spectrum at |k|"},
    )


def window_mask(pspec: xr.Dataset) -> xr.DataArray:
    """Cells of the EoR window: ``k_par`` strictly above the bin's horizon.

    Parameters
    ----------
    pspec : xarray.Dataset
        With ``horizon`` (kperp; h/Mpc) and coordinate ``kpar``.

    Returns
    -------
    xarray.DataArray of bool, dims (kperp, kpar)
    """
    _check_pspec(pspec)
    mask = pspec["kpar"] > pspec["horizon"]
    mask = mask.transpose("kperp", "kpar")
    mask.name = "window"
    mask.attrs = {"units": "1", "long_name": "EoR window (k_par > horizon)"}
    return mask


#: The continuous leakage statistics of :func:`window_metrics` (log10 of foreground over 21 cm power; lower is
#: cleaner), beside the clean fractions, which saturate when every cell is far on one side of the signal.
LEAK_COLUMNS = ("leak_window", "leak_lowk", "medratio_window", "medratio_lowk")
#: Rows given without them (made before they existed) have NaN.
_LEAK_DEFAULTS = dict.fromkeys(LEAK_COLUMNS, math.nan)


def leakage(power: np.ndarray, signal: np.ndarray, region: np.ndarray) -> tuple[float, float]:
    """Two continuous measures of the foreground power left in a region of the (k_perp, k_par) plane.

    Parameters
    ----------
    power, signal : numpy.ndarray
        Foreground (calibrated-data) power and 21 cm power on the same cells, same units (mK^2 (Mpc/h)^3);
        ``signal`` must be positive where ``region`` is set.
    region : numpy.ndarray of bool
        The cells counted.

    Returns
    -------
    leak : float
        ``log10(sum P_fg / sum P_21)`` over the region: the region's total foreground power in units of its
        total signal power (0: as much foreground as signal; -2: a hundredth). Set by the brightest cells.
    medratio : float
        The median over the region's cells of ``log10(P_fg / P_21)``: the typical cell (negative: most of the
        cells are below the signal). A cell with no foreground power counts as ``-inf``.
        Both are NaN for an empty region.
    """
    p = np.asarray(power, dtype=float)[region]
    s = np.asarray(signal, dtype=float)[region]
    if p.size == 0:
        return math.nan, math.nan
    if np.any(s <= 0) or np.any(p < 0):
        raise ValueError("leakage needs positive 21 cm power and non-negative foreground power in the region")
    with np.errstate(divide="ignore"):
        leak = float(np.log10(p.sum() / s.sum()))
        medratio = float(np.median(np.log10(p / s)))
    return leak, medratio


def signal_transfer(pspec: xr.Dataset, signal_grid: np.ndarray) -> np.ndarray | None:
    """The fraction of the 21 cm power that the pspec's delay filter keeps, per (k_perp, k_par) cell.

    A filtered spectrum (attribute ``filter_kind`` ``dayenu``) removed the signal too where it removed the
    foregrounds. The signal-like visibilities of one k_perp bin are a stationary process whose delay power
    spectrum is the 21 cm power of that bin, ``signal_grid[bin]``; filtering them with the bin's DAYENU matrix
    (:func:`nonred.analyse.delay_filter.filter_matrix`, half-width from the bin's baseline length as
    :func:`nonred.analyse.delay_filter.dayenu_filter` rounds it) and transforming with the spectrum's taper
    gives their expected delay power, ``sum_m |T R F|^2_km S_m``; divided by the same without the filter
    (``|T F|^2``), and folded over +-delay (:func:`nonred.analyse.pspec.fold_delays`, as the spectrum is), it
    is the transfer. Taper leakage is in both, so the ratio is what the filter alone does.

    Parameters
    ----------
    pspec : xarray.Dataset
        A cylindrical spectrum; needs attributes ``n_freq``, ``channel_width_hz``, ``freq_center``, ``taper``
        and the filter's ``filter_horizon``, ``filter_standoff_ns``, ``filter_tol``, and ``bl_length``.
    signal_grid : numpy.ndarray
        The 21 cm power on the spectrum's grid (kperp, kpar) (:func:`signal_on_grid`).

    Returns
    -------
    numpy.ndarray or None
        (kperp, kpar) in [0, 1] (to rounding), or None for an unfiltered spectrum.
    """
    if pspec.attrs.get("filter_kind") != "dayenu":
        return None
    n = int(pspec.attrs["n_freq"])
    dnu = float(pspec.attrs["channel_width_hz"])
    freqs = float(pspec.attrs["freq_center"]) + (np.arange(n) - (n - 1) / 2.0) * dnu
    window = taper_window(str(pspec.attrs["taper"]), n)
    to_freq = np.fft.fft(np.eye(n), axis=0)  # x_j = sum_m a_m exp(-2 pi i j m / n): delay m to channels
    to_delay = np.fft.ifft(np.diag(window), axis=0)  # the tapered transform of cylindrical_power, up to a phase
    base = np.abs(to_delay @ to_freq) ** 2
    folded_index = np.minimum(np.arange(n), n - np.arange(n))  # delay m has |delay| bin min(m, n - m)
    widths = filter_half_width(
        pspec["bl_length"].values,
        horizon=float(pspec.attrs["filter_horizon"]),
        standoff_ns=float(pspec.attrs["filter_standoff_ns"]),
    )
    widths = np.round(widths / WIDTH_ROUND_S) * WIDTH_ROUND_S
    tol = float(pspec.attrs["filter_tol"])
    kept: dict[float, np.ndarray] = {}
    out = np.empty((pspec.sizes["kperp"], pspec.sizes["kpar"]))
    for b, width in enumerate(widths):
        if width not in kept:
            kept[width] = np.abs(to_delay @ filter_matrix(freqs, half_width_s=float(width), tol=tol) @ to_freq) ** 2
        spectrum = np.asarray(signal_grid[b], dtype=float)[folded_index]
        power, power0 = kept[width] @ spectrum, base @ spectrum
        out[b] = fold_delays(power) / fold_delays(power0)
    return out


def _fraction(clean: np.ndarray, region: np.ndarray) -> float:
    n = int(region.sum())
    return float(np.count_nonzero(clean & region)) / n if n else math.nan


def window_metrics(
    pspec: xr.Dataset,
    signal: xr.Dataset,
    *,
    lowk_kperp: float = 0.05,
    lowk_kpar: float = 0.5,
    ratios: Iterable[float] = (1.0, 0.1),
    lowk_ratio: float = 1.0,
    outside: str = "clip",
) -> dict[str, float | int]:
    """Fractions of the EoR window where the foregrounds are below the signal.

    A cell is *clean at ratio r* when its foreground power is strictly less
    than ``r`` times the 21 cm power there (:func:`signal_on_grid`); for a
    delay-filtered spectrum, the 21 cm power the same filter leaves
    (times :func:`signal_transfer`), so that a filter cannot make a cell
    clean by removing the signal with the foregrounds.

    Parameters
    ----------
    pspec : xarray.Dataset
        A cylindrical power spectrum (:func:`nonred.analyse.pspec.cylindrical_power`).
    signal : xarray.Dataset
        The 21 cm ``P(k)`` (dim ``k``, variable ``power``).
    lowk_kperp, lowk_kpar : float, optional
        The low-k corner is ``k_perp < lowk_kperp`` and ``k_par < lowk_kpar``
        (h/Mpc), intersected with the window.
    ratios : iterable of float, optional
        Ratios for ``f_clean_{r:g}`` over the whole window.
    lowk_ratio : float, optional
        Ratio for ``f_clean_lowk_{r:g}``.
    outside : str, optional
        Passed to :func:`signal_on_grid`.

    Returns
    -------
    dict
        ``n_window`` (int) and ``f_clean_1``, ``f_clean_0.1``,
        ``f_clean_lowk_1`` (with the default ratios), and the continuous
        statistics of :func:`leakage` over the window and the low-k corner:
        ``leak_window``, ``leak_lowk`` (log10 of the summed foreground over
        the summed 21 cm power) and ``medratio_window``, ``medratio_lowk``
        (the median of the cells' log10 ratio). A value over an empty region
        (no window cell, or none in the low-k corner) is NaN.
    """
    ratios = [float(r) for r in ratios]
    if any(not (r > 0 and math.isfinite(r)) for r in ratios + [float(lowk_ratio)]):
        raise ValueError("ratios must be positive and finite")
    power = pspec["power"].transpose("kperp", "kpar").values
    if not np.all(np.isfinite(power)):
        raise ValueError("pspec power contains non-finite values")
    sig = signal_on_grid(pspec, signal, outside=outside).values
    transfer = signal_transfer(pspec, sig)
    if transfer is not None:  # the filter removed signal too: compare with what it left of the signal
        sig = sig * transfer
    win = window_mask(pspec).values
    kperp = pspec["kperp"].values[:, None]
    kpar = pspec["kpar"].values[None, :]
    lowk = win & (kperp < lowk_kperp) & (kpar < lowk_kpar)
    out: dict[str, float | int] = {"n_window": int(win.sum())}
    for r in ratios:
        out[f"f_clean_{r:g}"] = _fraction(power < r * sig, win)
    out[f"f_clean_lowk_{float(lowk_ratio):g}"] = _fraction(power < lowk_ratio * sig, lowk)
    out["leak_window"], out["medratio_window"] = leakage(power, sig, win)
    out["leak_lowk"], out["medratio_lowk"] = leakage(power, sig, lowk)
    return out


def metrics_table(rows: Iterable[Mapping[str, object]]) -> pd.DataFrame:
    """Window metrics of many scenarios as the table of window.csv.

    Parameters
    ----------
    rows : iterable of mapping
        Each with at least the keys of :data:`METRIC_COLUMNS` but
        ``weighting`` and ``weighting_kind`` (the scenario's axes ``array,
        beam, errors, seed, cut, noise, field, gains`` and the output of
        :func:`window_metrics`); other keys are ignored. ``weighting`` (the
        name, a copy of ``cut``, as in the study's tables) and
        ``weighting_kind`` (``uniform``, ``binary``, ``gaussian``) are
        derived from ``cut``; ``smoothing`` and ``filter`` default to
        ``none`` (the paper's raw solutions, no delay filter).

    Returns
    -------
    pandas.DataFrame
        Columns exactly :data:`METRIC_COLUMNS`, rows sorted by array, beam,
        errors, seed (numerically), noise, field, gains and weighting
        (:func:`nonred.names.weighting_order`: effective length, binary
        before Gaussian, ``nocut`` last), index 0..n-1.
    """
    rows = [{**_OPTIONAL, **_LEAK_DEFAULTS, **dict(r)} for r in rows]
    given = [c for c in METRIC_COLUMNS if c not in _DERIVED]
    for i, r in enumerate(rows):
        missing = [c for c in given if c not in r]
        if missing:
            raise ValueError(f"metrics row {i} lacks {', '.join(missing)}")
    df = pd.DataFrame([{c: r[c] for c in given} for r in rows], columns=given)
    df["weighting"] = df["cut"].astype(str)
    df["weighting_kind"] = df["weighting"].map(weighting_kind).astype(object)
    df = df[list(METRIC_COLUMNS)]
    if df.empty:
        return df
    df["seed"] = df["seed"].astype(int)
    df["n_window"] = df["n_window"].astype(int)
    for c in ("f_clean_1", "f_clean_0.1", "f_clean_lowk_1", *LEAK_COLUMNS):
        df[c] = df[c].astype(float)
    for c in ("array", "beam", "errors", "cut", "noise", "field", "gains", "weighting", "weighting_kind", *_OPTIONAL):
        df[c] = df[c].astype(str)
    order = df["cut"].map(weighting_order)
    df = df.assign(_len=order.map(lambda t: t[0]), _kind=order.map(lambda t: t[1]))
    df = df.sort_values(
        ["array", "beam", "errors", "seed", "noise", "field", "gains", "diffuse"]
        + ["_len", "_kind", "cut", "smoothing", "filter"],
        kind="mergesort",
    )
    dup = df.duplicated(list(SCENARIO_COLUMNS))
    if dup.any():
        raise ValueError(f"metrics rows repeat a scenario ({', '.join(SCENARIO_COLUMNS)})")
    return df.drop(columns=["_len", "_kind"]).reset_index(drop=True)


def redundancy_scatter(ds: xr.Dataset, group: int) -> np.ndarray:
    """Relative scatter of a group's visibilities about the error-free one.

    Parameters
    ----------
    ds : xarray.Dataset
        A ``results/vis`` dataset (needs ``vis_true``, ``vis_redundant``,
        ``bl_group`` and, if present, ``bl_sign``).
    group : int
        Index of the redundant group.

    Returns
    -------
    ndarray, shape (n_freq,)
        ``std_b(V_b) / |V_g|``: the root-mean-square deviation of the
        group's ``vis_true`` (baselines with ``bl_sign = -1`` conjugated
        onto the canonical orientation) from their own mean, divided by
        the modulus of ``vis_redundant`` of that group.

    Raises
    ------
    ValueError
        If the group index is out of range or the group has fewer than two
        baselines.
    """
    n_group = ds.sizes["group"]
    if not 0 <= int(group) < n_group:
        raise ValueError(f"group must lie in [0, {n_group}), got {group}")
    members = np.flatnonzero(ds["bl_group"].values == int(group))
    if members.size < 2:
        raise ValueError(f"group {group} has {members.size} baseline(s); a scatter needs at least two")
    vis = ds["vis_true"].transpose("freq", "bl").values[:, members]
    if "bl_sign" in ds:
        flip = ds["bl_sign"].values[members] < 0
        vis = np.where(flip[None, :], np.conj(vis), vis)
    ref = np.abs(ds["vis_redundant"].transpose("freq", "group").values[:, int(group)])
    return np.std(vis, axis=1) / ref


def scatter_table(datasets, *, group: int = 0, group_length: float = math.nan) -> pd.DataFrame:
    """Fig. 2 as numbers: the median over frequency of :func:`redundancy_scatter` per error type and level.

    Parameters
    ----------
    datasets : iterable of xarray.Dataset
        ``results/vis`` datasets whose ``errors`` attribute is ``{type}-{level}``.
    group : int
        The redundant group (0: the shortest, 14.6 m for HERA).
    group_length : float
        Its length, m (recorded in the table).

    Returns
    -------
    pandas.DataFrame
        Columns ``errors, type, level, group, group_length, scatter`` (m; fraction).
    """
    rows = []
    for ds in datasets:
        errors = str(ds.attrs["errors"])
        kind, _, level = errors.partition("-")
        scatter = float(np.median(redundancy_scatter(ds, group)))
        rows.append(
            {
                "errors": errors,
                "type": kind,
                "level": level,
                "group": group,
                "group_length": float(group_length),
                "scatter": scatter,
            }
        )
    return pd.DataFrame(rows, columns=["errors", "type", "level", "group", "group_length", "scatter"])


def gain_metrics(cal: xr.Dataset, vis: xr.Dataset, *, delay_min: float = 200e-9) -> dict[str, float]:
    """How wrong, and how spectrally structured, one calibration's gains are.

    Parameters
    ----------
    cal : xarray.Dataset
        A ``results/cal`` dataset (``gain``).
    vis : xarray.Dataset
        The vis dataset it calibrated (``gain_true``, ``freq``).
    delay_min : float
        Delay above which gain-error power counts as fine spectral structure, s.

    Returns
    -------
    dict
        ``rms_gain_error``: rms of ``|g / g_true - 1|`` over antennas and
        frequency; ``frac_high_delay``: median over antennas of the fraction
        of the gain error's power above ``delay_min``
        (:func:`nonred.calibrate.redcal.diagnostics.gain_error_delay_fraction`).
    """
    gain = cal["gain"].transpose("freq", "ant").values
    truth = vis["gain_true"].transpose("freq", "ant").values
    err = relative_gain_error(gain, truth)
    frac = gain_error_delay_fraction(gain, truth, vis["freq"].values, delay_min=delay_min)
    return {"rms_gain_error": float(np.sqrt(np.mean(np.abs(err) ** 2))), "frac_high_delay": float(np.nanmedian(frac))}


def paper_field_rows(window: pd.DataFrame) -> pd.DataFrame:
    """The rows of a window table in the paper's field (the field of its no-noise, smooth-gain rows).

    Rows with noise or gain structure stay (they are told apart by their own
    columns); rows of other fields are dropped, and so are rows whose sky
    has a diffuse component (column ``diffuse`` other than ``none``: the
    paper's sky is point sources only). A table without a ``field`` column
    is returned unchanged.
    """
    if "field" not in window or window.empty:
        return window
    if "diffuse" in window:
        window = window[window["diffuse"].astype(str) == "none"]
        if window.empty:
            return window
    paper = window
    for column, value in (("noise", "none"), ("gains", "smooth")):
        if column in paper:
            paper = paper[paper[column] == value]
    field = (paper if len(paper) else window)["field"].mode().iloc[0]
    return window[window["field"] == field]

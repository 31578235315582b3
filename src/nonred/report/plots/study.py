"""Figures of the weighting study (Figs. 13-15, after the paper's twelve).

* Fig. 13 (:func:`fig13_weighting_curves`): the clean fractions of the EoR
  window against the effective baseline length of the weighting
  (:func:`nonred.study.plan.effective_length`), one curve per error level of
  the ``levels`` slice; binary cutoffs solid, Gaussian widths dashed, no
  cutoff a separate marker at the right edge; bands span the mean ± one
  standard deviation over seeds.
* Fig. 14 (:func:`fig14_optimum_vs_level`): the best weighting's effective
  length, with the range of the weightings within one standard deviation
  of it, against the scale of the errors relative to the fiducial set; and
  the clean fraction it reaches against that without a cutoff.
* Fig. 15 (:func:`fig15_optimum_fields_gains`): the clean fraction of each
  weighting per field and per gain structure, the best one starred.
* Fig. 17 (:func:`fig17_beams`): the clean fractions against the weighting
  for the ``beams`` slice, one curve per beam and perturbation set (the
  Airy beam with fiducial errors against HERA's poly beam).

Every function takes the tables of :mod:`nonred.study.plan` (the study's
window.csv and optimum table), returns a :class:`matplotlib.figure.Figure`
and never saves it. A slice missing from the tables leaves its panels
with the note "slice '<name>' not run" (the CI runs a reduced study).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FixedLocator, NullLocator

from nonred.config import NO_NOISE, SMOOTH_GAINS
from nonred.names import parse_field, parse_weighting, weighting_order
from nonred.report.plots.style import RC, new_figure
from nonred.study.plan import GROUP_COLUMNS, METRICS, effective_length, error_scale, seed_statistics

__all__ = [
    "METRIC_TITLES",
    "fig13_weighting_curves",
    "fig14_optimum_vs_level",
    "fig15_optimum_fields_gains",
    "fig17_beams",
]

#: Panel titles of the clean fractions.
METRIC_TITLES = {
    "f_clean_1": r"window: $P_\mathrm{fg} < P_{21}$",
    "f_clean_0.1": r"window: $P_\mathrm{fg} < 0.1\,P_{21}$",
    "f_clean_lowk_1": r"low-$k$ corner: $P_\mathrm{fg} < P_{21}$",
}
LENGTH_LABEL = "effective baseline length [separations]"
_NICE_TICKS = (1, 1.5, 2, 3, 5, 8, 12, 20, 30, 50, 80, 120)
_KIND_STYLE = {"binary": ("-", "o"), "gaussian": ("--", "s"), "uniform": ("none", "D")}
_SINGLE_MARKERS = {"position": "^", "beamsize": "v", "pointing": "<", "mixed": "P"}
_NOISE_STYLES = (("tab:purple", "*"), ("tab:pink", "X"), ("tab:olive", "h"), ("tab:cyan", "p"))
_SINGLE_COLOURS = {"position": "tab:red", "beamsize": "tab:orange", "pointing": "tab:brown", "mixed": "tab:gray"}


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------
def _styled(func: Callable[..., Figure]) -> Callable[..., Figure]:
    """Draw the whole figure under the project's rcParams (not only its creation)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs) -> Figure:
        with plt.rc_context(RC):
            return func(*args, **kwargs)

    return wrapper


def _not_run(ax: Axes, name: str, *, top: bool = False) -> None:
    """Say in the panel that a slice is absent (at the top if the panel shows something else)."""
    ax.text(
        0.5,
        0.96 if top else 0.5,
        f"slice '{name}' not run",
        transform=ax.transAxes,
        ha="center",
        va="top" if top else "center",
        color="0.4",
        fontsize=9,
        zorder=5,
        bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.5},
    )


def _slice(table: pd.DataFrame, name: str) -> pd.DataFrame:
    if table is None or table.empty or "slice" not in table.columns:
        return table.iloc[0:0] if table is not None else pd.DataFrame()
    return table[table["slice"].astype(str) == name]


def _none_position(finite: Sequence[float]) -> float:
    """Where 'no cutoff' is drawn on a log length axis: beyond the longest finite length."""
    top = max(finite) if len(finite) else 10.0
    return float(top) * 1.8


def _length_ticks(ax: Axes, lo: float, hi: float, none_at: float, *, axis: str = "x") -> None:
    """Plain tick labels on a log length axis with 'none' at ``none_at``."""
    ticks = [t for t in _NICE_TICKS if lo / 1.05 <= t <= hi * 1.05]
    pos = ticks + [none_at]
    labels = [f"{t:g}" for t in ticks] + ["none"]
    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_locator(FixedLocator(pos))
    target.set_minor_locator(NullLocator())
    (ax.set_xticklabels if axis == "x" else ax.set_yticklabels)(labels)
    gap = math.sqrt(hi * none_at)
    (ax.axvline if axis == "x" else ax.axhline)(gap, color="0.75", lw=0.6, ls=":", zorder=0)


def _length_panels(
    window: pd.DataFrame, slice_name: str, metrics: list[str]
) -> tuple[Figure, list[Axes], pd.DataFrame]:
    """One panel per metric against the effective length, and the slice's rows (panels say so if it is empty)."""
    fig, axes = new_figure(width=7.5, height=3.9, ncols=len(metrics), sharey=True, squeeze=False)
    axes = list(axes[0])
    sub = _slice(window, slice_name)
    for ax, metric in zip(axes, metrics):
        ax.set_title(METRIC_TITLES.get(metric, metric))
        ax.set_ylim(-0.02, 1.02)
    axes[0].set_ylabel("clean fraction")
    axes[len(axes) // 2].set_xlabel(LENGTH_LABEL)
    if sub.empty:
        for ax in axes:
            _not_run(ax, slice_name)
            ax.set_xticks([])
    return fig, axes, sub


def _length_span(stats: pd.DataFrame) -> tuple[float, float, float]:
    """Shortest and longest finite effective length of the weightings, and where 'no cutoff' is drawn."""
    lengths = sorted({x for x in stats["length"] if np.isfinite(x)})
    none_at = _none_position(lengths)
    lo = min(lengths) if lengths else none_at / 2
    hi = max(lengths) if lengths else none_at / 1.8
    return lo, hi, none_at


def _point_label(point: Sequence[str], varying: Sequence[str]) -> str:
    """Label of a point of a slice: its errors, plus any other axis that varies in the slice."""
    values = dict(zip(GROUP_COLUMNS, point))
    extra = [f"{c} {values[c]}" for c in ("noise", "field", "gains") if c in varying]
    return ", ".join([values["errors"]] + extra)


def _level_colours(points: list[tuple], errors_of) -> dict[tuple, tuple]:
    """Sequential colours for scaled fiducial sets (by scale), fixed ones for single types."""
    scaled = sorted({error_scale(errors_of(p))[1] for p in points if error_scale(errors_of(p))[0] in ("all", "none")})
    cmap = mpl.colormaps["viridis"]
    out = {}
    for p in points:
        family, scale = error_scale(errors_of(p))
        if family in ("all", "none"):
            i = scaled.index(scale)
            out[p] = cmap(0.8 * i / max(len(scaled) - 1, 1))
        else:
            out[p] = mpl.colors.to_rgba(_SINGLE_COLOURS.get(family, "tab:gray"))
    return out


def _level_order(errors: str) -> tuple:
    family, scale = error_scale(errors)
    rank = {"none": 0, "all": 0, "position": 1, "beamsize": 2, "pointing": 3}.get(family, 4)
    return (rank, scale if np.isfinite(scale) else math.inf, errors)


# --------------------------------------------------------------------------
# Fig. 13
# --------------------------------------------------------------------------
@_styled
def fig13_weighting_curves(
    window: pd.DataFrame,
    *,
    slice_name: str = "levels",
    metrics: Sequence[str] = METRICS,
    sep: float | None = None,
) -> Figure:
    """Clean fractions against the effective baseline length of the weighting.

    Parameters
    ----------
    window : pandas.DataFrame
        The study's window.csv (see :func:`nonred.study.plan.seed_statistics`).
    slice_name : str, optional
        The slice whose points become the curves (default ``levels``).
    metrics : sequence of str, optional
        One panel per metric.
    sep : float, optional
        The array's antenna separation, m; if given, a top axis shows the
        length in metres.

    Returns
    -------
    Figure
        ``len(metrics)`` panels side by side sharing the y axis (a top
        metre axis, when drawn, is a child of each panel, not a figure axes).
    """
    metrics = list(metrics)
    fig, axes, sub = _length_panels(window, slice_name, metrics)
    if sub.empty:
        return fig
    stats = seed_statistics(sub, metrics=metrics)
    lo, hi, none_at = _length_span(stats)
    points = list(dict.fromkeys(stats[list(GROUP_COLUMNS)].itertuples(index=False, name=None)))
    points.sort(key=lambda p: _level_order(p[1]))
    varying = [c for c in ("noise", "field", "gains") if sub[c].nunique() > 1]
    colours = _level_colours(points, lambda p: p[1])
    kinds_seen: set[str] = set()

    for ax, metric in zip(axes, metrics):
        m = stats[stats["metric"] == metric]
        for point in points:
            rows = m[(m[list(GROUP_COLUMNS)].apply(tuple, axis=1)) == point]
            colour = colours[point]
            for kind in ("binary", "gaussian", "uniform"):
                part = rows[rows["weighting"].map(lambda w: parse_weighting(w)[0]) == kind]
                if part.empty:
                    continue
                kinds_seen.add(kind)
                ls, marker = _KIND_STYLE[kind]
                x = np.where(np.isfinite(part["length"]), part["length"], none_at)
                y, s = part["mean"].to_numpy(float), part["std"].to_numpy(float)
                if kind == "uniform":
                    ax.errorbar(
                        x,
                        y,
                        yerr=np.where(np.isfinite(s), s, 0.0),
                        color=colour,
                        marker=marker,
                        ls="none",
                        ms=4.5,
                        capsize=2,
                        lw=0.8,
                    )
                    continue
                ax.plot(
                    x,
                    y,
                    ls=ls,
                    marker=marker,
                    color=colour,
                    ms=3.5,
                    lw=1.1,
                    mfc=colour if kind == "binary" else "white",
                )
                if np.isfinite(s).any():
                    ax.fill_between(x, y - np.nan_to_num(s), y + np.nan_to_num(s), color=colour, alpha=0.12, lw=0)
        ax.set_xscale("log")
        ax.set_xlim(lo / 1.15, none_at * 1.2)
        _length_ticks(ax, lo, hi, none_at)
        if sep is not None:
            top = ax.secondary_xaxis("top", functions=(lambda x, s=float(sep): x * s, lambda m, s=float(sep): m / s))
            top.set_xlabel("[m]", fontsize=8, labelpad=1)
            metres = [t for t in (20, 30, 50, 100, 200) if lo * sep / 1.1 <= t <= hi * sep * 1.1]
            top.xaxis.set_major_locator(FixedLocator(metres))
            top.xaxis.set_minor_locator(NullLocator())
            top.set_xticklabels([f"{t:g}" for t in metres])
            top.tick_params(labelsize=7)

    handles = [Line2D([], [], color=colours[p], lw=1.5, label=_point_label(p, varying)) for p in points]
    names = {"binary": "cutoff at X", "gaussian": "Gaussian, width X", "uniform": "no cutoff"}
    for kind in ("binary", "gaussian", "uniform"):
        if kind in kinds_seen:
            ls, marker = _KIND_STYLE[kind]
            handles.append(
                Line2D(
                    [],
                    [],
                    color="0.3",
                    ls=ls,
                    marker=marker,
                    mfc="white" if kind == "gaussian" else "0.3",
                    label=names[kind],
                )
            )
    n_seeds = int(stats["n_seeds"].max())
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=min(len(handles), 4),
        frameon=False,
        title=f"slice '{slice_name}': mean ± std over {n_seeds} seed{'s' if n_seeds != 1 else ''}",
        title_fontsize=8,
    )
    return fig


# --------------------------------------------------------------------------
# Fig. 14
# --------------------------------------------------------------------------
def _optimum_points(optimum: pd.DataFrame, name: str, metric: str) -> pd.DataFrame:
    sub = _slice(optimum, name)
    sub = sub[(sub["metric"] == metric) & (sub["best_weighting"].astype(str) != "")].copy()
    if sub.empty:
        return sub.assign(family=[], scale=[])
    fam_scale = sub["errors"].map(error_scale)
    sub["family"] = [f for f, _ in fam_scale]
    sub["scale"] = [s for _, s in fam_scale]
    sub["length"] = sub["best_weighting"].map(effective_length)
    return sub


def _nocut_stats(window: pd.DataFrame, name: str, metric: str) -> pd.DataFrame:
    sub = _slice(window, name)
    if sub.empty:
        return pd.DataFrame(columns=list(GROUP_COLUMNS) + ["mean", "std"])
    stats = seed_statistics(sub, metrics=[metric])
    return stats[stats["weighting"] == "nocut"]


@_styled
def fig14_optimum_vs_level(
    optimum: pd.DataFrame,
    window: pd.DataFrame,
    *,
    metrics: Sequence[str] = ("f_clean_lowk_1", "f_clean_1"),
    levels_slice: str = "levels",
    noise_slice: str = "noise",
) -> Figure:
    """The best weighting and what it gains, against the error level.

    Parameters
    ----------
    optimum : pandas.DataFrame
        :func:`nonred.study.plan.optimum_table` of the study.
    window : pandas.DataFrame
        The study's window.csv (for the clean fraction without a cutoff).
    metrics : sequence of str, optional
        One column of panels per metric.
    levels_slice, noise_slice : str, optional
        The slices varying the error level and the noise.

    Returns
    -------
    Figure
        ``2 x len(metrics)`` panels: top, the effective length of the best
        weighting (error bars: the range of the weightings within one
        standard deviation; ``none`` = no cutoff) against the error scale F
        (``fiducialx{F}``; single error types as separate markers; points
        with noise at F = 1, slightly offset); bottom, the clean fraction of
        the best weighting (mean ± std over seeds) and without a cutoff.
        Error levels that have no positive scale (``none``) are not drawn.
    """
    metrics = list(metrics)
    fig, axes = new_figure(width=7.0, height=5.6, nrows=2, ncols=len(metrics), sharex=True, squeeze=False)
    opt_all = pd.concat([_optimum_points(optimum, s, m) for s in (levels_slice, noise_slice) for m in metrics])
    lengths = [x for x in opt_all.get("within_1sd_min_len", []) if np.isfinite(x)]
    lengths += [x for x in opt_all.get("within_1sd_max_len", []) if np.isfinite(x)]
    none_at = _none_position(lengths)
    lo = min(lengths) if lengths else none_at / 4
    hi = max(lengths) if lengths else none_at / 1.8
    legend: dict[str, Line2D] = {}
    scales_drawn: list[float] = []

    def length_y(v: np.ndarray) -> np.ndarray:
        return np.where(np.isfinite(v), v, none_at)

    for col, metric in enumerate(metrics):
        ax_len, ax_f = axes[0][col], axes[1][col]
        ax_len.set_title(METRIC_TITLES.get(metric, metric))
        lev = _optimum_points(optimum, levels_slice, metric)
        noi = _optimum_points(optimum, noise_slice, metric)
        if lev.empty:
            _not_run(ax_len, levels_slice, top=not noi.empty)
            _not_run(ax_f, levels_slice)
        nocut = pd.concat([_nocut_stats(window, levels_slice, metric), _nocut_stats(window, noise_slice, metric)])
        groups: list[tuple[str, pd.DataFrame, float]] = []
        for k, (family, part) in enumerate(sorted(lev.groupby("family"), key=lambda t: t[0] != "all")):
            groups.append((family, part, 1.0 + 0.04 * k))
        noisy = noi[noi["noise"] != NO_NOISE] if not noi.empty else noi
        if lev.empty and not noi.empty:
            noisy = noi  # without the levels slice, the noiseless point of the noise slice is the reference
        k = 0
        for name, part in noisy.groupby("noise", sort=False):
            k += name != NO_NOISE
            groups.append((f"noise {name}", part, 1.0 - 0.05 * k))
        n_noisy = 0
        for label, part, shift in groups:
            part = part[np.isfinite(part["scale"]) & (part["scale"] > 0)].sort_values("scale")
            if part.empty:
                continue
            x = part["scale"].to_numpy(float) * shift
            scales_drawn += list(part["scale"])
            if label == "all":
                colour, marker, ls, text = "tab:blue", "o", "-", "all types (fiducialxF)"
            elif label == f"noise {NO_NOISE}":
                colour, marker, ls, text = "tab:blue", "o", "none", "all types, no noise"
            elif label.startswith("noise "):
                colour, marker = _NOISE_STYLES[n_noisy % len(_NOISE_STYLES)]
                ls, text = "none", f"all types, {label}"
                n_noisy += 1
            else:
                colour, marker, ls, text = (
                    _SINGLE_COLOURS.get(label, "tab:gray"),
                    _SINGLE_MARKERS.get(label, "P"),
                    "none",
                    f"{label} only",
                )
            y = length_y(part["length"].to_numpy(float))
            ylo = length_y(part["within_1sd_min_len"].to_numpy(float))
            yhi = length_y(part["within_1sd_max_len"].to_numpy(float))
            ax_len.errorbar(
                x,
                y,
                yerr=[np.maximum(y - ylo, 0), np.maximum(yhi - y, 0)],
                color=colour,
                marker=marker,
                ls=ls,
                ms=5,
                capsize=2.5,
                lw=1.0,
            )
            ax_f.errorbar(
                x,
                part["best_mean"],
                yerr=np.nan_to_num(part["best_std"].to_numpy(float)),
                color=colour,
                marker=marker,
                ls=ls,
                ms=5,
                capsize=2.5,
                lw=1.0,
            )
            ref = nocut.merge(part[list(GROUP_COLUMNS) + ["scale"]], on=list(GROUP_COLUMNS)).sort_values("scale")
            if not ref.empty:
                ax_f.errorbar(
                    ref["scale"].to_numpy(float) * shift,
                    ref["mean"],
                    yerr=np.nan_to_num(ref["std"].to_numpy(float)),
                    color=colour,
                    marker=marker,
                    mfc="white",
                    ls=":" if ls != "none" else "none",
                    ms=5,
                    capsize=2.5,
                    lw=0.9,
                )
            legend.setdefault(text, Line2D([], [], color=colour, marker=marker, ls=ls, label=text))
        ax_len.set_yscale("log")
        ax_len.set_ylim(lo / 1.3, none_at * 1.3)
        _length_ticks(ax_len, lo, hi, none_at, axis="y")
        ax_f.set_ylim(-0.02, 1.02)
        ax_f.set_xlabel("error scale F (x fiducial)")
    axes[0][0].set_ylabel("best weighting: " + LENGTH_LABEL.replace("effective baseline ", "").replace("[", "\n["))
    axes[1][0].set_ylabel("clean fraction")
    for ax in axes[0][0], axes[1][0]:
        ax.set_xscale("log")
    if scales_drawn:
        lo_f, hi_f = min(scales_drawn), max(scales_drawn)
        ticks = [t for t in (0.1, 0.2, 0.25, 0.5, 1, 2, 4, 5, 10) if lo_f / 1.1 <= t <= hi_f * 1.1]
        axes[0][0].set_xlim(lo_f / 1.4, hi_f * 1.4)
        axes[1][0].xaxis.set_major_locator(FixedLocator(ticks))
        axes[1][0].xaxis.set_minor_locator(NullLocator())
        axes[1][0].set_xticklabels([f"{t:g}" for t in ticks])
    handles = list(legend.values())
    if handles:
        handles += [
            Line2D([], [], color="0.3", marker="o", ls="none", label="best weighting"),
            Line2D([], [], color="0.3", marker="o", mfc="white", ls="none", label="no cutoff"),
        ]
        fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 4), frameon=False)
    return fig


# --------------------------------------------------------------------------
# Fig. 15
# --------------------------------------------------------------------------
def _bars(
    ax: Axes,
    stats: pd.DataFrame,
    best: pd.DataFrame,
    series: list[tuple],
    labels: dict,
    styles: dict,
    weightings: list[str],
) -> None:
    n = len(series)
    width = 0.8 / max(n, 1)
    x0 = np.arange(len(weightings), dtype=float)
    for i, point in enumerate(series):
        rows = stats[stats[list(GROUP_COLUMNS)].apply(tuple, axis=1) == point].set_index("weighting")
        rows = rows.reindex(weightings)
        x = x0 - 0.4 + width * (i + 0.5)
        face, hatch = styles[point]
        ax.bar(
            x,
            rows["mean"].fillna(0.0),
            width=width * 0.92,
            yerr=np.nan_to_num(rows["std"].to_numpy(float)),
            color=face if hatch is None else "white",
            edgecolor=face,
            hatch=hatch,
            lw=0.6,
            error_kw={"lw": 0.6, "capsize": 1.2},
            label=labels[point],
        )
        b = best[best[list(GROUP_COLUMNS)].apply(tuple, axis=1) == point]
        if not b.empty and b["best_weighting"].iloc[0] in weightings:
            j = weightings.index(b["best_weighting"].iloc[0])
            top = rows["mean"].iloc[j] + np.nan_to_num(rows["std"].iloc[j])
            ax.plot(x[j], min(top + 0.04, 1.08), marker="*", color=face, ms=7, mec="k", mew=0.4, ls="none")
    # separators between binary cutoffs, Gaussian widths and no cutoff
    kinds = [parse_weighting(w)[0] for w in weightings]
    for j in range(1, len(kinds)):
        if kinds[j] != kinds[j - 1]:
            ax.axvline(j - 0.5, color="0.7", lw=0.6, ls=":")
    ax.set_xticks(x0)
    ax.set_xticklabels(weightings, rotation=45, ha="right", rotation_mode="anchor")
    ax.set_xlim(-0.6, len(weightings) - 0.4)
    ax.set_ylim(0, 1.12)


@_styled
def fig15_optimum_fields_gains(
    optimum: pd.DataFrame,
    window: pd.DataFrame,
    *,
    metrics: Sequence[str] = ("f_clean_lowk_1", "f_clean_1"),
    fields_slice: str = "fields",
    gains_slice: str = "gains",
) -> Figure:
    """The clean fraction of each weighting per field and per gain structure.

    Parameters
    ----------
    optimum : pandas.DataFrame
        :func:`nonred.study.plan.optimum_table` of the study (for the stars).
    window : pandas.DataFrame
        The study's window.csv.
    metrics : sequence of str, optional
        One column of panels per metric.
    fields_slice, gains_slice : str, optional
        The slices varying the field (drawn for noise ``none`` and smooth
        gains) and the gain structure.

    Returns
    -------
    Figure
        ``2 x len(metrics)`` panels: top, per field; bottom, per gain
        structure (filled bars with antenna errors, hatched without). Bars
        are the mean over seeds with a one-standard-deviation error bar;
        a star marks each series' best weighting.
    """
    metrics = list(metrics)
    fig, axes = new_figure(width=9.0, height=6.2, nrows=2, ncols=len(metrics), squeeze=False)
    for row, name in enumerate((fields_slice, gains_slice)):
        sub = _slice(window, name)
        if row == 0 and not sub.empty:
            sub = sub[(sub["noise"] == NO_NOISE) & (sub["gains"] == SMOOTH_GAINS)]
        for col, metric in enumerate(metrics):
            ax = axes[row][col]
            ax.set_title(f"{'fields' if row == 0 else 'gain structure'}: {METRIC_TITLES.get(metric, metric)}")
            if col == 0:
                ax.set_ylabel("clean fraction")
            if sub.empty:
                _not_run(ax, name)
                ax.set_xticks([])
                continue
            stats = seed_statistics(sub, metrics=[metric])
            best = _slice(optimum, name)
            best = best[best["metric"] == metric]
            weightings = sorted(
                stats["weighting"].unique(),
                key=lambda w: (
                    parse_weighting(w)[0] != "binary",
                    parse_weighting(w)[0] == "uniform",
                    weighting_order(w),
                ),
            )
            series = list(dict.fromkeys(stats[list(GROUP_COLUMNS)].itertuples(index=False, name=None)))
            cols = dict(zip(GROUP_COLUMNS, range(len(GROUP_COLUMNS))))
            if row == 0:
                series.sort(key=lambda p: (parse_field(p[cols["field"]]), p[cols["errors"]]))
                palette = mpl.colormaps["tab10"]
                fields = list(dict.fromkeys(p[cols["field"]] for p in series))
                styles = {p: (palette(fields.index(p[cols["field"]]) % 10), None) for p in series}
                multi_err = len({p[cols["errors"]] for p in series}) > 1
                labels = {p: p[cols["field"]] + (f", {p[cols['errors']]}" if multi_err else "") for p in series}
            else:
                gains = list(dict.fromkeys(p[cols["gains"]] for p in series))
                series.sort(key=lambda p: (p[cols["errors"]] == "none", gains.index(p[cols["gains"]]), p))
                palette = mpl.colormaps["Dark2"]
                styles = {
                    p: (palette(gains.index(p[cols["gains"]]) % 8), "////" if p[cols["errors"]] == "none" else None)
                    for p in series
                }
                labels = {p: f"{p[cols['gains']]}, errors {p[cols['errors']]}" for p in series}
            _bars(ax, stats, best, series, labels, styles, weightings)
            if col == len(metrics) - 1:
                handles = [
                    Patch(
                        facecolor=styles[p][0] if styles[p][1] is None else "white",
                        edgecolor=styles[p][0],
                        hatch=styles[p][1],
                        label=labels[p],
                    )
                    for p in series
                ]
                handles.append(
                    Line2D([], [], marker="*", color="0.5", mec="k", mew=0.4, ls="none", ms=7, label="best weighting")
                )
                ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=7)
    return fig


# --------------------------------------------------------------------------
# Fig. 17
# --------------------------------------------------------------------------
#: Colours of the beams slice's curves: the Airy reference black, the poly sets by perturbation.
_BEAM_COLOURS = {
    ("airy", "fiducial"): "black",
    ("poly", "fiducial"): "tab:blue",
    ("poly", "mainlobe-fiducial"): "tab:orange",
    ("poly", "stretch-fiducial"): "tab:green",
    ("poly", "rotation-fiducial"): "tab:gray",
    ("poly", "sidelobe-fiducial"): "tab:purple",
    ("poly", "polyoutlier"): "tab:red",
}


@_styled
def fig17_beams(
    window: pd.DataFrame,
    *,
    slice_name: str = "beams",
    metrics: Sequence[str] = ("f_clean_lowk_1", "f_clean_1"),
) -> Figure:
    """Clean fractions against the weighting, one curve per beam and perturbation set.

    Parameters
    ----------
    window : pandas.DataFrame
        The study's window.csv (columns of :func:`nonred.study.plan.seed_statistics`, ``beam`` among them).
    slice_name : str, optional
        The slice drawn (default ``beams``).
    metrics : sequence of str, optional
        One panel per metric (default: the low-k corner, then the whole window).

    Returns
    -------
    Figure
        Panels side by side sharing the y axis; x the effective baseline
        length of the weighting (binary cutoffs solid, Gaussian widths
        dashed, no cutoff a marker at the right), mean ± std over seeds.
    """
    metrics = list(metrics)
    fig, axes, sub = _length_panels(window, slice_name, metrics)
    if sub.empty:
        return fig
    stats = seed_statistics(sub, metrics=metrics)
    lo, hi, none_at = _length_span(stats)
    points = list(dict.fromkeys(zip(stats["beam"].astype(str), stats["errors"].astype(str))))
    spare = iter(mpl.colormaps["tab10"].colors)
    colours = {p: _BEAM_COLOURS.get(p) or next(spare) for p in points}
    for ax, metric in zip(axes, metrics):
        m = stats[stats["metric"] == metric]
        for point in points:
            rows = m[(m["beam"].astype(str) == point[0]) & (m["errors"].astype(str) == point[1])]
            names = list(rows["weighting"])
            rows = rows.iloc[sorted(range(len(names)), key=lambda i: weighting_order(names[i]))]
            for kind in ("binary", "gaussian", "uniform"):
                part = rows[rows["weighting"].map(lambda w: parse_weighting(w)[0]) == kind]
                if part.empty:
                    continue
                ls, marker = _KIND_STYLE[kind]
                x = np.where(np.isfinite(part["length"]), part["length"], none_at)
                y, sd = part["mean"].to_numpy(float), np.nan_to_num(part["std"].to_numpy(float))
                wide = point[1] == "fiducial"  # drawn wide: sets close to it (the outlier's) stay visible on top
                ax.errorbar(
                    x, y, yerr=sd, color=colours[point], ls=ls, marker=marker, ms=5 if wide else 3.5,
                    lw=2.6 if wide else 1.0, capsize=1.5, mfc="white" if kind == "gaussian" else colours[point],
                )  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlim(lo / 1.15, none_at * 1.2)
        _length_ticks(ax, lo, hi, none_at)
    handles = [
        Line2D([], [], color=colours[p], lw=2.6 if p[1] == "fiducial" else 1.5, label=f"{p[0]}, {p[1]}") for p in points
    ]
    n_seeds = int(stats["n_seeds"].max())
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=min(len(handles), 4),
        frameon=False,
        title=f"slice '{slice_name}': beam, errors; mean ± std over {n_seeds} seed{'s' if n_seeds != 1 else ''}",
        title_fontsize=8,
    )
    return fig

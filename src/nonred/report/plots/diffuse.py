"""Figure 18 (beyond the paper): the weighting study on the point sources alone and with the diffuse sky.

The diffuse Galactic emission is brightest on the shortest baselines, the
ones a short cutoff calibrates on (Kern et al. 2020 found unmodelled
diffuse flux to put spectral structure into HERA's gains). The figure puts
the clean fractions of the study slice ``diffuse`` side by side: each
weighting (in :func:`nonred.names.weighting_order`) on the x axis, one
line per sky (points only, points plus diffuse) and antenna errors (none,
fiducial), the mean over seeds with the seed scatter as error bars; one row
of panels per delay filter of the slice (none, then e.g. DAYENU), since
without a filter the diffuse wedge's leakage fills the window.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from nonred.names import weighting_label, weighting_order
from nonred.report.plots.study import METRIC_TITLES, _not_run, _slice
from nonred.report.plots.style import RC, new_figure
from nonred.study.plan import seed_statistics

__all__ = ["fig18_diffuse"]

_ERROR_COLOURS = {"none": "tab:blue", "fiducial": "tab:red"}
_SKY_STYLE = {False: ("-", "o"), True: ("--", "s")}


def fig18_diffuse(
    window: pd.DataFrame,
    *,
    slice_name: str = "diffuse",
    metrics: Sequence[str] = ("f_clean_1", "f_clean_lowk_1"),
) -> Figure:
    """Clean fraction against weighting, points only (solid) against points plus diffuse (dashed).

    Parameters
    ----------
    window : pandas.DataFrame
        ``results/study/window.csv`` (columns of :data:`nonred.study.plan.GROUP_COLUMNS`,
        ``seed``, ``weighting`` and the metrics; ``diffuse`` ``none`` or a diffuse sky's name;
        ``filter`` optional).
    slice_name : str, optional
        The study slice drawn.
    metrics : sequence of str, optional
        One column of panels per clean-fraction column.

    Returns
    -------
    Figure
        One panel per metric (columns) and delay filter of the slice (rows: ``none`` first); says so in the
        panels when the slice was not run.
    """
    sub = _slice(window, slice_name)
    have = sub is not None and not sub.empty
    if have and "filter" in sub.columns:
        filters = sorted(sub["filter"].astype(str).unique(), key=lambda f: (f != "none", f))
    else:
        filters = ["none"]
    with plt.rc_context(RC):
        fig, axes = new_figure(
            width=7.5, height=1.0 + 2.6 * len(filters), nrows=len(filters), ncols=len(metrics),
            sharey=True, sharex=True, squeeze=False,
        )  # fmt: skip
        for row, filt in zip(axes, filters):
            part = sub[sub["filter"].astype(str) == filt] if have and "filter" in sub.columns else sub
            for ax, metric in zip(row, metrics):
                title = METRIC_TITLES.get(metric, metric)
                ax.set_title(title if filt == "none" else f"{title}, delay filter {filt}", fontsize=9)
                ax.set_ylim(-0.02, 1.02)
                ax.grid(alpha=0.3)
                if not have:
                    _not_run(ax, slice_name)
                    continue
                _curves(ax, seed_statistics(part, metrics=[metric]))
            row[0].set_ylabel("clean fraction (mean over seeds)")
        for ax in axes[-1]:
            ax.set_xlabel("weighting: cutoff X, Gaussian gX [separations]")
        handles, labels = axes[0][0].get_legend_handles_labels()
        if handles:
            fig.legend(handles, labels, fontsize=7, loc="outside lower center", ncols=2)
        return fig


def _curves(ax, stats: pd.DataFrame) -> None:
    """One line per (errors, diffuse) of a slice's seed statistics, weightings in their order on the x axis."""
    names = sorted(stats["weighting"].unique(), key=weighting_order)
    x = {w: i for i, w in enumerate(names)}
    for (errors, diffuse), group in stats.groupby(["errors", "diffuse"], sort=True):
        with_diffuse = str(diffuse) != "none"
        line, marker = _SKY_STYLE[with_diffuse]
        group = group.sort_values("weighting", key=lambda s: s.map(weighting_order))
        std = np.nan_to_num(group["std"].to_numpy(dtype=float))
        sky = f"+ diffuse ({diffuse})" if with_diffuse else "points only"
        ax.errorbar(
            [x[w] for w in group["weighting"]],
            group["mean"].to_numpy(dtype=float),
            yerr=std,
            ls=line,
            marker=marker,
            ms=4,
            capsize=2,
            color=_ERROR_COLOURS.get(str(errors), "tab:gray"),
            label=f"errors {errors}, {sky}",
        )
    ax.set_xticks(range(len(names)), [_tick(w) for w in names])


def _tick(weighting: str) -> str:
    """A short x tick: ``3`` (cutoff), ``g3`` (Gaussian width), ``none``."""
    scale = weighting_label(weighting, style="scale")
    return f"g{scale}" if weighting.startswith("gauss") else scale

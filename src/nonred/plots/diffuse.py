"""Figure 18 (beyond the paper): the weighting study on the point sources alone and with the diffuse sky.

The diffuse Galactic emission is brightest on the shortest baselines, the
ones a short cutoff calibrates on (Kern et al. 2020 found unmodelled
diffuse flux to put spectral structure into HERA's gains). The figure puts
the clean fractions of the study slice ``diffuse`` side by side: each
weighting (in :func:`nonred.names.weighting_order`) on the x axis, one
line per sky (points only, points plus diffuse) and antenna errors (none,
fiducial), the mean over seeds with the seed scatter as error bars.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from nonred.names import weighting_label, weighting_order
from nonred.plots.study import METRIC_TITLES, _not_run, _slice
from nonred.plots.style import RC, new_figure
from nonred.study import seed_statistics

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
        ``results/study/window.csv`` (columns of :data:`nonred.study.GROUP_COLUMNS`,
        ``seed``, ``weighting`` and the metrics; ``diffuse`` ``none`` or a diffuse sky's name).
    slice_name : str, optional
        The study slice drawn.
    metrics : sequence of str, optional
        One panel per clean-fraction column.

    Returns
    -------
    Figure
        One panel per metric; says so in the panels when the slice was not run.
    """
    with plt.rc_context(RC):
        fig, axes = new_figure(width=7.5, height=3.6, ncols=len(metrics), sharey=True, squeeze=False)
        sub = _slice(window, slice_name)
        for ax, metric in zip(axes[0], metrics):
            ax.set_title(METRIC_TITLES.get(metric, metric), fontsize=9)
            ax.set_ylim(-0.02, 1.02)
            ax.grid(alpha=0.3)
            if sub is None or sub.empty:
                _not_run(ax, slice_name)
                continue
            stats = seed_statistics(sub, metrics=[metric])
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
            ax.set_xlabel("weighting: cutoff X, Gaussian gX [separations]")
        axes[0][0].set_ylabel("clean fraction (mean over seeds)")
        handles, labels = axes[0][0].get_legend_handles_labels()
        if handles:
            axes[0][-1].legend(handles, labels, fontsize=7, loc="lower left")
        return fig


def _tick(weighting: str) -> str:
    """A short x tick: ``3`` (cutoff), ``g3`` (Gaussian width), ``none``."""
    scale = weighting_label(weighting, style="scale")
    return f"g{scale}" if weighting.startswith("gauss") else scale

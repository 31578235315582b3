"""Fig. 19 (beyond the paper): the study's answer for HERA, every axis on and each switched off in turn.

The ablation slice ``hera`` (:mod:`nonred.study.answer`) runs one scenario with
every realism axis on and the same with one axis returned to the paper's
choice. The figure draws the clean fraction (mean over seeds, error bars
the seed standard deviation) against the weighting, ordered by effective
length (:func:`nonred.names.weighting_order`, no cutoff last), one curve
per scenario with the full scenario in bold black; two panels, the low-k
corner and the whole window.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib as mpl
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from nonred.names import weighting_label, weighting_order
from nonred.report.plots.study import METRIC_TITLES, _not_run, _slice, _styled
from nonred.report.plots.style import new_figure
from nonred.study.answer import ANSWER_METRICS, ANSWER_SLICE
from nonred.study.plan import FULL_SCENARIO, seed_statistics

__all__ = ["fig19_answer"]


def _tick(weighting: str) -> str:
    """A short x tick: ``3`` (cutoff), ``g3`` (Gaussian width), ``none``."""
    scale = weighting_label(weighting, style="scale")
    return f"g{scale}" if weighting.startswith("gauss") else scale


@_styled
def fig19_answer(
    window: pd.DataFrame,
    *,
    slice_name: str = ANSWER_SLICE,
    metrics: Sequence[str] = ANSWER_METRICS,
) -> Figure:
    """Clean fraction against weighting, one curve per scenario of the ablation slice.

    Parameters
    ----------
    window : pandas.DataFrame
        ``results/study/window.csv`` (columns of :func:`nonred.study.plan.seed_statistics`, ``scenario`` among them).
    slice_name : str, optional
        The ablation slice drawn (default :data:`nonred.study.answer.ANSWER_SLICE`).
    metrics : sequence of str, optional
        One panel per metric (default: the low-k corner, then the whole window).

    Returns
    -------
    Figure
        Panels side by side sharing the y axis; x the weightings of the
        slice in order of effective length, y the seed mean with the seed
        standard deviation as error bars (none for a single seed); the
        ``full`` scenario bold black, each ablation a colour, slightly
        offset in x so the bars do not overlap. Says so in the panels when
        the slice was not run.
    """
    metrics = list(metrics)
    fig, axes = new_figure(width=7.5, height=3.8, ncols=len(metrics), sharey=True, squeeze=False)
    sub = _slice(window, slice_name)
    for ax, metric in zip(axes[0], metrics):
        ax.set_title(METRIC_TITLES.get(metric, metric), fontsize=9)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        if sub is None or sub.empty:
            _not_run(ax, slice_name)
    axes[0][0].set_ylabel("clean fraction (mean over seeds)")
    if sub is None or sub.empty:
        return fig
    if "scenario" not in sub.columns:
        sub = sub.assign(scenario=FULL_SCENARIO)
    stats = seed_statistics(sub, metrics=metrics)
    names = sorted(stats["weighting"].unique(), key=weighting_order)
    x = {w: i for i, w in enumerate(names)}
    scenarios = list(dict.fromkeys(stats["scenario"]))
    ablations = [s for s in scenarios if s != FULL_SCENARIO]
    colours = dict(zip(ablations, mpl.colormaps["tab10"].colors))
    step = 0.5 / max(len(scenarios), 1)
    for ax, metric in zip(axes[0], metrics):
        m = stats[stats["metric"] == metric]
        for i, scenario in enumerate(scenarios):
            rows = m[m["scenario"] == scenario]
            rows = rows.iloc[sorted(range(len(rows)), key=lambda i, r=rows: weighting_order(r["weighting"].iloc[i]))]
            full = scenario == FULL_SCENARIO
            offset = (i - (len(scenarios) - 1) / 2) * step
            ax.errorbar(
                [x[w] + offset for w in rows["weighting"]],
                rows["mean"].to_numpy(dtype=float),
                yerr=np.nan_to_num(rows["std"].to_numpy(dtype=float)),
                color="black" if full else colours[scenario],
                lw=2.4 if full else 1.0,
                marker="o" if full else "s",
                ms=4.5 if full else 3.0,
                capsize=2,
                zorder=4 if full else 3,
                label="full (every axis on)" if full else scenario,
            )
        ax.set_xticks(range(len(names)), [_tick(w) for w in names])
        if len(names) > 8:  # 13 weightings: upright labels run into each other (g1.5 beside 2.31)
            ax.tick_params(axis="x", labelsize=7, labelrotation=45)
            for label in ax.get_xticklabels():
                label.set_horizontalalignment("right")
                label.set_rotation_mode("anchor")
        ax.set_xlabel("weighting: cutoff X, Gaussian gX [separations]")
    handles, labels = axes[0][0].get_legend_handles_labels()
    n_seeds = int(stats["n_seeds"].max())
    fig.legend(
        handles,
        labels,
        loc="outside lower center",
        ncols=min(len(handles), 4),
        frameon=False,
        fontsize=7,
        title=f"slice '{slice_name}': scenario; mean ± std over {n_seeds} seed{'s' if n_seeds != 1 else ''}",
        title_fontsize=8,
    )
    return fig

"""Fig. 16: the weighting study under HERA's calibration practice (smoothed gain solutions).

The ``practice`` slice of the study calibrates every weighting, then
smooths each solution over frequency as hera_cal's ``smooth_cal`` does
(:mod:`nonred.calibrate.smoothing`), with and without a season of thermal noise and
with and without a 300 ns cable reflection that redcal tracks. The figure
draws, for the fiducial antenna errors, the clean fractions (mean and
standard deviation over seeds) against the weighting, one colour per
smoother and one line style per gain structure; columns are the noise
levels, rows the whole window and its low-k corner.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from nonred.names import weighting_order
from nonred.report.plots.study import METRIC_TITLES, _not_run, _slice, _styled
from nonred.report.plots.style import new_figure
from nonred.study.plan import seed_statistics

__all__ = ["fig16_practice"]

#: Colour of each smoother (others cycle through the remaining tab colours).
_SMOOTH_COLOURS = {"none": "0.15", "dpss10": "tab:blue", "dpss30": "tab:orange"}
_SPARE = ("tab:green", "tab:red", "tab:purple", "tab:brown")
_GAIN_STYLES = ("-", "--", ":", "-.")


def _colour(smoother: str, order: list[str]) -> str:
    if smoother in _SMOOTH_COLOURS:
        return _SMOOTH_COLOURS[smoother]
    extra = [s for s in order if s not in _SMOOTH_COLOURS]
    return _SPARE[extra.index(smoother) % len(_SPARE)]


@_styled
def fig16_practice(
    window: pd.DataFrame,
    *,
    slice_name: str = "practice",
    errors: str = "fiducial",
    metrics: tuple[str, ...] = ("f_clean_1", "f_clean_lowk_1"),
) -> Figure:
    """Clean fractions against the weighting, one curve per smoother and gain structure.

    Parameters
    ----------
    window : pandas.DataFrame
        The study's window.csv (columns of :data:`nonred.study.plan.WINDOW_COLUMNS`).
    slice_name : str, optional
        The slice drawn (default ``practice``).
    errors : str, optional
        The antenna errors drawn (default ``fiducial``).
    metrics : tuple of str, optional
        One row of panels per metric.

    Returns
    -------
    Figure
        ``len(metrics)`` rows by one column per noise level of the slice.
    """
    sub = _slice(window, slice_name)
    if not sub.empty:
        sub = sub[sub["errors"].astype(str) == errors]
    noises = list(dict.fromkeys(sub["noise"].astype(str))) if not sub.empty else ["none"]
    fig, axes = new_figure(
        width=7.5, height=2.3 * len(metrics) + 1.0, nrows=len(metrics), ncols=len(noises), sharex=True, sharey=True
    )
    axes = np.atleast_2d(np.asarray(axes, dtype=object).reshape(len(metrics), len(noises)))
    for ax in axes.flat:
        ax.set_ylim(-0.02, 1.02)
    for r, metric in enumerate(metrics):
        axes[r, 0].set_ylabel(f"clean fraction\n{METRIC_TITLES.get(metric, metric)}", fontsize=8)
    if sub.empty:
        for ax in axes.flat:
            _not_run(ax, slice_name)
        return fig

    stats = seed_statistics(sub, metrics=list(metrics))
    weightings = sorted(stats["weighting"].unique(), key=weighting_order)
    x_of = {w: i for i, w in enumerate(weightings)}
    smoothers = list(dict.fromkeys(sub["smoothing"].astype(str)))
    gains = list(dict.fromkeys(sub["gains"].astype(str)))
    for c, noise in enumerate(noises):
        axes[0, c].set_title(f"noise: {noise}", fontsize=9)
        for r, metric in enumerate(metrics):
            ax = axes[r, c]
            part = stats[(stats["metric"] == metric) & (stats["noise"] == noise)]
            for smoother in smoothers:
                for g, gain in enumerate(gains):
                    rows = part[(part["smoothing"] == smoother) & (part["gains"] == gain)]
                    if rows.empty:
                        continue
                    rows = rows.assign(x=rows["weighting"].map(x_of)).sort_values("x")
                    s = rows["std"].to_numpy(float)
                    ax.errorbar(
                        rows["x"].to_numpy(float),
                        rows["mean"].to_numpy(float),
                        yerr=np.where(np.isfinite(s), s, 0.0),
                        color=_colour(smoother, smoothers),
                        ls=_GAIN_STYLES[g % len(_GAIN_STYLES)],
                        marker="o",
                        ms=3.0,
                        lw=1.1,
                        capsize=1.5,
                    )
            ax.set_xticks(range(len(weightings)))
            ax.set_xticklabels(weightings, fontsize=7, rotation=35, ha="right")
    for ax in axes[-1]:
        ax.set_xlabel("weighting", fontsize=8)
    handles = [Line2D([], [], color=_colour(s, smoothers), lw=1.5, label=f"smoothing {s}") for s in smoothers]
    handles += [
        Line2D([], [], color="0.4", ls=_GAIN_STYLES[g % 4], label=f"gains {gain}") for g, gain in enumerate(gains)
    ]
    n_seeds = int(stats["n_seeds"].max())
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=min(len(handles), 5),
        frameon=False,
        title=(
            f"slice '{slice_name}', {errors} errors: mean ± std over {n_seeds} seed{'s' if n_seeds != 1 else ''}; "
            "cutX: binary cutoff, gaussX: Gaussian width (X in separations)"
        ),
        title_fontsize=8,
    )
    return fig

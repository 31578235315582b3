"""Figure 2: how far nominally redundant visibilities scatter.

For one redundant group, the spread of the true (non-redundant)
visibilities of its baselines is measured against the error-free
visibility of the group, per channel.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from nonred.analyse.metrics import redundancy_scatter
from nonred.names import ERROR_TYPES, LEVELS
from nonred.report.plots.style import new_figure

__all__ = ["fig02_redundancy_scatter"]

_TYPE_TITLE = {
    "position": "Antenna position",
    "beamsize": "Beam size",
    "pointing": "Beam pointing",
    "mainlobe": "Main-lobe width",
    "stretch": "Beam stretch",
    "rotation": "Beam rotation",
    "sidelobe": "Sidelobes",
}
#: A scatter below this is rounding (vis_true and vis_redundant take different sums): drawn as "redundant".
_REDUNDANT = 1e-10
_LEVEL_STYLE = {"low": ("C0", "-"), "fiducial": ("C1", "--"), "high": ("C3", ":")}


def fig02_redundancy_scatter(
    datasets: Mapping[tuple[str, str], xr.Dataset], *, group: int, types: Sequence[str] = ERROR_TYPES
) -> Figure:
    """Figure 2: scatter of a group's visibilities for each error type and level.

    Parameters
    ----------
    datasets : mapping
        ``{(type, level): dataset}`` with type in
        :data:`nonred.names.ERROR_TYPES` and level in
        :data:`nonred.names.LEVELS` (the ``{type}-{level}`` scenarios);
        missing combinations are left out of their panel.
    group : int
        Redundant group drawn (e.g. 0, a 14.6 m group of the HERA core).
    types : sequence of str, optional
        The error types, one panel each (default the paper's three; the
        poly beam's figure passes :data:`nonred.names.POLY_ERROR_TYPES`).

    Returns
    -------
    matplotlib.figure.Figure
        One panel per type (the paper: position, beam size, pointing), one line per level,
        ``std / |V_redundant|`` against frequency in MHz on a log axis.
    """
    types = tuple(types)
    bad = [key for key in datasets if key[0] not in types or key[1] not in LEVELS]
    if bad:
        raise ValueError(f"unknown (type, level) keys {bad}; types {types}, levels {LEVELS}")
    if not datasets:
        raise ValueError("no datasets to draw")
    fig, axes = new_figure(width=7.0 * len(types) / 3, height=2.6, ncols=len(types), sharey=True)
    axes = np.atleast_1d(axes)
    length = None
    for ax, typ in zip(axes, types):
        redundant = []
        for lev in LEVELS:
            ds = datasets.get((typ, lev))
            if ds is None:
                continue
            ratio = redundancy_scatter(ds, group)
            if not np.max(ratio) > _REDUNDANT:
                # e.g. rotation alone on a round beam: redundant to rounding, which would stretch the log axis
                redundant.append(ds["freq"].values / 1e6)
                continue
            colour, style = _LEVEL_STYLE[lev]
            ax.plot(ds["freq"].values / 1e6, ratio, color=colour, ls=style, label=lev)
            if length is None and "antpos_true" in ds:
                length = _group_length(ds, group)
        if redundant and not ax.lines:  # say it once, on the panel's own frequency axis
            ax.text(0.5, 0.5, "redundant\n(scatter < 1e-10)", transform=ax.transAxes, ha="center", color="0.4")
            ax.set_xlim(float(np.min(redundant[0])), float(np.max(redundant[0])))
        ax.set_yscale("log")
        ax.set_title(_TYPE_TITLE[typ])
        ax.set_xlabel("Frequency [MHz]")
        ax.grid(True, which="major", alpha=0.3)
    axes[0].set_ylabel(r"$\sigma(V_{ij}) / |V^{\rm no\ err}|$")
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, title="error level", loc="outside right center")
    if length is not None:
        fig.suptitle(f"Group {group} ({length:.1f} m baselines)")
    return fig


def _group_length(ds: xr.Dataset, group: int) -> float:
    """Length of a group, m: the median over its baselines of the true lengths."""
    members = np.flatnonzero(ds["bl_group"].values == int(group))
    pos = ds["antpos_true"].values
    vec = pos[ds["ant2"].values[members]] - pos[ds["ant1"].values[members]]
    return float(np.median(np.linalg.norm(vec, axis=1)))

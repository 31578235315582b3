"""Figures 1 (the array) and 9 (unique baselines and the cutoffs)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from nonred.instrument.layout import Layout
from nonred.report.plots.style import new_figure

__all__ = ["fig01_layout", "fig09_redundancy"]

_SECTOR_COLOURS = ("#1b6ca8", "#d1495b", "#edae49")
_SECTOR_NAMES = ("unshifted sector", "east sector", "north-west sector")


def fig01_layout(layout: Layout, *, sector: np.ndarray, dish_diameter: float = 14.0) -> Figure:
    """Antenna positions of a split core, one colour per sector.

    Parameters
    ----------
    layout : Layout
    sector : ndarray of int, shape (n_ant,)
        Sector labels from :func:`nonred.instrument.layout.hex_sectors`.
    dish_diameter : float
        Drawn size of each dish, m (HERA's dishes are 14 m across).
    """
    fig, ax = new_figure(width=5.0, height=5.2)
    pos = layout.antpos
    for k in np.unique(sector):
        sel = sector == k
        patches = [Circle((x, y), dish_diameter / 2.0) for x, y in pos[sel, :2]]
        ax.add_collection(
            PatchCollection(patches, facecolor=_SECTOR_COLOURS[k % 3], edgecolor="k", linewidth=0.3, alpha=0.85)
        )
        ax.plot([], [], "o", color=_SECTOR_COLOURS[k % 3], label=f"{_SECTOR_NAMES[k % 3]} ({sel.sum()})")
    pad = dish_diameter
    ax.set_xlim(pos[:, 0].min() - pad, pos[:, 0].max() + pad)
    ax.set_ylim(pos[:, 1].min() - pad, pos[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("East (m)")
    ax.set_ylabel("North (m)")
    ax.set_title(f"{layout.n_ant} antennas, separation {layout.sep:g} m")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, frameon=False, fontsize=7)
    return fig


def fig09_redundancy(layout: Layout, *, cutoffs: Sequence[float]) -> Figure:
    """Unique baselines coloured by redundancy, with a circle per cutoff.

    Every unique baseline is drawn twice (``b`` and ``-b``), so the
    uv-plane is shown whole; the colour is the number of baselines in the
    group. Each cutoff (multiples of ``layout.sep``) is a circle enclosing
    the groups it keeps.
    """
    fig, ax = new_figure(width=5.6, height=4.8)
    gv = np.concatenate([layout.group_vector, -layout.group_vector])
    count = np.concatenate([layout.group_count, layout.group_count])
    order = np.argsort(count, kind="stable")
    sc = ax.scatter(
        gv[order, 0], gv[order, 1], c=count[order], s=4, cmap="viridis", norm=LogNorm(vmin=1, vmax=count.max())
    )
    fig.colorbar(sc, ax=ax, label="baselines per unique baseline")
    theta = np.linspace(0, 2 * np.pi, 361)
    for c in cutoffs:
        r = float(c) * layout.sep
        ax.plot(r * np.cos(theta), r * np.sin(theta), "k-", lw=0.7)
        ax.annotate(f"{float(c):g}×", (r * np.cos(np.pi / 4), r * np.sin(np.pi / 4)), fontsize=7, ha="left")
    ax.set_aspect("equal")
    ax.set_xlabel("East baseline component (m)")
    ax.set_ylabel("North baseline component (m)")
    ax.set_title(f"{layout.n_group} unique baselines of {layout.n_bl:,}")
    return fig

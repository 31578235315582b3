"""Cylindrical power-spectrum figures (Orosz et al. 2019, Figs. 4, 6, 7, 8, 11, 12).

Every panel shows ``log10 P`` (mK^2 (Mpc/h)^3) against ``k_perp`` (x) and
``k_par`` (y), both in h/Mpc on linear axes, with the horizon line in black
and, when a 21 cm signal is given, contours where the foreground power equals
the signal (cyan) and a tenth of it (orange). Difference panels show
``P_a - P_b``: its positive part on the same logarithmic scale, cells where
it is zero or negative in white; the figure functions draw no signal
contours on difference panels.

Colour scales
-------------
* Fig. 4 spans the full dynamic range of its panels (:func:`full_range`):
  from the decade below the smallest positive power, limited to
  :data:`FULL_DECADES` decades, up to the decade above the largest.
* The other figures use a *compressed* range tied to the 21 cm signal
  (:func:`compressed_range`): from :data:`COMPRESS_BELOW` decades under the
  weakest signal in the EoR window up to :data:`COMPRESS_ABOVE` decades over
  its strongest, rounded out to whole decades. The wedge saturates, the
  window shows detail, as in the paper. Without a signal, the range is
  :data:`COMPRESS_SPAN` decades ending at the window's 99th percentile.

All panels of a figure share one colour scale and one colourbar. The figure
functions return a :class:`matplotlib.figure.Figure` and never save it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from nonred.analyse.metrics import signal_on_grid, window_mask
from nonred.names import as_cutoff, weighting_label
from nonred.report.plots.style import RC, new_figure

__all__ = [
    "FULL_DECADES",
    "COMPRESS_BELOW",
    "COMPRESS_ABOVE",
    "COMPRESS_SPAN",
    "power_difference",
    "full_range",
    "compressed_range",
    "pspec_panel",
    "fig04_beams",
    "fig06_fiducial",
    "fig07_error_grid",
    "fig08_array_sizes",
    "fig11_cutoffs",
    "fig12_cutoff_comparison",
]

#: Largest number of decades shown by the full-range scale of Fig. 4.
FULL_DECADES = 14
#: Decades of the compressed scale below the weakest window signal.
COMPRESS_BELOW = 1
#: Decades of the compressed scale above the strongest window signal.
COMPRESS_ABOVE = 3
#: Span (decades) of the compressed scale when no signal is given.
COMPRESS_SPAN = 8

#: Contour colours: foreground = signal, foreground = 0.1 x signal.
CONTOUR_STYLE = ((0.0, "cyan"), (-1.0, "orange"))

DEFAULT_CMAP = "viridis"
KPERP_LABEL = r"$k_\perp$ [$h\,\mathrm{Mpc}^{-1}$]"
KPAR_LABEL = r"$k_\parallel$ [$h\,\mathrm{Mpc}^{-1}$]"
CBAR_LABEL = r"$\log_{10} P$ [mK$^2$ ($h^{-1}$Mpc)$^3$]"
DIFF_NOTE = r"$\Delta P$"

ERROR_TYPES = ("position", "beamsize", "pointing")
ERROR_LEVELS = ("low", "fiducial", "high")
_TYPE_TITLE = {
    "position": "position",
    "beamsize": "beam size",
    "pointing": "pointing",
    "mainlobe": "main lobe",
    "stretch": "stretch",
    "rotation": "rotation",
    "sidelobe": "sidelobes",
}


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------
def _check(pspec: xr.Dataset, what: str = "pspec") -> None:
    if not isinstance(pspec, xr.Dataset):
        raise TypeError(f"{what} must be an xarray.Dataset, got {type(pspec)!r}")
    for name in ("power", "horizon"):
        if name not in pspec:
            raise ValueError(f"{what} has no {name!r} variable")
    if pspec["power"].dims != ("kperp", "kpar"):
        raise ValueError(f"{what} power must have dims ('kperp', 'kpar'), got {pspec['power'].dims}")


def power_difference(a: xr.Dataset, b: xr.Dataset) -> xr.Dataset:
    """``a`` with its power replaced by ``a.power - b.power`` (same grid).

    Parameters
    ----------
    a, b : xarray.Dataset
        Cylindrical power spectra on identical ``kperp`` and ``kpar`` grids.

    Returns
    -------
    xarray.Dataset
    """
    _check(a, "a")
    _check(b, "b")
    for dim in ("kperp", "kpar"):
        if a.sizes[dim] != b.sizes[dim] or not np.allclose(a[dim].values, b[dim].values, rtol=1e-9, atol=0):
            raise ValueError(f"cannot difference power spectra on different {dim} grids")
    out = a.copy()
    out["power"] = (("kperp", "kpar"), a["power"].values - b["power"].values, dict(a["power"].attrs))
    out.attrs["difference"] = "power = a - b"
    return out


def full_range(*pspecs: xr.Dataset, decades: int = FULL_DECADES) -> tuple[float, float]:
    """Whole-decade colour limits (log10) covering all positive power.

    Parameters
    ----------
    *pspecs : xarray.Dataset
    decades : int, optional
        At most this many decades below the top.

    Returns
    -------
    vmin, vmax : float
    """
    if not pspecs:
        raise ValueError("full_range needs at least one power spectrum")
    vals = np.concatenate([np.ravel(p["power"].values) for p in pspecs])
    pos = vals[np.isfinite(vals) & (vals > 0)]
    if pos.size == 0:
        raise ValueError("no positive power to scale the colours")
    vmax = math.ceil(math.log10(pos.max()))
    vmin = max(math.floor(math.log10(pos.min())), vmax - int(decades))
    return float(vmin), float(vmax)


def compressed_range(pspec: xr.Dataset, signal: xr.Dataset | None = None) -> tuple[float, float]:
    """Compressed colour limits (log10) showing the EoR window in detail.

    With a signal: ``floor(log10 S_min) - COMPRESS_BELOW`` to
    ``ceil(log10 S_max) + COMPRESS_ABOVE`` over the window cells of ``pspec``
    (:func:`nonred.analyse.metrics.window_mask`). Without one: the
    :data:`COMPRESS_SPAN` decades ending at the ceiling of the 99th
    percentile of the window's positive power.

    Parameters
    ----------
    pspec : xarray.Dataset
    signal : xarray.Dataset, optional
        21 cm ``P(k)`` (dim ``k``, variable ``power``).

    Returns
    -------
    vmin, vmax : float
    """
    _check(pspec)
    win = window_mask(pspec).values
    if not win.any():
        win = np.ones_like(win)
    if signal is not None:
        s = signal_on_grid(pspec, signal).values[win]
        return float(math.floor(math.log10(s.min())) - COMPRESS_BELOW), float(
            math.ceil(math.log10(s.max())) + COMPRESS_ABOVE
        )
    p = pspec["power"].values[win]
    p = p[np.isfinite(p) & (p > 0)]
    if p.size == 0:
        raise ValueError("no positive power in the window to scale the colours")
    vmax = math.ceil(math.log10(np.percentile(p, 99)))
    return float(vmax - COMPRESS_SPAN), float(vmax)


def _log_power(power: np.ndarray) -> np.ma.MaskedArray:
    with np.errstate(divide="ignore", invalid="ignore"):
        logp = np.log10(power)
    return np.ma.masked_invalid(np.where(power > 0, logp, np.nan))


# --------------------------------------------------------------------------
# One panel
# --------------------------------------------------------------------------
def pspec_panel(
    ax: Axes,
    pspec: xr.Dataset,
    *,
    signal: xr.Dataset | None = None,
    vmin: float,
    vmax: float,
    cmap: str = DEFAULT_CMAP,
    diff: bool = False,
    title: str | None = None,
):
    """Draw one cylindrical power spectrum on ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    pspec : xarray.Dataset
        ``power`` (kperp, kpar), ``horizon`` (kperp) and the coordinates.
        In difference mode its ``power`` is ``P_a - P_b``
        (:func:`power_difference`).
    signal : xarray.Dataset, optional
        21 cm ``P(k)``; when given, contours foreground = signal (cyan) and
        = 0.1 x signal (orange) are drawn (for a difference, of the
        difference's positive part).
    vmin, vmax : float
        Colour limits in log10 mK^2 (Mpc/h)^3.
    cmap : str, optional
        Matplotlib colour map; zero/negative cells are drawn white.
    diff : bool, optional
        Difference mode: annotate the panel as a difference.
    title : str, optional

    Returns
    -------
    matplotlib.collections.QuadMesh
        The colour mesh (for a colourbar).
    """
    _check(pspec)
    if not (math.isfinite(vmin) and math.isfinite(vmax) and vmin < vmax):
        raise ValueError(f"need finite vmin < vmax, got {vmin}, {vmax}")
    kperp = np.asarray(pspec["kperp"].values, dtype=float)
    kpar = np.asarray(pspec["kpar"].values, dtype=float)
    power = np.asarray(pspec["power"].values, dtype=float)
    colors = plt.get_cmap(cmap).with_extremes(bad="white")
    mesh = ax.pcolormesh(
        kperp, kpar, _log_power(power).T, shading="nearest", cmap=colors, vmin=vmin, vmax=vmax, rasterized=True
    )
    ax.plot(kperp, np.asarray(pspec["horizon"].values), color="black", lw=1.0)
    if signal is not None:
        sig = signal_on_grid(pspec, signal).values
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(power > 0, np.log10(power / sig), -300.0)
        for level, color in CONTOUR_STYLE:
            if ratio.min() < level < ratio.max() and kperp.size > 1 and kpar.size > 1:
                ax.contour(kperp, kpar, ratio.T, levels=[level], colors=[color], linewidths=0.8, linestyles="solid")
    dk = 0.5 * (kperp[1] - kperp[0]) if kperp.size > 1 else 0.5 * kperp[0]
    ax.set_xlim(max(0.0, kperp[0] - dk), kperp[-1] + (0.5 * (kperp[-1] - kperp[-2]) if kperp.size > 1 else dk))
    ax.set_ylim(0.0, kpar[-1])
    ax.set_xlabel(KPERP_LABEL)
    ax.set_ylabel(KPAR_LABEL)
    if title is not None:
        ax.set_title(title)
    if diff:
        ax.text(
            0.97,
            0.03,
            DIFF_NOTE + " > 0",
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize="small",
            bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.5},
        )
    return mesh


# --------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------
def _grid_figure(
    panels: list[tuple[xr.Dataset, str, bool]],
    *,
    nrows: int,
    ncols: int,
    width: float,
    height: float,
    vmin: float,
    vmax: float,
    signal: xr.Dataset | None,
) -> Figure:
    with plt.rc_context(RC):
        fig, axes = new_figure(
            width=width, height=height, nrows=nrows, ncols=ncols, sharex=True, sharey=True, squeeze=False
        )
        mesh = None
        flat = list(axes.ravel())
        for ax, (ds, title, diff) in zip(flat, panels):
            # difference panels get no signal contours (the sign of a difference
            # of two noise floors flips cell to cell, so they would be clutter)
            mesh = pspec_panel(ax, ds, signal=None if diff else signal, vmin=vmin, vmax=vmax, diff=diff, title=title)
        for ax in flat[len(panels) :]:
            ax.set_visible(False)
        for i, ax in enumerate(flat[: len(panels)]):
            r, c = divmod(i, ncols)
            if c:
                ax.set_ylabel("")
            if r < nrows - 1 and i + ncols < len(panels):
                ax.set_xlabel("")
        # shared x-limits: widest panel
        x_hi = max(ax.get_xlim()[1] for ax in flat[: len(panels)])
        x_lo = min(ax.get_xlim()[0] for ax in flat[: len(panels)])
        flat[0].set_xlim(x_lo, x_hi)
        fig.colorbar(mesh, ax=flat[: len(panels)], label=CBAR_LABEL, shrink=0.9)
    return fig


def fig04_beams(
    gaussian: xr.Dataset, airy: xr.Dataset, *, signal: xr.Dataset | None, poly: xr.Dataset | None = None
) -> Figure:
    """Fig. 4: error-free power spectra with Gaussian and Airy beams (full range), and the HERA poly beam.

    Parameters
    ----------
    gaussian, airy : xarray.Dataset
        Power spectra of a perfectly redundant, perfectly calibrated array.
    signal : xarray.Dataset or None
        21 cm ``P(k)`` for the contours.
    poly : xarray.Dataset, optional
        The same for HERA's fitted beam (:mod:`nonred.instrument.polybeam`): a third panel.
    """
    _check(gaussian, "gaussian")
    _check(airy, "airy")
    panels = [(gaussian, "Gaussian beam", False), (airy, "Airy beam", False)]
    if poly is not None:
        _check(poly, "poly")
        panels.append((poly, "HERA beam (poly fit)", False))
    vmin, vmax = full_range(*(p[0] for p in panels))
    return _grid_figure(
        panels,
        nrows=1,
        ncols=len(panels),
        width=3.5 * len(panels) / 2,
        height=2.2,
        vmin=vmin,
        vmax=vmax,
        signal=signal,
    )


def fig06_fiducial(no_errors: xr.Dataset, fiducial: xr.Dataset, *, signal: xr.Dataset | None) -> Figure:
    """Fig. 6: no errors, fiducial errors, and their difference (fiducial - none).

    Parameters
    ----------
    no_errors, fiducial : xarray.Dataset
        Redundantly calibrated power spectra without and with the fiducial
        antenna-to-antenna variation, on the same grid.
    signal : xarray.Dataset or None
    """
    diff = power_difference(fiducial, no_errors)
    vmin, vmax = compressed_range(no_errors, signal)
    panels = [
        (no_errors, "no errors", False),
        (fiducial, "fiducial errors", False),
        (diff, "fiducial $-$ no errors", True),
    ]
    return _grid_figure(panels, nrows=1, ncols=3, width=7.0, height=2.5, vmin=vmin, vmax=vmax, signal=signal)


def fig07_error_grid(
    grid: Mapping[tuple[str, str], xr.Dataset], *, signal: xr.Dataset | None, types: Sequence[str] = ERROR_TYPES
) -> Figure:
    """Fig. 7: one error type per column, one level per row.

    Parameters
    ----------
    grid : mapping
        ``(type, level) -> Dataset`` with type in ``types`` and level in
        low, fiducial, high (all needed).
    signal : xarray.Dataset or None
    types : sequence of str, optional
        The columns (default the paper's position, beamsize, pointing; the
        poly beam's figure passes mainlobe, stretch, rotation, sidelobe).
    """
    types = tuple(types)
    missing = [(t, lv) for lv in ERROR_LEVELS for t in types if (t, lv) not in grid]
    if missing:
        raise ValueError(f"fig07 needs all {3 * len(types)} (type, level) spectra; missing {missing}")
    panels = [(grid[(t, lv)], f"{_TYPE_TITLE.get(t, t)}, {lv}", False) for lv in ERROR_LEVELS for t in types]
    vmin, vmax = compressed_range(grid[(types[0], "low")], signal)
    return _grid_figure(
        panels, nrows=3, ncols=len(types), width=7.0 * len(types) / 3, height=6.6, vmin=vmin, vmax=vmax, signal=signal
    )


def _sep(ds: xr.Dataset) -> float | None:
    if "bl_length" in ds:
        return float(np.min(ds["bl_length"].values))
    return None


def fig08_array_sizes(half: xr.Dataset, hera: xr.Dataset, double: xr.Dataset, *, signal: xr.Dataset | None) -> Figure:
    """Fig. 8: fiducial errors on the half-size, HERA and double-size cores.

    The panels share their axes, so the ``k_perp`` reach of each array can
    be compared (the x range is that of the largest array).

    Parameters
    ----------
    half, hera, double : xarray.Dataset
    signal : xarray.Dataset or None
    """
    panels = []
    for ds, name in ((half, "half-size core"), (hera, "HERA core"), (double, "double-size core")):
        _check(ds, name)
        sep = _sep(ds)
        panels.append((ds, f"{name} ({sep:g} m)" if sep is not None else name, False))
    vmin, vmax = compressed_range(hera, signal)
    return _grid_figure(panels, nrows=1, ncols=3, width=7.0, height=2.5, vmin=vmin, vmax=vmax, signal=signal)


def _cut_value(key: str) -> float:
    try:
        cut = as_cutoff(key)
    except ValueError as exc:
        raise ValueError(f"cannot read a cutoff from {key!r}; use 'cut3', '6', 'nocut' or 'none'") from exc
    return math.inf if cut is None else cut


def _cut_title(key: str) -> str:
    v = _cut_value(key)
    return "no cutoff" if math.isinf(v) else rf"{weighting_label(v, style='scale')}$\times$ cutoff"


def fig11_cutoffs(by_cut: Mapping[str, xr.Dataset], *, signal: xr.Dataset | None) -> Figure:
    """Fig. 11: fiducial errors calibrated with several baseline-length cutoffs.

    Parameters
    ----------
    by_cut : mapping
        ``cut -> Dataset``, keys as the ``{cut}`` wildcard (``"cut3"``, ...,
        ``"nocut"``; ``"3"`` and ``"none"`` are accepted too). Panels are
        ordered by cutoff, no cutoff last, three per row (the paper: 3, 6, 9,
        12, 15, none on 2 x 3).
    signal : xarray.Dataset or None
    """
    if not by_cut:
        raise ValueError("fig11 needs at least one power spectrum")
    keys = sorted(by_cut, key=_cut_value)
    panels = [(by_cut[k], _cut_title(k), False) for k in keys]
    ncols = min(3, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    vmin, vmax = compressed_range(by_cut[keys[0]], signal)
    return _grid_figure(
        panels, nrows=nrows, ncols=ncols, width=7.0, height=0.6 + 2.1 * nrows, vmin=vmin, vmax=vmax, signal=signal
    )


def fig12_cutoff_comparison(
    no_errors: xr.Dataset, fiducial_nocut: xr.Dataset, fiducial_cut6: xr.Dataset, *, signal: xr.Dataset | None
) -> Figure:
    """Fig. 12: no errors, fiducial without and with a 6x cutoff, and a difference.

    The difference panel is no cutoff minus 6x cutoff.

    Parameters
    ----------
    no_errors, fiducial_nocut, fiducial_cut6 : xarray.Dataset
    signal : xarray.Dataset or None
    """
    diff = power_difference(fiducial_nocut, fiducial_cut6)
    vmin, vmax = compressed_range(no_errors, signal)
    panels = [
        (no_errors, "no errors", False),
        (fiducial_nocut, "fiducial, no cutoff", False),
        (fiducial_cut6, r"fiducial, 6$\times$ cutoff", False),
        (diff, r"no cutoff $-$ 6$\times$ cutoff", True),
    ]
    return _grid_figure(panels, nrows=1, ncols=4, width=7.0, height=2.3, vmin=vmin, vmax=vmax, signal=signal)

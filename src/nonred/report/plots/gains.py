"""Figures 3 and 10: relative gain errors against frequency for one antenna.

Both figures show ``g / g_true - 1`` (real part on top, imaginary part
below) of a single antenna, by default the north-west corner one
(:func:`nonred.calibrate.redcal.diagnostics.northwest_antenna`), after the degeneracies have been
fixed to the true gains. Figure 3 compares arrays of different antenna
separation without a cutoff; Figure 10 compares baseline-length cutoffs on
the HERA core.
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib as mpl
import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from nonred.calibrate.redcal.diagnostics import relative_gain_error
from nonred.names import as_cutoff, weighting_label
from nonred.report.plots.style import new_figure

__all__ = ["fig03_gain_errors_by_array", "fig10_gain_errors_by_cutoff"]


def _freqs_mhz(freqs, *datasets: xr.Dataset) -> np.ndarray:
    if freqs is None:
        for ds in datasets:
            if "freq" in ds.coords:
                freqs = ds["freq"].values
                break
        else:
            raise ValueError("no freqs given and no dataset has a 'freq' coordinate")
    return np.asarray(freqs, dtype=float) / 1.0e6


def _antenna_error(cal: xr.Dataset, truth: xr.Dataset, ant: int, name: str) -> np.ndarray:
    for var, ds, what in (("gain", cal, "calibration"), ("gain_true", truth, "truth")):
        if var not in ds:
            raise ValueError(f"the {what} dataset for {name!r} has no variable {var!r}")
    n_ant = cal["gain"].shape[1]
    if not 0 <= int(ant) < n_ant:
        raise ValueError(f"antenna {ant} is out of range for {name!r} ({n_ant} antennas)")
    return relative_gain_error(cal["gain"].values[:, int(ant)], truth["gain_true"].values[:, int(ant)])


def _draw(lines: list[tuple[str, np.ndarray, object]], f_mhz: np.ndarray, title: str) -> Figure:
    fig, (ax_re, ax_im) = new_figure(width=3.5, height=4.2, nrows=2, sharex=True)
    for label, err, colour in lines:
        if err.shape != f_mhz.shape:
            raise ValueError(f"{label}: {err.size} channels but {f_mhz.size} frequencies")
        ax_re.plot(f_mhz, err.real, color=colour, lw=1.0, label=label)
        ax_im.plot(f_mhz, err.imag, color=colour, lw=1.0, label=label)
    for ax in (ax_re, ax_im):
        ax.axhline(0.0, color="0.6", lw=0.5, zorder=0)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    ax_re.set_ylabel(r"Re$(g/g_\mathrm{true} - 1)$")
    ax_im.set_ylabel(r"Im$(g/g_\mathrm{true} - 1)$")
    ax_im.set_xlabel("frequency [MHz]")
    ax_re.set_xlim(f_mhz.min(), f_mhz.max())
    ax_im.xaxis.set_major_locator(MaxNLocator(nbins=5, steps=[1, 2, 5, 10]))
    ax_re.legend(
        loc="lower center",
        bbox_to_anchor=(0.5, 1.0),
        frameon=False,
        ncol=min(3 if max(len(lab) for lab, _, _ in lines) <= 12 else 2, len(lines)),
        title=title,
        handlelength=1.2,
        columnspacing=0.8,
        handletextpad=0.4,
    )
    return fig


def fig03_gain_errors_by_array(
    cals: Mapping[str, xr.Dataset],
    truths: Mapping[str, xr.Dataset],
    *,
    antenna: Mapping[str, int] | int,
    freqs=None,
) -> Figure:
    """Figure 3: gain error of one antenna for arrays of different separation.

    Parameters
    ----------
    cals : mapping of str to Dataset
        ``results/cal`` datasets (variable ``gain``), one per array, in
        plotting order, e.g. ``{"half": ..., "hera": ..., "double": ...}``;
        the keys are the legend labels (with the separation appended when
        the dataset has a ``sep`` attribute).
    truths : mapping of str to Dataset
        The matching ``results/vis`` datasets (variable ``gain_true``).
    antenna : mapping of str to int, or int
        Antenna index per array (or one index for all).
    freqs : array_like, optional
        Frequencies, Hz (default: the datasets' ``freq`` coordinate).

    Returns
    -------
    Figure
    """
    if not cals:
        raise ValueError("no calibration datasets given")
    missing = [k for k in cals if k not in truths]
    if missing:
        raise ValueError(f"no truth dataset for array(s) {missing}")
    f_mhz = _freqs_mhz(freqs, *cals.values(), *truths.values())
    colours = mpl.colormaps["tab10"].colors
    lines = []
    for n, (name, cal) in enumerate(cals.items()):
        ant = antenna[name] if isinstance(antenna, Mapping) else antenna
        label = f"{name} ({float(cal.attrs['sep']):g} m)" if "sep" in cal.attrs else str(name)
        lines.append((label, _antenna_error(cal, truths[name], ant, name), colours[n % len(colours)]))
    return _draw(lines, f_mhz, "no cutoff")


def _cut_label(key: str, cal: xr.Dataset) -> str:
    try:
        cut = as_cutoff(cal.attrs.get("cutoff", key))
    except ValueError:
        return str(key)
    return "no cutoff" if cut is None else f"{weighting_label(cut, style='scale')}$\\times$"


def fig10_gain_errors_by_cutoff(
    cals: Mapping[str, xr.Dataset],
    truth: xr.Dataset,
    *,
    antenna: int,
    freqs=None,
) -> Figure:
    """Figure 10: gain error of one HERA antenna for several cutoffs.

    Parameters
    ----------
    cals : mapping of str to Dataset
        ``results/cal`` datasets of the same scenario, one per cutoff, in
        plotting order (e.g. keys ``cut3`` ... ``cut15``, ``nocut``); the
        legend uses each dataset's ``cutoff`` attribute (else the key).
    truth : Dataset
        The ``results/vis`` dataset (variable ``gain_true``).
    antenna : int
        Antenna index.
    freqs : array_like, optional
        Frequencies, Hz (default: the datasets' ``freq`` coordinate).

    Returns
    -------
    Figure
    """
    if not cals:
        raise ValueError("no calibration datasets given")
    f_mhz = _freqs_mhz(freqs, *cals.values(), truth)
    cmap = mpl.colormaps["viridis"]
    n = len(cals)
    lines = [
        (_cut_label(key, cal), _antenna_error(cal, truth, antenna, key), cmap(k / max(n - 1, 1) * 0.9))
        for k, (key, cal) in enumerate(cals.items())
    ]
    return _draw(lines, f_mhz, "HERA core, cutoff in units of the separation")

"""Build any figure of the registry :data:`nonred.figures.FIGURES` from the pipeline's files.

:func:`make_figure` reads the files a figure rule lists (grouped by kind:
``layout``, ``vis``, ``cal``, ``pspec``, ``signal``; the study's ``window``
and ``optimum``), keys them by the scenario attributes each file carries
(``array``, ``beam``, ``errors``, ``cut``) and calls the figure's builder,
the entry of its id in :data:`_BUILDERS`. It returns the figure and a
caption that says what the figure shows, including the origin of the sky
model (synthetic or a real catalogue).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import pandas as pd
import xarray as xr
from matplotlib.figure import Figure

from nonred.calibrate.redcal.diagnostics import northwest_antenna
from nonred.figures import FIGURES as REGISTRY
from nonred.instrument.layout import layout_from_dataset
from nonred.io import read_dataset
from nonred.names import POLY_ERROR_TYPES
from nonred.report.plots.answer import fig19_answer
from nonred.report.plots.diffuse import fig18_diffuse
from nonred.report.plots.gains import fig03_gain_errors_by_array, fig10_gain_errors_by_cutoff
from nonred.report.plots.layout import fig01_layout, fig09_redundancy
from nonred.report.plots.practice import fig16_practice
from nonred.report.plots.pspec import (
    fig04_beams,
    fig06_fiducial,
    fig07_error_grid,
    fig08_array_sizes,
    fig11_cutoffs,
    fig12_cutoff_comparison,
)
from nonred.report.plots.signal import fig05_signal
from nonred.report.plots.study import (
    fig13_weighting_curves,
    fig14_optimum_vs_level,
    fig15_optimum_fields_gains,
    fig17_beams,
)
from nonred.report.plots.visibility import fig02_redundancy_scatter

__all__ = ["FIGURES", "make_figure"]


#: Variables no figure uses, per kind of input file: a vis file's
#: ``vis_obs`` is half of its bytes.
_UNUSED = {"vis": ("vis_obs",)}


#: Input kinds that are CSV tables (read with pandas) rather than netCDF files.
_TABLES = {"window": {}, "optimum": {"keep_default_na": False}}


def _load(kind: str, paths: Sequence[str]) -> list[xr.Dataset] | list[pd.DataFrame]:
    if kind in _TABLES:
        return [pd.read_csv(p, **_TABLES[kind]) for p in paths]
    return [read_dataset(p, drop=_UNUSED.get(kind, ())) for p in paths]


def _by(datasets: Sequence[xr.Dataset], key: str) -> dict[str, xr.Dataset]:
    out = {str(ds.attrs[key]): ds for ds in datasets}
    if len(out) != len(datasets):
        raise ValueError(f"figure inputs are not distinct in {key!r}: {[ds.attrs[key] for ds in datasets]}")
    return out


def _sky_origins(inp: Mapping[str, list[xr.Dataset]]) -> list[str]:
    """The sky of the figure's data in words (``sky_label``; older files: the first clause of ``sky_origin``)."""
    labels = set()
    for group in inp.values():
        for ds in group:
            if not isinstance(ds, xr.Dataset):
                continue
            label = str(ds.attrs.get("sky_label", "")) or str(ds.attrs.get("sky_origin", "")).split(":")[0]
            labels.add(label)
    return sorted(labels - {""})


def _label_sky(fig: Figure, origins: Sequence[str]) -> None:
    """Write the sky model in small print at the bottom of the figure."""
    if origins:
        text = "; ".join(origins)
        engine = fig.get_layout_engine()
        if engine is not None and hasattr(engine, "set"):
            engine.set(rect=(0.0, 0.025, 1.0, 0.975))  # keep a strip free at the bottom
        fig.text(0.005, 0.002, f"sky: {text[:160]}", fontsize=5, color="0.35", ha="left", va="bottom")


def _fig01(inp: Mapping[str, list[xr.Dataset]], **_) -> tuple[Figure, str]:

    ds = inp["layout"][0]
    fig = fig01_layout(layout_from_dataset(ds), sector=ds["sector"].values)
    return fig, "The split hexagonal core: its three sectors, offset from one another, interleave their sub-lattices."


def _fig09(inp, *, cutoffs, **_) -> tuple[Figure, str]:

    lay = layout_from_dataset(inp["layout"][0])
    fig = fig09_redundancy(lay, cutoffs=cutoffs)
    return fig, "Unique baselines coloured by the number of redundant baselines; circles mark the cutoffs."


def _fig02(inp, **_) -> tuple[Figure, str]:

    vis = inp["vis"]
    grid = {tuple(str(ds.attrs["errors"]).split("-")): ds for ds in vis}
    fig = fig02_redundancy_scatter(grid, group=0)
    return fig, "Scatter within one 14.6 m redundant group relative to the error-free visibility."


def _fig02p(inp, **_) -> tuple[Figure, str]:

    grid = {tuple(str(ds.attrs["errors"]).split("-")): ds for ds in inp["vis"]}
    fig = fig02_redundancy_scatter(grid, group=0, types=POLY_ERROR_TYPES)
    return fig, "Scatter within one 14.6 m redundant group for the poly beam's per-antenna perturbations."


def _gain_truths(vis: Sequence[xr.Dataset]) -> dict[str, xr.Dataset]:
    return _by(vis, "array")


def _fig03(inp, **_) -> tuple[Figure, str]:

    truths = _gain_truths(inp["vis"])
    cals = _by(inp["cal"], "array")
    antenna = {a: northwest_antenna(ds["antpos_true"].values) for a, ds in truths.items()}
    freqs = next(iter(truths.values()))["freq"].values
    fig = fig03_gain_errors_by_array(cals, truths, antenna=antenna, freqs=freqs)
    return fig, "Relative gain error of a north-west corner antenna for three array sizes, fiducial errors, no cutoff."


def _fig10(inp, **_) -> tuple[Figure, str]:

    truth = inp["vis"][0]
    cals = _by(inp["cal"], "cut")
    antenna = northwest_antenna(truth["antpos_true"].values)
    fig = fig10_gain_errors_by_cutoff(cals, truth, antenna=antenna, freqs=truth["freq"].values)
    return fig, "Relative gain error of the same antenna for each baseline-length cutoff, fiducial errors."


def _signal(inp) -> xr.Dataset:
    return inp["signal"][0]


def _fig04(inp, **_) -> tuple[Figure, str]:

    ps = _by(inp["pspec"], "beam")
    fig = fig04_beams(ps["gaussian"], ps["airy"], signal=_signal(inp), poly=ps.get("poly"))
    text = "Power spectra without antenna errors for a Gaussian and an Airy beam of equal FWHM"
    return fig, text + (", and HERA's fitted (poly) beam." if "poly" in ps else ".")


def _fig05(inp, **_) -> tuple[Figure, str]:

    ps = inp["pspec"][0]
    fig = fig05_signal(_signal(inp), kperp=ps["kperp"].values, kpar=ps["kpar"].values)
    return fig, "The 21cmFAST 21 cm power spectrum on the (k_perp, k_par) grid of the HERA core."


def _fig06(inp, **_) -> tuple[Figure, str]:

    ps = _by(inp["pspec"], "errors")
    fig = fig06_fiducial(ps["none"], ps["fiducial"], signal=_signal(inp))
    return fig, "No errors, fiducial errors (no cutoff) and their difference."


def _fig07(inp, **_) -> tuple[Figure, str]:

    grid = {tuple(str(ds.attrs["errors"]).split("-")): ds for ds in inp["pspec"]}
    fig = fig07_error_grid(grid, signal=_signal(inp))
    return fig, "Power spectra for each error type (columns) and level (rows), no cutoff."


def _fig07p(inp, **_) -> tuple[Figure, str]:

    grid = {tuple(str(ds.attrs["errors"]).split("-")): ds for ds in inp["pspec"]}
    fig = fig07_error_grid(grid, signal=_signal(inp), types=POLY_ERROR_TYPES)
    return fig, "Power spectra for each poly-beam perturbation (columns) and level (rows), no cutoff."


def _fig08(inp, **_) -> tuple[Figure, str]:

    ps = _by(inp["pspec"], "array")
    fig = fig08_array_sizes(ps["half"], ps["hera"], ps["double"], signal=_signal(inp))
    return fig, "Fiducial errors in arrays of half, one and two times HERA's separation, no cutoff."


def _fig11(inp, **_) -> tuple[Figure, str]:

    ps = _by(inp["pspec"], "cut")
    fig = fig11_cutoffs(ps, signal=_signal(inp))
    return fig, "Fiducial errors calibrated with each baseline-length cutoff."


def _fig12(inp, **_) -> tuple[Figure, str]:

    ps = {(str(d.attrs["errors"]), str(d.attrs["cut"])): d for d in inp["pspec"]}
    fig = fig12_cutoff_comparison(
        ps[("none", "nocut")], ps[("fiducial", "nocut")], ps[("fiducial", "cut6")], signal=_signal(inp)
    )
    return fig, "No errors; fiducial errors without a cutoff; with a 6x cutoff; and the difference of the last two."


def _fig13(inp, *, sep, **_) -> tuple[Figure, str]:

    return fig13_weighting_curves(inp["window"][0], sep=sep), ""


def _fig14(inp, **_) -> tuple[Figure, str]:

    return fig14_optimum_vs_level(inp["optimum"][0], inp["window"][0]), ""


def _fig15(inp, **_) -> tuple[Figure, str]:

    return fig15_optimum_fields_gains(inp["optimum"][0], inp["window"][0]), ""


def _fig16(inp, **_) -> tuple[Figure, str]:

    return fig16_practice(inp["window"][0]), ""


def _fig06d(inp, **_) -> tuple[Figure, str]:
    fig, _caption = _fig06(inp)
    return fig, "As Fig. 6 on GLEAM plus the diffuse Galactic sky: no errors, fiducial errors, their difference."


def _fig11d(inp, **_) -> tuple[Figure, str]:
    fig, _caption = _fig11(inp)
    return fig, "As Fig. 11 on GLEAM plus the diffuse Galactic sky: fiducial errors with each cutoff."


def _fig18(inp, **_) -> tuple[Figure, str]:

    return fig18_diffuse(inp["window"][0]), ""


def _fig19(inp, **_) -> tuple[Figure, str]:

    return fig19_answer(inp["window"][0]), ""


def _fig17(inp, **_) -> tuple[Figure, str]:

    return fig17_beams(inp["window"][0]), ""


#: Figure id -> builder, for every figure of the registry (:data:`nonred.figures.FIGURES`). A builder
#: takes the loaded inputs by kind and the keywords of :func:`make_figure`, and returns the figure and a
#: caption (empty: the figure's name).
_BUILDERS: dict[str, Callable[..., tuple[Figure, str]]] = {
    "fig01": _fig01,
    "fig02": _fig02,
    "fig03": _fig03,
    "fig04": _fig04,
    "fig05": _fig05,
    "fig06": _fig06,
    "fig07": _fig07,
    "fig08": _fig08,
    "fig09": _fig09,
    "fig10": _fig10,
    "fig11": _fig11,
    "fig12": _fig12,
    "fig06d": _fig06d,
    "fig11d": _fig11d,
    "fig02p": _fig02p,
    "fig07p": _fig07p,
    "fig13": _fig13,
    "fig14": _fig14,
    "fig15": _fig15,
    "fig16": _fig16,
    "fig17": _fig17,
    "fig18": _fig18,
    "fig19": _fig19,
}

#: Figure name (as in ``results/figures/{name}.pdf``) -> builder, in registry order.
FIGURES: dict[str, Callable[..., tuple[Figure, str]]] = {f.name: _BUILDERS[f.key] for f in REGISTRY}


def make_figure(
    name: str,
    inputs: Mapping[str, Sequence[str]],
    *,
    cutoffs: Sequence[float] = (3, 6, 9, 12, 15),
    sep: float | None = None,
) -> tuple[Figure, str]:
    """Read a figure's input files and draw it.

    Parameters
    ----------
    name : str
        A figure of the registry (a key of :data:`FIGURES`).
    inputs : mapping
        Kind (``layout``, ``vis``, ``cal``, ``pspec``, ``signal``; for the
        study, ``window`` and ``optimum``) -> file paths.
    cutoffs : sequence of float
        Cutoffs drawn in figure 9, multiples of the separation.
    sep : float, optional
        The study array's antenna separation, m (figure 13).

    Returns
    -------
    fig : Figure
    caption : str
    """
    if name not in FIGURES:
        raise ValueError(f"unknown figure {name!r}; known: {', '.join(FIGURES)}")
    loaded = {kind: _load(kind, paths) for kind, paths in inputs.items()}
    fig, caption = FIGURES[name](loaded, cutoffs=[float(c) for c in cutoffs], sep=sep)
    caption = caption or name
    origins = _sky_origins(loaded)
    _label_sky(fig, origins)
    if origins:
        caption = f"{caption} Sky: {'; '.join(origins)}"
    return fig, caption

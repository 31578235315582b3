"""A job's scenario as file attributes (every axis, from the rule's wildcards and params), and its vis input read."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import xarray as xr

from nonred.io import read_dataset
from nonred.names import parse_post, weighting_kind
from nonred.settings import Band

__all__ = ["STEP_VARIABLES", "read_vis_for", "scenario_attrs"]

#: The variables of a vis file each step reads (the others, e.g. ``vis_true``
#: for a noise-free calibration, are not needed).
STEP_VARIABLES = {
    "calibrate": ("vis_obs", "gain_true", "vis_redundant", "gain_structure"),
    "pspec": ("vis_obs",),
    "pspec_noise": ("vis_true", "gain_true"),
}


def scenario_attrs(wildcards: Any, axes: dict[str, Any]) -> dict[str, Any]:
    """Every axis of a scenario as file attributes, from a rule's wildcards and ``axis_params``.

    Parameters
    ----------
    wildcards : snakemake.io.Wildcards
        ``array, beam, errors, seed`` and, for cal and pspec files, ``cut``.
    axes : dict
        The rule's ``params.axes`` (``noise``, ``field``, ``gains``,
        ``diffuse``; None for the paper's no noise, smooth gains and point
        sources only).

    Returns
    -------
    dict
        ``array, beam, errors, seed, noise, field, gains, diffuse``, ``track`` for a
        track only (its ``field`` is ``none``) (and ``cut``,
        ``weighting``, its name again, ``weighting_kind``, ``smoothing`` and
        ``filter`` when the wildcards have a cut).
    """
    out: dict[str, Any] = {
        "array": wildcards.array,
        "beam": wildcards.beam,
        "errors": wildcards.errors,
        "seed": int(wildcards.seed),
        "noise": axes["noise"]["name"] if axes.get("noise") else "none",
        "field": axes["field"],
        "gains": axes["gains"]["name"] if axes.get("gains") else "smooth",
        "diffuse": axes["diffuse"]["name"] if axes.get("diffuse") else "none",
    }
    if axes.get("track"):  # only a track's rows say so (a snapshot's files are as before tracks existed)
        out["track"] = axes["track"]["name"]
    keys = wildcards.keys()
    if "cut" in keys:
        out.update(cut=wildcards.cut, weighting=wildcards.cut, weighting_kind=weighting_kind(wildcards.cut))
        calaxes = wildcards.calaxes if "calaxes" in keys else ""
        if "smoothing" in keys:  # the smooth rule names its smoother directly
            calaxes = f"_smooth-{wildcards.smoothing}"
        out.update(parse_post(calaxes, wildcards.psaxes if "psaxes" in keys else ""))
    return out


def read_vis_for(path: str | Path, step: str, *, band: Band | None = None) -> xr.Dataset:
    """Read the variables of a vis file that ``step`` (``calibrate`` or ``pspec``) uses.

    With thermal noise (attribute ``noise_std > 0``) the power spectrum also
    needs ``vis_true`` and ``gain_true`` (see :func:`pspec_of`), which are
    then read as well. With ``band`` (the rules pass it), a file whose
    frequency grid is not the band's is refused (:meth:`nonred.settings.Band.check_grid`):
    it was written under another config.
    """
    if step not in ("calibrate", "pspec"):
        raise ValueError(f"unknown step {step!r}: expected 'calibrate' or 'pspec'")
    vis = read_dataset(path, variables=STEP_VARIABLES[step])
    if band is not None:
        band.check_grid(vis["freq"].values, what=f"vis file {Path(path).name}")
    if step == "pspec" and float(vis.attrs.get("noise_std", 0.0)) > 0:
        vis = vis.merge(read_dataset(path, variables=STEP_VARIABLES["pspec_noise"]), combine_attrs="override")
    return vis

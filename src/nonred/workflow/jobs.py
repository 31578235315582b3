"""A job's scenario: its file attributes and, for the simulating rules, its snapshot simulator."""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from functools import partial
from typing import Any

from nonred.config import parse_post
from nonred.instrument.layout import layout_from_dataset
from nonred.io import read_dataset
from nonred.names import weighting_kind
from nonred.settings import (
    Band,
    BeamModel,
    Calibration,
    DelayFilter,
    GainModel,
    GainStructure,
    NoiseLevel,
    PolyOutlier,
    PowerSpectrum,
    Smoother,
    WindowMetrics,
)
from nonred.workflow.pipeline import draw_instrument, simulate_snapshot

__all__ = ["scenario_attrs", "snapshot_simulator", "study_settings"]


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


def snapshot_simulator(snakemake: Any, log: logging.Logger | None = None) -> tuple[Any, Callable[..., Any]]:
    """The layout of a simulating rule and its scenario's snapshot simulator (rules simulate and study_rows).

    Reads the rule's inputs ``layout``, ``catalog``, ``diffuse`` (when the
    scenario has a diffuse sky) and ``beam_file`` (beam ``uvbeam``), rebuilds
    the band, the instrument's settings and the scenario's axes from the
    params ``band``, ``instrument`` and ``axes`` (plain forms of
    :mod:`nonred.settings` objects) and draws the scenario's antennas and gains
    once (:func:`nonred.workflow.pipeline.draw_instrument`).

    Returns
    -------
    layout : nonred.instrument.layout.Layout
    simulate : callable
        :func:`nonred.workflow.pipeline.simulate_snapshot` with everything but
        ``field`` (and the optional ``noise_integration_s``, ``rng``,
        ``attrs``) bound: ``simulate(field=..., rng=...)`` -> vis dataset.
    """
    p, wc = snakemake.params, snakemake.wildcards
    band = Band.from_params(p.band)
    inst = p.instrument
    beam_model = BeamModel.from_params(inst["beam"])
    freqs = band.freqs
    layout = layout_from_dataset(read_dataset(snakemake.input.layout))
    catalog = read_dataset(snakemake.input.catalog)
    diffuse = None
    if p.axes.get("diffuse"):
        diffuse = read_dataset(snakemake.input.diffuse[0])
        band.check_grid(diffuse["freq"].values, what=f"diffuse sky file {snakemake.input.diffuse[0]}")
    beam_file = snakemake.input.beam_file[0] if snakemake.input.get("beam_file") else None
    instrument = draw_instrument(
        layout,
        freqs,
        beam=wc.beam,
        sigmas=inst["sigmas"],
        seed=int(wc.seed),
        beam_model=beam_model,
        gains=GainModel.from_params(inst["gains"]),
        structure=GainStructure.from_params(p.axes["gains"]),
        outlier=PolyOutlier.from_params(inst["outlier"]),
        beam_file=beam_file,
        log=log,
    )
    simulate = partial(
        simulate_snapshot,
        layout,
        catalog,
        instrument,
        freqs=freqs,
        beam=wc.beam,
        beam_model=beam_model,
        lat_deg=float(inst["lat_deg"]),
        noise=NoiseLevel.from_params(p.axes["noise"]),
        diffuse=diffuse,
        log=log,
    )
    return layout, simulate


def study_settings(params: Mapping[str, Any]) -> dict[str, Any]:
    """The settings of a study job, rebuilt from its ``params.study`` (rule study_rows).

    Returns
    -------
    dict
        The keyword arguments of :func:`nonred.workflow.pipeline.study_rows` besides the simulator, times,
        layout, signal, tasks, beam and log:
        ``aperture``, ``calibration``, ``pspec``, ``metrics``, ``smoothers`` and ``filters`` (those the
        tasks name) as :mod:`nonred.settings` objects.
    """
    return {
        "aperture": float(params["aperture"]),
        "calibration": Calibration.from_params(params["calibration"]),
        "pspec": PowerSpectrum.from_params(params["pspec"]),
        "metrics": WindowMetrics.from_params(params["metrics"]),
        "smoothers": {name: Smoother.from_params(s) for name, s in params["smoothers"].items()},
        "filters": {name: DelayFilter.from_params(f) for name, f in params["filters"].items()},
    }

"""A job's scenario: its file attributes and, for the simulating rules, its snapshot simulator."""

from __future__ import annotations

import logging
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from nonred.config import parse_post
from nonred.instrument.layout import layout_from_dataset
from nonred.io import read_dataset
from nonred.names import weighting_kind
from nonred.workflow.pipeline import draw_instrument, simulate_snapshot

__all__ = ["scenario_attrs", "snapshot_simulator"]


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
    """The layout of a simulating rule and its scenario's snapshot simulator (rules simulate, study_vis, study_track).

    Reads the rule's inputs ``layout``, ``catalog``, ``diffuse`` (when the
    scenario has a diffuse sky) and ``beam_file`` (beam ``uvbeam``), builds
    the frequency grid from ``params.frequency`` and draws the scenario's
    antennas and gains once (:func:`nonred.workflow.pipeline.draw_instrument`).

    Returns
    -------
    layout : nonred.instrument.layout.Layout
    simulate : callable
        :func:`nonred.workflow.pipeline.simulate_snapshot` with everything but
        ``field`` (and the optional ``noise_integration_s``, ``rng``,
        ``attrs``) bound: ``simulate(field=..., rng=...)`` -> vis dataset.
    """
    p, wc = snakemake.params, snakemake.wildcards
    params = dict(p.items())
    freqs = np.linspace(float(p.frequency["start"]), float(p.frequency["stop"]), int(p.frequency["n_chan"]))
    layout = layout_from_dataset(read_dataset(snakemake.input.layout))
    catalog = read_dataset(snakemake.input.catalog)
    diffuse = read_dataset(snakemake.input.diffuse[0]) if p.axes.get("diffuse") else None
    beam_file = snakemake.input.beam_file[0] if snakemake.input.get("beam_file") else None
    instrument = draw_instrument(
        layout, freqs, beam=wc.beam, errors=wc.errors, seed=int(wc.seed), params=params, beam_file=beam_file, log=log
    )
    simulate = partial(
        simulate_snapshot,
        layout,
        catalog,
        instrument,
        freqs=freqs,
        beam=wc.beam,
        params=params,
        diffuse=diffuse,
        log=log,
    )
    return layout, simulate

"""Glue between Snakemake rule scripts and the package.

The rule scripts in ``workflow/scripts`` stay thin: they call
:func:`start` to route logging and warnings to the rule's log file and to
get the config hash, then one function of the package, then write.
"""

from __future__ import annotations

import logging
import sys
import warnings
from collections.abc import Callable
from functools import partial
from typing import Any

from nonred.io import config_sha256

__all__ = ["start", "scenario_attrs", "snapshot_simulator"]


def start(snakemake: Any) -> tuple[logging.Logger, str]:
    """Set up a rule script: logging to ``snakemake.log[0]`` and the config hash.

    Parameters
    ----------
    snakemake : snakemake.script.Snakemake
        The object Snakemake injects into a ``script:``.

    Returns
    -------
    logger : logging.Logger
    config_hash : str
        SHA-256 of the resolved configuration the run uses (stamped as the
        ``config_sha256`` attribute of every output).
    """
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if len(snakemake.log) > 0:
        handlers.append(logging.FileHandler(snakemake.log[0], mode="w"))
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s: %(message)s", handlers=handlers, force=True
    )
    for noisy in ("fontTools", "matplotlib"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    logging.captureWarnings(True)
    warnings.simplefilter("default")
    logger = logging.getLogger(f"nonred.rule.{snakemake.rule}")
    logger.info("rule %s, wildcards %s", snakemake.rule, dict(snakemake.wildcards))
    return logger, config_sha256(snakemake.config)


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
    from nonred.names import weighting_kind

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
        from nonred.config import parse_post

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
    antennas and gains once (:func:`nonred.pipeline.draw_instrument`).

    Returns
    -------
    layout : nonred.layout.Layout
    simulate : callable
        :func:`nonred.pipeline.simulate_snapshot` with everything but
        ``field`` (and the optional ``noise_integration_s``, ``rng``,
        ``attrs``) bound: ``simulate(field=..., rng=...)`` -> vis dataset.
    """
    import numpy as np

    from nonred.io import read_dataset
    from nonred.layout import layout_from_dataset
    from nonred.pipeline import draw_instrument, simulate_snapshot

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

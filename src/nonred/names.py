"""Scenario names: the one grammar of the file-name wildcards.

Every scenario the pipeline runs is spelled in its file names; this module
is the only place that knows how. Config checks, the Snakefile's
``wildcard_constraints``, calibration, metrics, the study, the claims, the
figures and the captions all call it, so a name means the same thing
everywhere. Three grammars live here:

``{cut}``, the weighting of the gain solve
    ``nocut`` (uniform weights), ``cut{X}`` (binary: weight 1 for
    ``|b| <= X sep``, else 0) or ``gauss{X}`` (Gaussian weights of width
    ``X sep``). ``X`` is a positive decimal in its one canonical spelling
    (:data:`DECIMAL_PATTERN`: ``3``, ``2.5``, ``0.75``; not ``3.0``,
    ``03``, ``.5`` or ``1e1``), so that one weighting has one file name.
    :func:`parse_weighting` reads a name into a :class:`Weighting`
    (kind, scale); :func:`format_weighting` / :func:`format_cut` write
    one; :data:`WEIGHTING_PATTERN` is the wildcard's regular expression;
    :func:`weighting_order` the one sort key (effective length, binary
    before Gaussian, ``nocut`` last); :func:`weighting_label` the words
    for tables and captions (``6x cutoff``).
``{errors}``, the antenna-to-antenna variation (Table 1)
    ``none``, ``fiducial``, ``{type}-{level}``, ``fiducialx{F}``,
    ``{type}-fiducialx{F}`` or a set named in the config
    (:func:`parse_errors`, :data:`ERRORS_PATTERN`, :func:`errors_pattern`);
    the types are Table 1's for the Airy and Gaussian beams,
    ``position`` plus :data:`POLY_ERROR_TYPES` for the poly beam and
    ``position`` plus :data:`UVBEAM_ERROR_TYPES` for a beam from a file.
``{axes}``, ``{calaxes}``, ``{psaxes}``: the axes beyond the paper
    declared once, in :data:`nonred.axes.AXES`; :data:`VIS_AXES`,
    :data:`CAL_AXES` and :data:`PSPEC_AXES` are its axes of each stage, in
    the order they are written. Each writes ``_{marker}{value}`` into the
    name, and only when its value differs from the default
    (``_noise-{name}``, ``_lst{H}h`` or ``_track-{name}``, ``_gains-{name}``,
    ``_diffuse-{name}``; ``_smooth-{name}``; ``_filt-{name}``). A scenario is
    one snapshot at a field *or* a track of snapshots over an LST range (a
    key of config ``tracks``), never both (:data:`EXCLUSIVE_AXES`); a track's
    stem names no vis file (the study computes it in memory), so the
    simulation's names are :data:`SNAPSHOT_AXES_PATTERN` and the tracks'
    :data:`TRACK_AXES_PATTERN`. :func:`axes_pattern`, :func:`format_axes`
    and :func:`parse_axes` work on any tuple of axes.

How to add an axis
------------------
A new part of a file name is a new entry of :data:`nonred.axes.AXES` (its
docstring lists the steps); this module reads it and needs no change.

A new kind of weighting is a new entry of :data:`WEIGHTING_KINDS` (prefix
-> kind) and, if it needs one, of the rank in ``_KIND_RANK``; a new error
type or level goes into :data:`ERROR_TYPES` / :data:`LEVELS` and
:data:`DEFAULT_LEVELS` (a type of the poly beam into :data:`POLY_ERROR_TYPES`
and :data:`DEFAULT_POLY_LEVELS`); which types apply to which beam is
``_BEAM_TYPES`` (:func:`beam_error_types`), so that ``fiducial`` means the
beam's own types and a type of another beam stops with a ConfigError.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from nonred.axes import AXES, EXCLUSIVE_AXES, FIELD_PATTERN, TOKEN_PATTERN, Axis, later_axes, stage_axes

__all__ = [
    "parse_post",
    "ConfigError",
    "DECIMAL_PATTERN",
    "format_decimal",
    # weighting
    "WEIGHTING_KINDS",
    "WEIGHTING_PATTERN",
    "Weighting",
    "parse_weighting",
    "format_weighting",
    "format_cut",
    "parse_cut",
    "as_cutoff",
    "weighting_kind",
    "weighting_length",
    "weighting_order",
    "weighting_label",
    # errors
    "ERROR_TYPES",
    "POLY_ERROR_TYPES",
    "UVBEAM_ERROR_TYPES",
    "ALL_ERROR_TYPES",
    "OUTLIER_KEY",
    "beam_error_types",
    "LEVELS",
    "DEFAULT_LEVELS",
    "DEFAULT_POLY_LEVELS",
    "FACTOR_PATTERN",
    "SET_NAME_PATTERN",
    "ERRORS_PATTERN",
    "check_error_sets",
    "errors_pattern",
    "parse_errors",
    # fields and axes
    "format_field",
    "parse_field",
    "VIS_AXES",
    "AXES_PATTERN",
    "CAL_AXES",
    "PSPEC_AXES",
    "CAL_AXES_PATTERN",
    "LATER_AXIS_DEFAULTS",
    "STUDY_AXIS_DEFAULTS",
    "SNAPSHOT_AXES_PATTERN",
    "TRACK_AXES_PATTERN",
    "PSPEC_AXES_PATTERN",
    "STAGE_WILDCARDS",
    "AXIS_WILDCARDS",
    "axes_pattern",
    "format_axes",
    "parse_axes",
]


class ConfigError(ValueError):
    """The configuration is inconsistent or a scenario name is malformed; the message names it."""


#: A positive decimal in canonical form: no sign, no leading zeros, no
#: trailing zeros after the point, no exponent (``3``, ``2.5``, ``0.25``);
#: at most six digits before and six after the point, so that every such
#: name is exactly what :func:`format_decimal` writes for its value.
DECIMAL_PATTERN = r"(?:[1-9][0-9]{0,5}(?:\.[0-9]{0,5}[1-9])?|0\.[0-9]{0,5}[1-9])"


def format_decimal(value: float) -> str:
    """The canonical spelling of a positive number (3.0 -> ``3``; 2.5 -> ``2.5``).

    The shortest decimal that reads back as the same float, written
    without an exponent, so ``float(format_decimal(x)) == x``.

    Raises
    ------
    ConfigError
        If ``value`` is not a finite positive number, or needs more digits
        than :data:`DECIMAL_PATTERN` allows (below 1e-6, from 1e6, or more
        than six decimals).
    """
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise ConfigError(f"expected a finite positive number, got {value!r}")
    text = np.format_float_positional(x, trim="-")
    if re.fullmatch(DECIMAL_PATTERN, text) is None:
        raise ConfigError(f"{value!r} needs more than six digits before or after the point to be written in a name")
    return text


# --------------------------------------------------------------------------
# {cut}: the weighting
# --------------------------------------------------------------------------

#: Prefix of a weighting name -> its kind (``nocut`` has no scale).
WEIGHTING_KINDS: dict[str, str] = {"cut": "binary", "gauss": "gaussian"}
_UNIFORM = "nocut"
#: Order of kinds at equal effective length.
_KIND_RANK = {"binary": 0, "gaussian": 1, "uniform": 2}
_PREFIX = {kind: prefix for prefix, kind in WEIGHTING_KINDS.items()}

#: Regular expression of the ``{cut}`` wildcard (self-contained, unanchored).
WEIGHTING_PATTERN = (
    rf"(?:{_UNIFORM}|(?:{'|'.join(sorted(WEIGHTING_KINDS, key=lambda p: (-len(p), p)))}){DECIMAL_PATTERN})"
)
_WEIGHTING_RE = re.compile(
    rf"(?:(?P<uniform>{_UNIFORM})|(?P<prefix>{'|'.join(WEIGHTING_KINDS)})(?P<x>{DECIMAL_PATTERN}))"
)


class Weighting(NamedTuple):
    """A parsed weighting: ``kind`` (``uniform``, ``binary``, ``gaussian``) and ``scale`` (X in sep, or None).

    It unpacks as ``kind, scale = parse_weighting(name)``.
    """

    kind: str
    scale: float | None

    @property
    def name(self) -> str:
        """The wildcard spelling (:func:`format_weighting`)."""
        return format_weighting(self.kind, self.scale)

    @property
    def length(self) -> float:
        """The effective baseline length in separations (X; ``inf`` for uniform)."""
        return math.inf if self.scale is None else float(self.scale)


def parse_weighting(name: str) -> Weighting:
    """Read a ``{cut}`` wildcard: ``nocut``, ``cut{X}`` or ``gauss{X}``.

    Parameters
    ----------
    name : str

    Returns
    -------
    Weighting
        ``("uniform", None)``, ``("binary", X)`` or ``("gaussian", X)``, X in
        multiples of the array's separation.

    Raises
    ------
    ConfigError
        If ``name`` is not one of those forms with X a canonical positive decimal.
    """
    match = _WEIGHTING_RE.fullmatch(str(name))
    if match is None:
        raise ConfigError(
            f"weighting {name!r} is none of 'nocut', 'cut<X>', 'gauss<X>' with X a positive decimal "
            "written plainly (e.g. 3, 2.5, 0.75; not 3.0, 03 or 1e1)"
        )
    if match.group("uniform"):
        return Weighting("uniform", None)
    return Weighting(WEIGHTING_KINDS[match.group("prefix")], float(match.group("x")))


def format_weighting(kind: str, scale: float | None = None) -> str:
    """The ``{cut}`` wildcard of a weighting (inverse of :func:`parse_weighting`).

    Raises
    ------
    ConfigError
        For an unknown kind, a scale given to ``uniform`` or missing from another kind.
    """
    if kind == "uniform":
        if scale is not None:
            raise ConfigError(f"a uniform weighting has no scale, got {scale!r}")
        return _UNIFORM
    if kind not in _PREFIX:
        raise ConfigError(f"unknown weighting kind {kind!r}; expected one of {('uniform', *_PREFIX)}")
    if scale is None:
        raise ConfigError(f"a {kind} weighting needs a scale")
    return f"{_PREFIX[kind]}{format_decimal(scale)}"


def format_cut(cutoff: float | None) -> str:
    """The ``{cut}`` wildcard of a binary cutoff (``None`` -> ``nocut``; 3 -> ``cut3``; 2.5 -> ``cut2.5``)."""
    return format_weighting("uniform" if cutoff is None else "binary", cutoff)


def parse_cut(name: str) -> float | None:
    """The cutoff of ``nocut`` (None) or ``cut{X}`` (X); raises :class:`ConfigError` for anything else."""
    kind, scale = parse_weighting(name)
    if kind == "gaussian":
        raise ConfigError(f"cut {name!r} is a Gaussian weighting, not 'nocut' or 'cut<X>'")
    return scale


def as_cutoff(cutoff: object) -> float | None:
    """A binary cutoff given any way a user writes one, in multiples of the separation.

    ``None``, ``"none"`` and ``"nocut"`` mean no cutoff; a positive number
    or a numeric string is the cutoff; ``"cut{X}"`` is X.

    Raises
    ------
    ConfigError
        For anything else (a non-positive or non-finite number, a Gaussian weighting).
    """
    if cutoff is None:
        return None
    if isinstance(cutoff, str):
        text = cutoff.strip().lower()
        if text in ("none", _UNIFORM):
            return None
        if text.startswith(_PREFIX["binary"]):
            return parse_cut(text)
        try:
            cutoff = float(text)
        except ValueError:
            raise ConfigError(f"cutoff must be a number, None, 'none' or 'cut<X>', got {cutoff!r}") from None
    try:
        value = float(cutoff)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"cutoff must be a number, None, 'none' or 'cut<X>', got {cutoff!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"cutoff must be a positive multiple of the separation, got {cutoff!r}")
    return value


def weighting_kind(name: str) -> str:
    """``uniform``, ``binary`` or ``gaussian``: the kind of a weighting name."""
    return parse_weighting(name).kind


def weighting_length(name: str) -> float:
    """The effective baseline length of a weighting, in separations.

    X for ``cut{X}`` (the cutoff) and for ``gauss{X}`` (the width, where the
    weight is ``exp(-1/2)``: chosen so that ``cut{X}`` and ``gauss{X}`` sit
    at one position on a plot); ``math.inf`` for ``nocut``.
    """
    return parse_weighting(name).length


def weighting_order(name: str) -> tuple[float, int, str]:
    """The one sort key of weightings: effective length, then binary before Gaussian, ``nocut`` last."""
    w = parse_weighting(name)
    return (w.length, _KIND_RANK[w.kind], str(name))


def weighting_label(weighting: str | float | None, *, style: str = "words") -> str:
    """A weighting for people.

    Parameters
    ----------
    weighting : str, float or None
        A ``{cut}`` name, or a binary cutoff as a number (None: no cutoff).
    style : {"words", "scale"}
        ``words``: ``6x cutoff``, ``Gaussian, width 2``, ``no cutoff``
        (captions, the manuscript); ``scale``: ``6``, ``2``, ``none`` (the
        ``cutoff`` column of the tables, the study's spans).
    """
    if weighting is None or isinstance(weighting, (int, float, np.number)):
        w = Weighting("uniform", None) if weighting is None or weighting == math.inf else None
        if w is None:
            w = Weighting("binary", float(weighting))
    else:
        w = parse_weighting(weighting)
    if style == "scale":
        return "none" if w.scale is None else format_decimal(w.scale)
    if style != "words":
        raise ValueError(f"style must be 'words' or 'scale', got {style!r}")
    if w.kind == "uniform":
        return "no cutoff"
    if w.kind == "gaussian":
        return f"Gaussian, width {format_decimal(w.scale)}"
    return f"{format_decimal(w.scale)}x cutoff"


# --------------------------------------------------------------------------
# {errors}: antenna-to-antenna variation
# --------------------------------------------------------------------------

#: Kinds of antenna-to-antenna variation.
ERROR_TYPES: tuple[str, ...] = ("position", "beamsize", "pointing")

#: Per-antenna perturbations of the poly beam (hera_sim ``PerturbedPolyBeam``;
#: Choudhuri, Bull & Garsden 2021): main-lobe width, stretch (each axis),
#: rotation of the stretched axes and the sidelobe modulation.
POLY_ERROR_TYPES: tuple[str, ...] = ("mainlobe", "stretch", "rotation", "sidelobe")

#: The perturbations of a measured beam (``uvbeam``, a pattern read from a file):
#: those of :data:`POLY_ERROR_TYPES` that act on its coordinates. The main-lobe and
#: sidelobe terms belong to the poly beam's model and do not apply to a measured pattern.
UVBEAM_ERROR_TYPES: tuple[str, ...] = ("stretch", "rotation")

#: Every error type the ``{errors}`` grammar knows.
ALL_ERROR_TYPES: tuple[str, ...] = ERROR_TYPES + POLY_ERROR_TYPES

#: The key of an error set that turns on the outlier antenna (0 or 1; config ``poly_outlier``).
OUTLIER_KEY = "outlier"

#: The error types that apply to each beam: the Airy-like beams take Table 1's
#: types, the poly beam positions and its four perturbations, a beam from a file
#: (``uvbeam``) positions, stretch and rotation.
_BEAM_TYPES: dict[str, tuple[str, ...]] = {
    "airy": ERROR_TYPES,
    "gaussian": ERROR_TYPES,
    "poly": ("position",) + POLY_ERROR_TYPES,
    "uvbeam": ("position",) + UVBEAM_ERROR_TYPES,
}


def beam_error_types(beam: str | None) -> tuple[str, ...]:
    """The error types that apply to ``beam`` (None: the paper's, as for ``airy``).

    Raises
    ------
    ConfigError
        For a beam without error types.
    """
    if beam is None:
        return ERROR_TYPES
    try:
        return _BEAM_TYPES[str(beam)]
    except KeyError:
        raise ConfigError(f"beam {beam!r} has no error types; expected one of {tuple(_BEAM_TYPES)}") from None


#: Error levels of Table 1.
LEVELS: tuple[str, ...] = ("low", "fiducial", "high")

#: Table 1: standard deviation per antenna and per axis; position in m,
#: beam size in deg of FWHM at the reference frequency, pointing in deg.
DEFAULT_LEVELS: dict[str, dict[str, float]] = {
    "position": {"low": 0.004, "fiducial": 0.02, "high": 0.1},
    "beamsize": {"low": 0.02, "fiducial": 0.1, "high": 0.5},
    "pointing": {"low": 0.04, "fiducial": 0.2, "high": 1.0},
}

#: Levels of the poly-beam perturbations, as :data:`nonred.instrument.polybeam.PERTURBATION_LEVELS`
#: (kept equal by the tests; sources there): ``mainlobe`` and ``stretch`` the standard
#: deviation about 1, ``rotation`` in deg or ``"uniform"`` in [0, 360) deg,
#: ``sidelobe`` the ``perturb_scale``.
DEFAULT_POLY_LEVELS: dict[str, dict[str, float | str]] = {
    "mainlobe": {"low": 0.01, "fiducial": 0.02, "high": 0.05},
    "stretch": {"low": 0.01, "fiducial": 0.02, "high": 0.05},
    "rotation": {"low": 5.0, "fiducial": 10.0, "high": "uniform"},
    "sidelobe": {"low": 0.05, "fiducial": 0.1, "high": 0.2},
}

#: A scale factor of the fiducial set (the canonical decimal).
FACTOR_PATTERN = DECIMAL_PATTERN

#: The name of a config error set.
SET_NAME_PATTERN = TOKEN_PATTERN

_TYPE_ALT = "|".join(ALL_ERROR_TYPES)
_LEVEL_ALT = "|".join(LEVELS)
_BUILTIN_PATTERN = (
    rf"(?:none|fiducial|(?:{_TYPE_ALT})-(?:{_LEVEL_ALT})"
    rf"|fiducialx{FACTOR_PATTERN}|(?:{_TYPE_ALT})-fiducialx{FACTOR_PATTERN})"
)
_SCALED = re.compile(rf"(?:(?P<type>{_TYPE_ALT})-)?fiducialx(?P<factor>.*)")

#: Regular expression of every built-in ``{errors}`` name (no named sets),
#: self-contained (a non-capturing group, unanchored) for a Snakemake
#: ``wildcard_constraints`` entry; :func:`errors_pattern` adds named sets.
ERRORS_PATTERN: str = _BUILTIN_PATTERN


def _check_levels(levels: Mapping[str, Mapping[str, float | str]], types: Sequence[str] = ERROR_TYPES) -> None:
    for t in types:
        if t not in levels:
            raise ValueError(f"error levels lack the type {t!r}; expected types {tuple(types)}")
        for lv in LEVELS:
            if lv not in levels[t]:
                raise ValueError(f"error levels of {t!r} lack the level {lv!r}; expected levels {LEVELS}")
            value = levels[t][lv]
            if t == "rotation" and value == "uniform":
                continue
            if not float(value) >= 0:
                raise ValueError(f"sigma of {t}-{lv} must be non-negative, got {value!r}")


def _builtin(name: str) -> bool:
    return re.fullmatch(_BUILTIN_PATTERN, name) is not None


def check_error_sets(sets: Mapping[str, Mapping[str, float]] | None) -> dict[str, dict[str, float]]:
    """Validate named error sets and complete them with zeros.

    Parameters
    ----------
    sets : mapping or None
        ``{name: {type: sigma}}``; types from :data:`ALL_ERROR_TYPES`
        (position in m, beam size in deg of FWHM, pointing in deg; the poly
        beam's ``mainlobe`` and ``stretch`` dimensionless, ``rotation`` in
        deg, ``sidelobe`` the ``perturb_scale``), missing ones are 0; and
        optionally :data:`OUTLIER_KEY` (0 or 1: the outlier antenna of
        config ``poly_outlier``, poly beam only). ``None`` means no sets.

    Returns
    -------
    dict
        ``{name: {type: sigma}}`` with every type of :data:`ALL_ERROR_TYPES`
        and :data:`OUTLIER_KEY` present, as floats.

    Raises
    ------
    ValueError
        If a name is not of the form :data:`SET_NAME_PATTERN`, clashes with
        the built-in grammar (or is an error type or a level), names an
        unknown type, a sigma is negative or not finite, or ``outlier`` is
        neither 0 nor 1.
    """
    if sets is None:
        return {}
    if not isinstance(sets, Mapping):
        raise ValueError(f"error sets must be a mapping name -> {{type: sigma}}, got {type(sets).__name__}")
    out: dict[str, dict[str, float]] = {}
    for name, sig in sets.items():
        if isinstance(name, str) and (_builtin(name) or name in ALL_ERROR_TYPES or name in LEVELS):
            raise ValueError(
                f"error set name {name!r} clashes with the built-in errors grammar "
                "('none', 'fiducial', '{type}-{level}', 'fiducialx{F}', '{type}-fiducialx{F}', "
                "or a bare type or level); choose another name"
            )
        if not isinstance(name, str) or re.fullmatch(SET_NAME_PATTERN, name) is None:
            raise ValueError(
                f"error set name {name!r} must be lowercase letters and digits starting with a letter "
                f"(pattern {SET_NAME_PATTERN})"
            )
        if not isinstance(sig, Mapping):
            raise ValueError(f"error set {name!r} must map error types to sigmas, got {sig!r}")
        unknown = sorted(set(sig) - set(ALL_ERROR_TYPES) - {OUTLIER_KEY})
        if unknown:
            raise ValueError(
                f"error set {name!r} has unknown types {unknown}; expected some of {ALL_ERROR_TYPES + (OUTLIER_KEY,)}"
            )
        full = {}
        for t in ALL_ERROR_TYPES:
            val = float(sig.get(t, 0.0))
            if not (np.isfinite(val) and val >= 0):
                raise ValueError(f"sigma of {t} in error set {name!r} must be finite and non-negative, got {val!r}")
            full[t] = val
        flag = sig.get(OUTLIER_KEY, 0)
        if isinstance(flag, bool):
            flag = int(flag)
        if flag not in (0, 1):
            raise ValueError(f"{OUTLIER_KEY} in error set {name!r} must be 0 or 1 (false or true), got {flag!r}")
        full[OUTLIER_KEY] = float(flag)
        out[name] = full
    return out


def errors_pattern(sets: Mapping[str, Mapping[str, float]] | None = None) -> str:
    """Regular expression of every ``{errors}`` name, named sets included.

    Parameters
    ----------
    sets : mapping or None
        The config's named error sets (validated by :func:`check_error_sets`).

    Returns
    -------
    str
        A self-contained, unanchored non-capturing group, for a Snakemake
        ``wildcard_constraints`` entry; :data:`ERRORS_PATTERN` without sets.
    """
    names = sorted(check_error_sets(sets), key=lambda n: (-len(n), n))
    if not names:
        return _BUILTIN_PATTERN
    return "(?:" + _BUILTIN_PATTERN + "|" + "|".join(re.escape(n) for n in names) + ")"


def _foreign(name: str, found: Sequence[str], beam: str | None, types: Sequence[str]) -> ConfigError:
    if "mainlobe" in types:
        hint = "; beamsize and pointing are Airy/Gaussian errors"
    elif "stretch" in types:
        hint = (
            "; beamsize and pointing are Airy/Gaussian errors, mainlobe and sidelobe the poly beam's model "
            "(a beam from a file takes stretch, rotation and the outlier)"
        )
    else:
        hint = "; the poly beam's are " + ", ".join(POLY_ERROR_TYPES) + " and the outlier"
    return ConfigError(
        f"errors {name!r} asks for {', '.join(found)}, which do not apply to beam {beam or 'airy'!r} "
        f"(its error types: {', '.join(types)}{hint})"
    )


def parse_errors(
    name: str,
    levels: Mapping[str, Mapping[str, float]] = DEFAULT_LEVELS,
    *,
    sets: Mapping[str, Mapping[str, float]] | None = None,
    beam: str | None = None,
    poly_levels: Mapping[str, Mapping[str, float | str]] | None = None,
) -> dict[str, float | str]:
    """Standard deviation of each error type for an ``{errors}`` wildcard value.

    Parameters
    ----------
    name : str
        ``"none"`` (no errors), ``"fiducial"`` (every type of the beam at
        its fiducial level), ``"{type}-{level}"`` (that type only), with
        type in :data:`ALL_ERROR_TYPES` and level in :data:`LEVELS`;
        ``"fiducialx{F}"`` (every type at ``F`` times its fiducial level),
        ``"{type}-fiducialx{F}"`` (that type only), with ``F`` matching
        :data:`FACTOR_PATTERN`; or the name of one of ``sets``.
    levels : mapping
        ``levels[type][level]`` = sigma (the config's ``errors`` section).
    sets : mapping or None, optional
        Named sets of explicit sigmas, ``{name: {type: sigma}}``; types left
        out are 0 (see :func:`check_error_sets`).
    beam : str or None, optional
        The beam the errors apply to (:func:`beam_error_types`). None or an
        Airy-like beam: the types of Table 1, as the paper. ``"poly"``:
        ``position`` and :data:`POLY_ERROR_TYPES`, so ``fiducial`` means
        positions and the four perturbations at fiducial. ``"uvbeam"``:
        ``position`` and :data:`UVBEAM_ERROR_TYPES`.
    poly_levels : mapping or None, optional
        Levels of the poly types (the config's ``poly_errors``; default
        :data:`DEFAULT_POLY_LEVELS`); used for ``beam="poly"`` and ``"uvbeam"`` only.

    Returns
    -------
    dict
        ``{type: sigma}`` for every type of the beam; for the poly and uvbeam beams also
        :data:`OUTLIER_KEY` (0.0 or 1.0). ``rotation`` may be ``"uniform"``.

    Raises
    ------
    ConfigError
        If ``name`` asks for a type that does not apply to ``beam``.
    ValueError
        If ``name`` is not one of the forms above, ``levels`` lacks a
        needed entry, or ``sets`` is invalid.

    Notes
    -----
    A scaled sigma is ``F * fiducial`` in floating point; as
    :func:`nonred.instrument.antennas.draw_antennas` only scales fixed deviates by
    it, ``fiducialx1`` gives exactly the ``fiducial`` antennas.
    """
    types = beam_error_types(beam)
    poly = any(t in POLY_ERROR_TYPES for t in types)  # poly and uvbeam: poly_levels and the outlier
    table: dict[str, Mapping[str, float | str]] = dict(levels)
    if poly:
        table.update({t: v for t, v in (DEFAULT_POLY_LEVELS if poly_levels is None else poly_levels).items()})
    _check_levels(table, types)
    named = check_error_sets(sets)
    sigmas: dict[str, float | str] = {t: 0.0 for t in types}
    if poly:
        sigmas[OUTLIER_KEY] = 0.0
    if name == "none":
        return sigmas
    if name == "fiducial":
        return {**sigmas, **{t: _level(table, t, "fiducial") for t in types}}
    if isinstance(name, str) and name in named:
        full = named[name]
        found = [t for t in (*ALL_ERROR_TYPES, OUTLIER_KEY) if t not in sigmas and full[t] != 0.0]
        if found:
            raise _foreign(name, found, beam, types)
        return {t: full[t] for t in sigmas}
    typ, sep, lev = str(name).partition("-")
    if sep and typ in ALL_ERROR_TYPES and lev in LEVELS:
        if typ not in types:
            raise _foreign(name, [typ], beam, types)
        sigmas[typ] = _level(table, typ, lev)
        return sigmas
    scaled = _SCALED.fullmatch(str(name))
    if scaled is not None:
        text = scaled.group("factor")
        if re.fullmatch(FACTOR_PATTERN, text) is None:
            raise ValueError(
                f"unknown errors value {name!r}: the fiducial scale factor {text!r} must be a positive "
                "decimal written plainly, without leading or trailing zeros (e.g. 0.25, 0.5, 2, 1.5)"
            )
        factor = float(text)
        if scaled.group("type") is not None and scaled.group("type") not in types:
            raise _foreign(name, [scaled.group("type")], beam, types)
        for t in types if scaled.group("type") is None else (scaled.group("type"),):
            fid = _level(table, t, "fiducial")
            if isinstance(fid, str):
                raise ValueError(f"errors {name!r}: the fiducial level of {t} is {fid!r}, which cannot be scaled")
            sigmas[t] = factor * fid
        return sigmas
    allowed = ", ".join(f"{t}-{lv}" for t in types for lv in LEVELS)
    extra = f"; or a named set: {', '.join(sorted(named))}" if named else ""
    raise ValueError(
        f"unknown errors value {name!r}; expected 'none', 'fiducial' or one of: {allowed}; "
        f"or 'fiducialx{{F}}' / '{{type}}-fiducialx{{F}}' with F a positive decimal (e.g. 0.5, 2){extra}"
    )


def _level(table: Mapping[str, Mapping[str, float | str]], typ: str, level: str) -> float | str:
    value = table[typ][level]
    return "uniform" if typ == "rotation" and value == "uniform" else float(value)


# --------------------------------------------------------------------------
# {axes}: the axes beyond the paper
# --------------------------------------------------------------------------


def format_field(ra0_deg: float) -> str:
    """The field name of a zenith RA: ``lst{H}h`` with H = RA / 15 deg (150 deg -> ``lst10h``).

    H is rounded to 1e-6 h.
    """
    hours = round(float(ra0_deg) / 15.0, 6)
    if not 0 <= hours < 24:
        raise ConfigError(f"field RA {ra0_deg} deg is outside [0, 360)")
    return "lst0h" if hours == 0 else f"lst{format_decimal(hours)}h"


def parse_field(field: str) -> float:
    """The zenith RA, deg, of a field name ``lst{H}h``."""
    text = str(field)
    if re.fullmatch(FIELD_PATTERN, text) is None or not float(text[3:-1]) < 24:
        raise ConfigError(
            f"field {field!r} is not 'lst<H>h' with 0 <= H < 24 written plainly (the LST of the zenith, hours)"
        )
    return 15.0 * float(text[3:-1])


#: The axes of a vis file's stem, in the order they are written (after ``_s{seed}``).
VIS_AXES: tuple[Axis, ...] = stage_axes("vis")
#: The axes of a cal file's name after ``_{cut}``: how the gain solutions
#: were post-processed (``_smooth-{name}``, a smoother of config ``smoothing``).
CAL_AXES: tuple[Axis, ...] = stage_axes("cal")
#: The axes of a pspec file's name after the cal axes: what was done to the
#: calibrated data before the delay transform (``_filt-{name}``, a filter of
#: config ``filters``).
PSPEC_AXES: tuple[Axis, ...] = stage_axes("pspec")


def _optional(a: Axis) -> str:
    """An axis's part of a name as an optional group."""
    return rf"(?:_{re.escape(a.marker)}{a.pattern})?"


def _piece(a: Axis) -> str:
    """An axis's part of a name, optional, with a named group for the value."""
    return rf"(?:_{re.escape(a.marker)}(?P<{a.key}>{a.pattern}))?"


def axes_pattern(axes: Sequence[Axis] = VIS_AXES) -> str:
    """Regular expression of the ``{axes}`` wildcard of ``axes`` (unanchored, no named groups)."""
    return "".join(_optional(a) for a in axes)


#: Regular expression of the ``{axes}`` wildcard: the non-default axes of a vis stem.
AXES_PATTERN = axes_pattern(VIS_AXES)

_TRACK, _FIELD = "track", "field"
#: The ``{axes}`` of a snapshot (a vis file: no ``_track-``) and of a track (``_track-{name}`` required).
SNAPSHOT_AXES_PATTERN = axes_pattern(tuple(a for a in VIS_AXES if a.key != _TRACK))
TRACK_AXES_PATTERN = "".join(
    rf"_{re.escape(a.marker)}{a.pattern}" if a.key == _TRACK else _optional(a) for a in VIS_AXES if a.key != _FIELD
)

#: The axes added after the first tables were written, with their paper values (the axes' defaults): a row
#: or a table that lacks one, written before the axis existed, takes it (metrics and study tables). The
#: study-only axes (a track) are left out: the paper's metrics table has none.
LATER_AXIS_DEFAULTS = {a.key: a.default for a in later_axes() if a.in_sweeps}

#: The study's axes a row or a table may lack, with their paper values: every axis added after the first tables.
STUDY_AXIS_DEFAULTS = {a.key: a.default for a in later_axes()}

#: Regular expressions of the ``{calaxes}`` and ``{psaxes}`` wildcards.
CAL_AXES_PATTERN = axes_pattern(CAL_AXES)
PSPEC_AXES_PATTERN = axes_pattern(PSPEC_AXES)

#: The wildcard of each stage's axes in the rules' file names (``{axes}``, ``{calaxes}``, ``{psaxes}``).
STAGE_WILDCARDS = {"vis": "axes", "cal": "calaxes", "pspec": "psaxes"}

#: The Snakefile's wildcard constraints of the axes: each stage's part of a name, and the value of a wildcard
#: named after an axis (``{smoothing}`` of rule smooth, ``{diffuse}`` of rule diffuse_sky).
AXIS_WILDCARDS: dict[str, str] = {
    **{wildcard: axes_pattern(stage_axes(stage)) for stage, wildcard in STAGE_WILDCARDS.items()},
    **{a.key: a.pattern for a in AXES},
}


def _defaults(axes: Sequence[Axis], defaults: Mapping[str, str] | None) -> dict[str, str]:
    out = {a.key: a.default for a in axes if a.default is not None}
    out.update(defaults or {})
    missing = [a.key for a in axes if a.key not in out]
    if missing:
        raise ConfigError(f"no default value given for the axes {missing}")
    return out  # type: ignore[return-value]


def format_axes(
    values: Mapping[str, str], *, axes: Sequence[Axis] = VIS_AXES, defaults: Mapping[str, str] | None = None
) -> str:
    """The ``{axes}`` part of a name: ``_{marker}{value}`` for each axis whose value is not its default.

    Parameters
    ----------
    values : mapping
        Axis key -> value; a missing key takes the default.
    axes : sequence of Axis
    defaults : mapping, optional
        Defaults that override (or supply) the axes' own.

    Raises
    ------
    ConfigError
        If a value does not match its axis's pattern, or a key is not an axis.
    """
    known = {a.key for a in axes}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(f"unknown axes {unknown}; expected some of {sorted(known)}")
    dflt = _defaults(axes, defaults)
    _check_exclusive({k: str(values.get(k, dflt[k])) for k in dflt}, dflt)
    parts = []
    for a in axes:
        value = str(values.get(a.key, dflt[a.key]))
        if value == dflt[a.key]:
            continue
        if re.fullmatch(a.pattern, value) is None:
            raise ConfigError(f"axis {a.key}: value {value!r} does not match {a.pattern}")
        parts.append(f"_{a.marker}{value}")
    return "".join(parts)


def parse_axes(
    text: str, *, axes: Sequence[Axis] = VIS_AXES, defaults: Mapping[str, str] | None = None
) -> dict[str, str]:
    """Inverse of :func:`format_axes`: every axis's value, defaults filled in.

    Raises
    ------
    ConfigError
        If ``text`` does not read as the axes in their order.
    """
    dflt = _defaults(axes, defaults)
    match = re.fullmatch("".join(_piece(a) for a in axes), text)
    if match is None:
        form = "".join(f"[_{a.marker}<{a.key}>]" for a in axes)
        raise ConfigError(f"scenario axes {text!r} do not read as {form}")
    values = {a.key: match.group(a.key) or dflt[a.key] for a in axes}
    _check_exclusive({a.key: match.group(a.key) or dflt[a.key] for a in axes if match.group(a.key)}, dflt)
    return values


def _check_exclusive(values: Mapping[str, str], defaults: Mapping[str, str]) -> None:
    """Stop if two axes of :data:`EXCLUSIVE_AXES` both differ from their defaults (a field and a track)."""
    for one, other in EXCLUSIVE_AXES:
        if one in values and other in values and values[one] != defaults[one] and values[other] != defaults[other]:
            raise ConfigError(
                f"a scenario has a {one} or a {other}, never both: got {one} {values[one]!r} and "
                f"{other} {values[other]!r} (a track's snapshots take their LSTs from config 'tracks')"
            )


def parse_post(calaxes: str, psaxes: str = "") -> dict[str, str]:
    """The cal and pspec axes (``smoothing``, ``filter``) of a name's suffixes, defaults filled in.

    The inverse of :func:`nonred.config.post_suffix`.
    """
    return {**parse_axes(calaxes, axes=CAL_AXES), **parse_axes(psaxes, axes=PSPEC_AXES)}

"""Configuration: semantic checks, wildcards and the scenarios to run.

The schema (``config/schema.yaml``) catches wrong keys, types and ranges;
:func:`check_config` adds the checks that need more than one value at a
time. How file names spell scenarios (``{errors}``, ``{cut}``, the
``{axes}`` beyond the paper) is fixed in :mod:`nonred.names`; the names
it defines are re-exported here, and this module adds what needs the
config: the defaults of the axes (the paper's field comes from
``sky.ra0_deg``), :class:`Scenario` and the lists of scenarios to run
(``docs/scenarios.md`` explains the names to users). The axes beyond the
paper are those of the registry :data:`nonred.axes.AXES`: their defaults,
the names each must be defined under, and the keys and expansion of
``sweeps`` are read from it; the figures are those of
:data:`nonred.figures.FIGURES`.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from nonred.axes import AXES, AXIS, column_axes, sweep_axes
from nonred.figures import figure_keys
from nonred.instrument.layout import build_layout, minimum_cutoff
from nonred.instrument.uvbeam import check_uvbeam_file
from nonred.names import (
    CAL_AXES,
    DEFAULT_POLY_LEVELS,
    ERROR_TYPES,
    LEVELS,
    POLY_ERROR_TYPES,
    PSPEC_AXES,
    ConfigError,
    format_axes,
    format_cut,
    format_field,
    parse_errors,
    parse_field,
    parse_weighting,
    weighting_kind,
)
from nonred.names import parse_axes as _parse_axes
from nonred.reading import read_band, read_settings

__all__ = [
    "BEAMS",
    "Scenario",
    "check_config",
    "check_cutoffs",
    "frequencies",
    "default_field",
    "axes_suffix",
    "parse_axes",
    "check_axis_value",
    "post_suffix",
    "check_errors_name",
    "check_uvbeam_config",
    "UVBEAM_FILE_KEY",
    "errors_kwargs",
    "scenario_sigmas",
    "EXTRA_FIGURES",
    "paper_scenarios",
    "sweep_scenarios",
    "figure_scenarios",
    "DIFFUSE_FIGURES",
    "diffuse_scenarios",
    "deep_merge",
]

BEAMS = ("airy", "gaussian", "poly", "uvbeam")
#: The config key of the ``uvbeam`` beam's file.
UVBEAM_FILE_KEY = "beam.uvbeam_file"
#: The paper's values of the new axes (their defaults in :data:`nonred.axes.AXES`): no noise, smooth gains.
NO_NOISE = AXIS["noise"].default
SMOOTH_GAINS = AXIS["gains"].default
#: The paper's post-processing: gain solutions unsmoothed, no delay filter.
NO_SMOOTHING = AXIS["smoothing"].default
NO_FILTER = AXIS["filter"].default
#: The paper's sky: point sources only, no diffuse emission (the ``{diffuse}`` axis).
NO_DIFFUSE = AXIS["diffuse"].default
#: A single snapshot, not a time track (the ``{track}`` axis); and the field of a track (it has none: its
#: snapshots take their LSTs from config ``tracks``).
NO_TRACK = AXIS["track"].default
NO_FIELD = "none"
#: Models a config ``diffuse`` entry may name.
DIFFUSE_MODELS = ("synchrotron", "file")
#: Figures beyond the paper drawn on the point sources plus the diffuse sky
#: (``figure_scenarios`` keys; target ``diffuse``, not part of ``paper_scenarios``).
DIFFUSE_FIGURES = figure_keys("diffuse")


def deep_merge(base: Mapping[str, Any], overlay: Mapping[str, Any]) -> dict[str, Any]:
    """Merge ``overlay`` into ``base`` as Snakemake's ``--configfile`` does.

    Dicts merge key by key; any other value (lists included) is replaced.
    """
    out = dict(base)
    for key, value in overlay.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def default_field(config: Mapping[str, Any]) -> str:
    """The paper's field (from ``sky.ra0_deg``), which file names leave out."""
    return format_field(float(config["sky"]["ra0_deg"]))


def axes_suffix(*, config: Mapping[str, Any], **values: str) -> str:
    """The ``{axes}`` part of a file name: each vis axis not at the paper's default (:func:`nonred.names.format_axes`).

    Parameters
    ----------
    config : mapping
    **values : str
        Value of each vis axis of :data:`nonred.axes.AXES` (``noise``, ``field``, ``track``, ``gains``,
        ``diffuse``); a missing one takes the paper's.

    A track (``track`` not ``none``) has no field: ``field`` must then be ``none`` (or the paper's, which is
    not written); a snapshot needs a field.

    Raises
    ------
    ConfigError
        For a field and a track both, a field ``none`` without a track, or a key that is no vis axis.
    """
    values = dict(values)
    field = values.get("field", default_field(config))
    if values.get("track", NO_TRACK) != NO_TRACK and field in (NO_FIELD, default_field(config)):
        values["field"] = default_field(config)
    elif field == NO_FIELD:
        raise ConfigError("field 'none' is a track's: a single snapshot needs a field lst<H>h")
    return format_axes(values, defaults=_axis_defaults(config))


def parse_axes(axes: str, config: Mapping[str, Any]) -> dict[str, str]:
    """Inverse of :func:`axes_suffix`: every vis axis (``noise``, ``field``, ``track``, ...) with defaults filled in.

    A track's ``field`` is ``none``; a snapshot's ``track`` is ``none``.
    """
    values = _parse_axes(axes, defaults=_axis_defaults(config))
    if values["track"] != NO_TRACK:
        values["field"] = NO_FIELD
    return values


def post_suffix(**values: str) -> tuple[str, str]:
    """The parts of cal and pspec names after ``_{cut}``: ``({calaxes}, {psaxes})``.

    ``values`` are the cal and pspec axes (``smoothing``, ``filter``); ``{calaxes}`` is ``_smooth-{name}``
    for smoothed gain solutions and ``{psaxes}`` is ``_filt-{name}`` for delay-filtered power spectra; each
    is empty at the paper's value (``none``).
    """
    cal = {a.key for a in CAL_AXES}
    return (
        format_axes({k: v for k, v in values.items() if k in cal}, axes=CAL_AXES),
        format_axes({k: v for k, v in values.items() if k not in cal}, axes=PSPEC_AXES),
    )


def _axis_defaults(config: Mapping[str, Any]) -> dict[str, str]:
    """The paper's value of every axis: its default in the registry, the field's from ``sky.ra0_deg``."""
    return {a.key: default_field(config) if a.default is None else a.default for a in AXES}


def check_axis_value(config: Mapping[str, Any], key: str, value: str, *, where: str) -> str:
    """Stop unless ``value`` is the paper's value of axis ``key`` or a name defined in its config section.

    Parameters
    ----------
    config : mapping
    key : str
        An axis of :data:`nonred.axes.AXES`.
    value : str
    where : str
        The config key the value was read from, for the message (``sweeps``, ``study.slices.noise.noise``).

    Returns
    -------
    str
        ``value``, unchanged.

    Raises
    ------
    ConfigError
        Naming ``where``, the value and the section it is not defined under (the field: not ``lst<H>h``).
    """
    axis = AXIS[key]
    if axis.section is None:  # the field spells itself: lst<H>h
        try:
            parse_field(value)
        except ConfigError as err:
            raise ConfigError(f"{where}: {err}") from err
        return value
    defined: Any = config
    for part in axis.section.split("."):
        defined = defined.get(part) if isinstance(defined, Mapping) else None
    if value != axis.default and value not in (defined or {}):
        raise ConfigError(f"{where}: {key} {value!r} is neither {axis.default!r} nor defined under {axis.section!r}")
    return value


def errors_kwargs(config: Mapping[str, Any], beam: str | None = None) -> dict[str, Any]:
    """Keyword arguments of :func:`nonred.names.parse_errors` from the config: levels, sets, beam, poly levels."""
    return {
        "levels": config["errors"],
        "sets": config.get("error_sets") or None,
        "beam": beam,
        "poly_levels": config.get("poly_errors") or None,
    }


def check_errors_name(errors: str, config: Mapping[str, Any] | None = None, *, beam: str | None = None) -> str:
    """Validate an ``{errors}`` wildcard (by :func:`nonred.names.parse_errors`); returns it unchanged.

    With ``config``, its ``errors`` levels, ``poly_errors`` and ``error_sets`` are used; with
    ``beam``, the name must ask only for error types of that beam (None: the paper's types).
    """
    kwargs: dict[str, Any] = {"beam": beam}
    if config is not None:
        kwargs = errors_kwargs(config, beam)
    try:
        parse_errors(errors, **kwargs)
    except ValueError as err:
        raise ConfigError(str(err)) from err
    return errors


def scenario_sigmas(config: Mapping[str, Any], errors: str, beam: str) -> dict[str, Any]:
    """The error sigmas of an ``{errors}`` name for ``beam`` (:func:`nonred.names.parse_errors`), as ConfigError."""
    try:
        return parse_errors(errors, **errors_kwargs(config, beam))
    except ValueError as err:
        raise ConfigError(str(err)) from err


def frequencies(config: Mapping[str, Any]) -> np.ndarray:
    """The frequency grid, Hz: ``numpy.linspace(start, stop, n_chan)`` (band edges inclusive; :class:`Band`)."""
    return read_band(config["frequency"]).freqs


@dataclass(frozen=True, order=True)
class Scenario:
    """One calibrated simulation: the wildcards of a cal/pspec file.

    ``axes`` is the file-name suffix of the vis axes beyond the paper
    (:func:`axes_suffix`; empty for the paper's scenarios). The other fields
    after ``cut`` are the axes of :data:`nonred.axes.AXES`, one each, with the
    paper's value as default (``tests/test_registry.py`` fails if one is
    missing), in the order of the tables' columns, so that scenarios sort as
    before an axis was added: ``noise``, ``field`` (the paper's ``lst10h``;
    ``none`` for a track), ``gains``, then ``smoothing``, ``filter``,
    ``diffuse`` (a key of config ``diffuse``, or ``none`` for the paper's point
    sources only) and ``track`` (a key of config ``tracks``: a time track of
    snapshots; or ``none``, a single snapshot at ``field``).
    """

    array: str
    beam: str
    errors: str
    seed: int
    cut: str
    noise: str = NO_NOISE
    field: str = "lst10h"
    gains: str = SMOOTH_GAINS
    axes: str = ""
    smoothing: str = NO_SMOOTHING
    filter: str = NO_FILTER
    diffuse: str = NO_DIFFUSE
    track: str = NO_TRACK

    def as_dict(self) -> dict[str, Any]:
        """The scenario's axes as a plain dict (``weighting`` is the name, as ``cut``; ``weighting_kind`` its kind).

        In the order of the tables' columns: the paper's wildcards, the first axes, the weighting, the later axes.
        """
        out: dict[str, Any] = {k: getattr(self, k) for k in ("array", "beam", "errors", "seed", "cut")}
        first = [a.key for a in column_axes() if a.generation == 0]
        out.update({k: getattr(self, k) for k in first})
        out.update(weighting=self.cut, weighting_kind=weighting_kind(self.cut))
        out.update({a.key: getattr(self, a.key) for a in column_axes() if a.key not in first})
        return out

    def axis_values(self, stage: str) -> dict[str, str]:
        """The values of the axes of one stage's names (``vis``, ``cal`` or ``pspec``)."""
        return {a.key: getattr(self, a.key) for a in AXES if a.stage == stage}

    @property
    def vis_stem(self) -> str:
        """``{array}_{beam}_{errors}_s{seed}{axes}``, the stem of the vis file."""
        return f"{self.array}_{self.beam}_{self.errors}_s{self.seed}{self.axes}"

    @property
    def cal_stem(self) -> str:
        """``{vis_stem}_{cut}{calaxes}``, the stem of the cal file (``_smooth-{name}`` if smoothed)."""
        return f"{self.vis_stem}_{self.cut}{post_suffix(**self.axis_values('cal'))[0]}"

    @property
    def stem(self) -> str:
        """``{vis_stem}_{cut}{calaxes}{psaxes}``, the stem of the pspec file (the paper's: ``{vis_stem}_{cut}``)."""
        return f"{self.cal_stem}{post_suffix(**self.axis_values('pspec'))[1]}"


def make_scenario(
    config: Mapping[str, Any],
    array: str,
    beam: str,
    errors: str,
    seed: int,
    cut: str,
    **axes: str,
) -> Scenario:
    """A :class:`Scenario` with its file-name suffix worked out from the config's defaults.

    ``axes`` are values of axes of :data:`nonred.axes.AXES` (``noise=``, ``field=``, ``smoothing=``, ...);
    the others take the paper's. ``track`` (a key of config ``tracks``) makes it a time track, whose
    ``field`` is ``none``; giving a field other than the paper's with a track raises :class:`ConfigError`
    (a scenario has one or the other).
    """
    unknown = sorted(set(axes) - set(AXIS))
    if unknown:
        raise ConfigError(f"unknown scenario axes {unknown}; expected some of {sorted(AXIS)}")
    values = {**_axis_defaults(config), **{k: str(v) for k, v in axes.items() if v is not None}}
    if values["track"] != NO_TRACK:
        if axes.get("field") not in (None, NO_FIELD):
            raise ConfigError(
                f"a scenario has a field or a track, never both: got field {axes['field']!r} and track "
                f"{values['track']!r}"
            )
        values["field"] = NO_FIELD
    vis = {a.key: values[a.key] for a in AXES if a.stage == "vis"}
    return Scenario(array, beam, errors, int(seed), cut, axes=axes_suffix(config=config, **vis), **values)


def _cuts(config: Mapping[str, Any]) -> list[str]:
    return [format_cut(c) for c in config["calibration"]["cutoffs"]] + ["nocut"]


def figure_scenarios(config: Mapping[str, Any], *, seed: int | None = None) -> dict[str, list[Scenario]]:
    """The scenarios each figure needs, keyed by figure name.

    Figures are drawn for ``figure_seed`` unless ``seed`` is given.
    """
    s = int(config["figure_seed"] if seed is None else seed)
    poly_grid = [f"{t}-{lvl}" for t in POLY_ERROR_TYPES for lvl in LEVELS]

    def sc(*args: Any) -> Scenario:
        return make_scenario(config, *args)

    grid = [f"{t}-{lvl}" for t in ERROR_TYPES for lvl in LEVELS]
    sizes = [a for a in ("half", "hera", "double") if a in config["arrays"]]
    cuts = _cuts(config)
    return {
        "fig02": [sc("hera", "airy", e, s, "nocut") for e in grid],
        "fig03": [sc(a, "airy", "fiducial", s, "nocut") for a in sizes],
        "fig04": [sc("hera", b, "none", s, "nocut") for b in ("gaussian", "airy", "poly")],
        "fig05": [sc("hera", "airy", "none", s, "nocut")],
        "fig06": [sc("hera", "airy", e, s, "nocut") for e in ("none", "fiducial")],
        "fig07": [sc("hera", "airy", e, s, "nocut") for e in grid],
        "fig08": [sc(a, "airy", "fiducial", s, "nocut") for a in sizes],
        "fig10": [sc("hera", "airy", "fiducial", s, c) for c in cuts],
        "fig11": [sc("hera", "airy", "fiducial", s, c) for c in cuts],
        "fig12": [
            sc("hera", "airy", "none", s, "nocut"),
            sc("hera", "airy", "fiducial", s, "nocut"),
            sc("hera", "airy", "fiducial", s, "cut6"),
        ],
        # beyond the paper: Figs. 6 and 11 on the point sources plus the diffuse sky (target `diffuse`)
        "fig06d": [
            make_scenario(config, "hera", "airy", e, s, "nocut", diffuse=_figure_diffuse(config))
            for e in ("none", "fiducial")
        ],
        "fig11d": [
            make_scenario(config, "hera", "airy", "fiducial", s, c, diffuse=_figure_diffuse(config)) for c in cuts
        ],
        # beyond the paper: Figs. 2 and 7 for the poly beam's perturbations (target `poly`, not in window.csv)
        "fig02p": [sc("hera", "poly", e, s, "nocut") for e in poly_grid],
        "fig07p": [sc("hera", "poly", e, s, "nocut") for e in poly_grid],
        # the claim on gain structure (paper Sec. 2.3): a 0.1 % ripple on otherwise perfect data
        "claims": [
            make_scenario(config, "hera", "airy", "none", s, "nocut", gains=name)
            for name in (config.get("claims") or {}).get("ripple_gains", [])
        ],
    }


def _figure_diffuse(config: Mapping[str, Any]) -> str:
    """The diffuse sky of the diffuse figures: config ``figure_diffuse`` (default: the first ``diffuse`` entry)."""
    name = config.get("figure_diffuse")
    if name is None:
        name = next(iter(config.get("diffuse") or {}), "gsm")
    return str(name)


def diffuse_scenarios(config: Mapping[str, Any]) -> list[Scenario]:
    """The scenarios of the diffuse figures (:data:`DIFFUSE_FIGURES`) and their point-source twins, sorted.

    The twins (the same scenarios on the point sources only) are the paper's
    and let the captions compare the two skies.
    """
    figs = figure_scenarios(config)
    found: set[Scenario] = set()
    for key in DIFFUSE_FIGURES:
        for sc in figs[key]:
            found.add(sc)
            found.add(make_scenario(config, sc.array, sc.beam, sc.errors, sc.seed, sc.cut))
    return sorted(found)


def sweep_scenarios(config: Mapping[str, Any]) -> list[Scenario]:
    """Scenarios of the ``sweeps`` block: each entry's cartesian product, for every seed.

    An entry lists ``arrays``, ``beams``, ``errors``, ``cuts``, optionally ``seeds`` (default: config
    ``seeds``) and the values of any axis of :func:`nonred.axes.sweep_axes` under its option (``noise``,
    ``fields``, ...; an axis left out takes the paper's value).
    """
    defaults = _axis_defaults(config)
    axes = sweep_axes()
    out: list[Scenario] = []
    for entry in config.get("sweeps", []) or []:
        lists = [entry.get(a.option, [defaults[a.key]]) for a in axes]
        seeds = entry.get("seeds", config["seeds"])
        for a, b, e, c, s, *values in itertools.product(
            entry["arrays"], entry["beams"], entry["errors"], entry["cuts"], seeds, *lists
        ):
            out.append(make_scenario(config, a, b, e, int(s), c, **{ax.key: v for ax, v in zip(axes, values)}))
    return out


#: Figures beyond the paper whose scenarios are not part of window.csv (they are built by target ``poly``).
EXTRA_FIGURES = figure_keys("poly")


def paper_scenarios(config: Mapping[str, Any]) -> list[Scenario]:
    """Every scenario of window.csv: the figures' needs for every seed, plus sweeps (sorted, unique).

    The scenarios of :data:`EXTRA_FIGURES` (the poly beam's Figs. 2p and 7p, target
    ``poly``) and of :data:`DIFFUSE_FIGURES` (target ``diffuse``, :func:`diffuse_scenarios`) are left out.
    """
    found: set[Scenario] = set()
    for seed in config["seeds"]:
        for name, group in figure_scenarios(config, seed=int(seed)).items():
            if name not in EXTRA_FIGURES and name not in DIFFUSE_FIGURES:
                found.update(group)
    found.update(sweep_scenarios(config))
    return sorted(found)


def _check_scenarios(config: Mapping[str, Any], scenarios: Iterable[Scenario]) -> None:
    settings = read_settings(config)
    for sc in scenarios:
        if sc.array not in config["arrays"]:
            raise ConfigError(f"sweeps: array {sc.array!r} is not defined under 'arrays' ({sorted(config['arrays'])})")
        if sc.beam not in BEAMS:
            raise ConfigError(f"sweeps: beam {sc.beam!r} is not one of {BEAMS}")
        try:
            check_errors_name(sc.errors, config, beam=sc.beam)
            settings.sigmas(sc.errors, sc.beam)  # the poly stretches' bound too
        except ConfigError as err:
            raise ConfigError(f"sweeps: {err}") from err
        parse_weighting(sc.cut)
        if sc.noise != NO_NOISE and sc.noise not in (config.get("noise") or {}).get("levels", {}):
            raise ConfigError(f"sweeps: noise {sc.noise!r} is not defined under 'noise.levels'")
        parse_field(sc.field)
        if sc.gains != SMOOTH_GAINS and sc.gains not in (config.get("gain_structures") or {}):
            raise ConfigError(f"sweeps: gains {sc.gains!r} is not defined under 'gain_structures'")
        if sc.smoothing != NO_SMOOTHING and sc.smoothing not in (config.get("smoothing") or {}):
            raise ConfigError(f"sweeps: smoothing {sc.smoothing!r} is not defined under 'smoothing'")
        if sc.filter != NO_FILTER and sc.filter not in (config.get("filters") or {}):
            raise ConfigError(f"sweeps: filter {sc.filter!r} is not defined under 'filters'")
        if sc.diffuse != NO_DIFFUSE and sc.diffuse not in (config.get("diffuse") or {}):
            raise ConfigError(f"sweeps: diffuse {sc.diffuse!r} is not defined under 'diffuse'")
        settings.check_post(sc.smoothing, sc.filter, where="sweeps")


def check_config(config: Mapping[str, Any]) -> None:
    """Checks beyond the schema; raises :class:`ConfigError` naming the key.

    The config's definitions (band, beam, noise levels, gain structures,
    smoothers, delay filters, tracks, diffuse skies, error sets and poly
    levels) are read and checked by :func:`nonred.reading.read_settings`, the one
    reading the rules' params come from too; besides that:

    - ``figure_seed`` one of ``seeds``;
    - every scenario of ``sweeps`` names a defined array and valid wildcards;
    - ``sky.path`` given when ``sky.source`` is ``file``;
    - ``figure_diffuse`` one of ``diffuse``;
    - ``poly_errors`` complete and its sidelobes below 1;
    - ``beam.uvbeam_file``, when given, a beam file that pyuvdata's UVBeam reads
      and that covers the band, and given when a sweep asks for beam ``uvbeam``
      (:func:`check_uvbeam_config`).
    """
    settings = read_settings(config)
    if int(config["figure_seed"]) not in [int(s) for s in config["seeds"]]:
        raise ConfigError(f"figure_seed {config['figure_seed']} is not one of seeds {list(config['seeds'])}")
    if config["sky"]["source"] == "file" and not config["sky"].get("path"):
        raise ConfigError("sky.path is required when sky.source is 'file'")
    for key in ("calibration", "tables"):
        for c in config[key]["cutoffs"]:
            format_cut(c)
    if config.get("figure_diffuse") is not None and config["figure_diffuse"] not in settings.diffuse:
        raise ConfigError(f"figure_diffuse {config['figure_diffuse']!r} is not defined under 'diffuse'")
    _check_poly(config)
    _check_scenarios(config, sweep_scenarios(config))
    check_uvbeam_config(config, needed=any(sc.beam == "uvbeam" for sc in sweep_scenarios(config)))


def check_uvbeam_config(config: Mapping[str, Any], *, needed: bool = False) -> Any:
    """Check config ``beam.uvbeam_file`` as the ``uvbeam`` scenarios will read it.

    Parameters
    ----------
    config : mapping
    needed : bool, optional
        Whether some scenario asks for beam ``uvbeam`` (then the key must be set).

    Returns
    -------
    nonred.instrument.uvbeam.UVBeamBeams or None
        One unperturbed antenna of the file's beam; None when the key is not set.

    Raises
    ------
    ConfigError
        Naming the key and the path: the key missing while needed, no such file,
        a file pyuvdata's UVBeam cannot read or that is not an az-za beam with an
        X feed, or a band that does not cover ``frequency``
        (:func:`nonred.instrument.uvbeam.check_uvbeam_file`). Raised when the config is read,
        before any job runs, so that nothing is half-written.
    """
    path = (config.get("beam") or {}).get("uvbeam_file")
    if not path:
        if needed:
            raise ConfigError(
                f"{UVBEAM_FILE_KEY} is not set, but a scenario asks for beam 'uvbeam': give the path of a "
                "beam FITS file that pyuvdata's UVBeam reads (az-za, E-field or power)"
            )
        return None

    try:
        return check_uvbeam_file(path, read_settings(config).band.freqs)
    except ValueError as err:
        raise ConfigError(f"{UVBEAM_FILE_KEY} {str(path)!r}: {err}") from err


def _check_poly(config: Mapping[str, Any]) -> None:
    """``poly_errors`` complete, non-negative and sidelobes below 1 (its stretches: :func:`read_settings`).

    ``poly_outlier`` is read by :func:`read_settings`; whether the outlier antenna exists in an array is checked
    when the antennas are drawn.
    """
    levels = config.get("poly_errors") or DEFAULT_POLY_LEVELS
    try:
        parse_errors("fiducial", config["errors"], beam="poly", poly_levels=levels)
    except ValueError as err:
        raise ConfigError(f"poly_errors: {err}") from err
    for lv in LEVELS:
        if not float(levels["sidelobe"][lv]) < 1.0:
            raise ConfigError(
                f"poly_errors.sidelobe.{lv} must be below 1 (perturb_scale), got {levels['sidelobe'][lv]}"
            )


def check_cutoffs(config: Mapping[str, Any]) -> dict[str, float]:
    """Stop early if any configured cutoff is below an array's minimum calibratable one.

    The minimum (:func:`nonred.instrument.layout.minimum_cutoff`, in multiples of the
    separation) depends only on the shape of the array, so it is computed
    once per ``(hex_num, split)``.

    Returns
    -------
    dict
        Array name -> minimum cutoff in multiples of its separation.

    Raises
    ------
    ConfigError
        Naming the key, the cutoff, the array and its minimum.
    """
    cache: dict[tuple[int, bool], float] = {}
    minima: dict[str, float] = {}
    for name, spec in config["arrays"].items():
        shape = (int(spec["hex_num"]), bool(spec.get("split", True)))
        if shape not in cache:
            try:
                cache[shape] = minimum_cutoff(build_layout(shape[0], 1.0, split=shape[1]))
            except ValueError as err:
                raise ConfigError(f"arrays.{name}: {err}") from err
        minima[name] = cache[shape]
    checks: list[tuple[str, str, float]] = []
    for key in ("calibration", "tables"):
        checks += [(f"{key}.cutoffs", name, float(c)) for c in config[key]["cutoffs"] for name in config["arrays"]]
    for sc in sweep_scenarios(config):
        kind, value = parse_weighting(sc.cut)
        if kind == "binary":
            checks.append(("sweeps", sc.array, value))
    study = config.get("study") or {}
    study_cuts = list(study.get("weightings", [])) + [
        w for sl in (study.get("slices") or {}).values() for w in (sl or {}).get("weightings", [])
    ]
    for w in study_cuts:
        kind, value = parse_weighting(w)
        if kind == "binary" and study.get("array") in minima:
            checks.append(("study.weightings", study["array"], value))
    for key, name, value in checks:
        if value < minima[name] - 1e-9:
            sep = float(config["arrays"][name]["sep"])
            raise ConfigError(
                f"{key}: cutoff {value:g} is below the minimum calibratable cutoff of array {name!r}, "
                f"{minima[name]:.4f} x sep = {minima[name] * sep:.3f} m"
            )
    return minima

"""Configuration: semantic checks, wildcards and the scenarios to run.

The schema (``config/schema.yaml``) catches wrong keys, types and ranges;
:func:`check_config` adds the checks that need more than one value at a
time. The wildcard helpers fix how file names spell scenarios
(``DESIGN.md``): ``{errors}`` is ``none``, ``fiducial`` or
``{type}-{level}``; ``{cut}`` is ``nocut`` or ``cut{X}`` with X the cutoff
in multiples of the array's separation, written as in the config.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from nonred.antennas import ERROR_TYPES, LEVELS, parse_errors

__all__ = [
    "ConfigError",
    "ERROR_TYPES",
    "ERROR_LEVELS",
    "BEAMS",
    "Scenario",
    "check_config",
    "check_cutoffs",
    "frequencies",
    "format_cut",
    "parse_cut",
    "check_errors_name",
    "paper_scenarios",
    "sweep_scenarios",
    "figure_scenarios",
    "deep_merge",
]

# The {errors} grammar lives in nonred.antennas; these are its names.
ERROR_LEVELS = LEVELS
BEAMS = ("airy", "gaussian")
_CUT_RE = re.compile(r"^(nocut|cut(?P<x>[0-9]+(\.[0-9]+)?))$")


class ConfigError(ValueError):
    """The configuration is inconsistent; the message names the key."""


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


def format_cut(cutoff: float | None) -> str:
    """The ``{cut}`` wildcard for a cutoff (``None`` -> ``nocut``; 3 -> ``cut3``; 2.5 -> ``cut2.5``)."""
    if cutoff is None:
        return "nocut"
    value = float(cutoff)
    if not value > 0:
        raise ConfigError(f"a cutoff must be positive, got {cutoff!r}")
    return f"cut{int(value)}" if value.is_integer() else f"cut{value:g}"


def parse_cut(cut: str) -> float | None:
    """Inverse of :func:`format_cut`; raises :class:`ConfigError` for a malformed name."""
    match = _CUT_RE.match(cut)
    if match is None:
        raise ConfigError(f"cut wildcard {cut!r} is neither 'nocut' nor 'cut<X>' with X a positive number")
    if match.group("x") is None:
        return None
    value = float(match.group("x"))
    if value <= 0:
        raise ConfigError(f"cut wildcard {cut!r}: the cutoff must be positive")
    return value


def check_errors_name(errors: str) -> str:
    """Validate an ``{errors}`` wildcard (by :func:`nonred.antennas.parse_errors`); returns it unchanged."""
    try:
        parse_errors(errors)
    except ValueError as err:
        raise ConfigError(str(err)) from err
    return errors


def frequencies(config: Mapping[str, Any]) -> np.ndarray:
    """The frequency grid, Hz: ``numpy.linspace(start, stop, n_chan)`` (band edges inclusive)."""
    f = config["frequency"]
    return np.linspace(float(f["start"]), float(f["stop"]), int(f["n_chan"]))


@dataclass(frozen=True, order=True)
class Scenario:
    """One calibrated simulation: the wildcards of a cal/pspec file."""

    array: str
    beam: str
    errors: str
    seed: int
    cut: str

    def as_dict(self) -> dict[str, Any]:
        """The wildcards as a plain dict."""
        return {"array": self.array, "beam": self.beam, "errors": self.errors, "seed": self.seed, "cut": self.cut}

    @property
    def vis_stem(self) -> str:
        """``{array}_{beam}_{errors}_s{seed}``, the stem of the vis file."""
        return f"{self.array}_{self.beam}_{self.errors}_s{self.seed}"

    @property
    def stem(self) -> str:
        """``{array}_{beam}_{errors}_s{seed}_{cut}``, the stem of cal and pspec files."""
        return f"{self.vis_stem}_{self.cut}"


def _cuts(config: Mapping[str, Any]) -> list[str]:
    return [format_cut(c) for c in config["calibration"]["cutoffs"]] + ["nocut"]


def figure_scenarios(config: Mapping[str, Any], *, seed: int | None = None) -> dict[str, list[Scenario]]:
    """The scenarios each figure needs, keyed by figure name.

    Figures are drawn for ``figure_seed`` unless ``seed`` is given.
    """
    s = int(config["figure_seed"] if seed is None else seed)
    sc = Scenario
    grid = [f"{t}-{lvl}" for t in ERROR_TYPES for lvl in ERROR_LEVELS]
    sizes = [a for a in ("half", "hera", "double") if a in config["arrays"]]
    cuts = _cuts(config)
    return {
        "fig02": [sc("hera", "airy", e, s, "nocut") for e in grid],
        "fig03": [sc(a, "airy", "fiducial", s, "nocut") for a in sizes],
        "fig04": [sc("hera", b, "none", s, "nocut") for b in ("gaussian", "airy")],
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
    }


def sweep_scenarios(config: Mapping[str, Any]) -> list[Scenario]:
    """Scenarios of the ``sweeps`` block: each entry's cartesian product, for every seed."""
    out: list[Scenario] = []
    for entry in config.get("sweeps", []) or []:
        for a, b, e, c, s in itertools.product(
            entry["arrays"], entry["beams"], entry["errors"], entry["cuts"], config["seeds"]
        ):
            out.append(Scenario(a, b, e, int(s), c))
    return out


def paper_scenarios(config: Mapping[str, Any]) -> list[Scenario]:
    """Every scenario of window.csv: the figures' needs for every seed, plus sweeps (sorted, unique)."""
    found: set[Scenario] = set()
    for seed in config["seeds"]:
        for group in figure_scenarios(config, seed=int(seed)).values():
            found.update(group)
    found.update(sweep_scenarios(config))
    return sorted(found)


def _check_scenarios(config: Mapping[str, Any], scenarios: Iterable[Scenario]) -> None:
    for sc in scenarios:
        if sc.array not in config["arrays"]:
            raise ConfigError(f"sweeps: array {sc.array!r} is not defined under 'arrays' ({sorted(config['arrays'])})")
        if sc.beam not in BEAMS:
            raise ConfigError(f"sweeps: beam {sc.beam!r} is not one of {BEAMS}")
        check_errors_name(sc.errors)
        parse_cut(sc.cut)


def check_config(config: Mapping[str, Any]) -> None:
    """Checks beyond the schema; raises :class:`ConfigError` naming the key.

    - ``frequency.stop`` above ``frequency.start``;
    - ``figure_seed`` one of ``seeds``;
    - every scenario of ``sweeps`` names a defined array and valid wildcards;
    - ``sky.path`` given when ``sky.source`` is ``file``.
    """
    f = config["frequency"]
    if not float(f["stop"]) > float(f["start"]):
        raise ConfigError(f"frequency.stop ({f['stop']}) must exceed frequency.start ({f['start']})")
    if int(config["figure_seed"]) not in [int(s) for s in config["seeds"]]:
        raise ConfigError(f"figure_seed {config['figure_seed']} is not one of seeds {list(config['seeds'])}")
    if config["sky"]["source"] == "file" and not config["sky"].get("path"):
        raise ConfigError("sky.path is required when sky.source is 'file'")
    for key in ("calibration", "tables"):
        for c in config[key]["cutoffs"]:
            format_cut(c)
    _check_scenarios(config, sweep_scenarios(config))


def check_cutoffs(config: Mapping[str, Any]) -> dict[str, float]:
    """Stop early if any configured cutoff is below an array's minimum calibratable one.

    The minimum (:func:`nonred.layout.minimum_cutoff`, in multiples of the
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
    from nonred.layout import build_layout, minimum_cutoff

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
        value = parse_cut(sc.cut)
        if value is not None:
            checks.append(("sweeps", sc.array, value))
    for key, name, value in checks:
        if value < minima[name] - 1e-9:
            sep = float(config["arrays"][name]["sep"])
            raise ConfigError(
                f"{key}: cutoff {value:g} is below the minimum calibratable cutoff of array {name!r}, "
                f"{minima[name]:.4f} x sep = {minima[name] * sep:.3f} m"
            )
    return minima

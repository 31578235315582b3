"""The configuration read once, at the edge, into typed objects.

:func:`read_settings` turns the config mapping (after the schema) into a
:class:`Settings`: the band, the beam model, the noise levels, the gain
structures, the smoothers, the delay filters, the time tracks and the
diffuse skies, each a frozen dataclass keyed by its name. Every entry is
checked as the jobs will use it, so that a value the schema accepts either
works or stops the run when the config is read, before any job, with a
:class:`nonred.names.ConfigError` naming the key:

- a smoother whose DPSS basis cannot be built on the band (scale past the
  Nyquist delay, or a cutoff that keeps no mode: :func:`nonred.calibrate.smoothing.dpss_basis`);
- a delay filter whose half-width (``horizon |b| / c + standoff``,
  :func:`nonred.analyse.delay_filter.filter_half_width`) for the longest
  baseline of any configured array reaches the band's Nyquist delay
  ``1 / (2 dnu)`` (it would then remove every delay of the spectrum);
- a poly-beam stretch or main-lobe sigma at or above ``1 / POLY_SIGMA_K``
  (the draws ``1 + sigma z`` are not truncated: :func:`nonred.instrument.polybeam.draw_poly_beams`);
- a diffuse sky whose arrays do not fit the memory the simulating rules
  declare (:data:`RULE_MEM_MB`, :func:`nonred.sky.diffuse.diffuse_memory_bytes`), or a
  ``file`` map that cannot be read, is not HEALPix, has UNSEEN or negative
  pixels, or a unit that cannot be converted;
- a track with a bad range or too many snapshots (:func:`nonred.study.tracks.snapshot_lsts`).

Rule params are the plain forms of these objects (:func:`as_params`;
Snakemake compares params by ``repr`` of built-in types only and ignores
anything else), rebuilt in a rule script with the class's ``from_params``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nonred.analyse.delay_filter import filter_half_width
from nonred.axes import TOKEN_PATTERN
from nonred.calibrate.smoothing import dpss_basis
from nonred.instrument.layout import build_layout
from nonred.names import DEFAULT_POLY_LEVELS, LEVELS, OUTLIER_KEY, ConfigError, check_error_sets, parse_errors
from nonred.sky.diffuse import DIFFUSE_KEYS, SYNCHROTRON_DEFAULTS, diffuse_memory_bytes, read_healpix_fits
from nonred.study.tracks import snapshot_fields, snapshot_lsts, snapshot_times_s

__all__ = [
    "RULE_MEM_MB",
    "POLY_SIGMA_K",
    "Band",
    "BeamModel",
    "GainModel",
    "PolyOutlier",
    "ArrayShape",
    "NoiseLevel",
    "GainStructure",
    "Smoother",
    "DelayFilter",
    "Track",
    "DiffuseSky",
    "Calibration",
    "PowerSpectrum",
    "WindowMetrics",
    "Settings",
    "read_settings",
    "as_params",
]

#: The memory (MB) each rule that holds a diffuse sky declares (its ``resources: mem_mb``; the .smk files read
#: it from here). A diffuse sky must fit the smallest of the simulating rules' (:meth:`DiffuseSky.check_memory`).
RULE_MEM_MB = {
    "diffuse_sky": 2000,
    "simulate": 2000,
    "study_rows": 3000,
}
#: The rules that hold a diffuse sky and a snapshot's arrays at once.
SIMULATING_RULES = ("simulate", "study_rows")
#: A poly beam's ``mainlobe`` and ``stretch`` sigmas must stay below ``1 / POLY_SIGMA_K``: the factors
#: ``1 + sigma z`` (z standard normal, not truncated) then stay positive unless ``z < -POLY_SIGMA_K``, which
#: has probability 1e-9 per draw (3e-7 over a 320-antenna core's three draws per antenna).
POLY_SIGMA_K = 6.0
#: The poly error types that are sigmas of a factor ``1 + sigma z`` (a beam stretch or scale).
POLY_FACTOR_TYPES = ("mainlobe", "stretch")


def as_params(obj: Any) -> Any:
    """The plain form of a settings object (nested dicts of built-ins), for rule params; None stays None."""
    if obj is None:
        return None
    return dataclasses.asdict(obj)


def _number(value: Any, key: str, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise ConfigError(f"{key} must be a finite number, got {value!r}")
    value = float(value)
    if positive and not value > 0:
        raise ConfigError(f"{key} must be positive, got {value:g}")
    if nonneg and value < 0:
        raise ConfigError(f"{key} must be non-negative, got {value:g}")
    return value


def _name(name: Any, key: str) -> str:

    if not isinstance(name, str) or name == "none" or re.fullmatch(TOKEN_PATTERN, name) is None:
        raise ConfigError(f"{key}: a name is lowercase letters and digits (starting with a letter), not 'none'")
    return name


class _Plain:
    """``from_params``: rebuild a settings object from :func:`as_params`'s form."""

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> Any:
        if params is None:
            return None
        return cls(**dict(params))


@dataclass(frozen=True)
class Band(_Plain):
    """The frequency grid: ``numpy.linspace(start, stop, n_chan)``, Hz (config ``frequency``)."""

    start: float
    stop: float
    n_chan: int

    @classmethod
    def from_config(cls, spec: Mapping[str, Any], *, key: str = "frequency") -> Band:
        """Read config ``frequency``; raises ConfigError for ``stop <= start`` or fewer than 2 channels."""
        start = _number(spec.get("start"), f"{key}.start", positive=True)
        stop = _number(spec.get("stop"), f"{key}.stop", positive=True)
        n_chan = spec.get("n_chan")
        if isinstance(n_chan, bool) or not isinstance(n_chan, int) or n_chan < 2:
            raise ConfigError(f"{key}.n_chan must be an integer of at least 2, got {n_chan!r}")
        if not stop > start:
            raise ConfigError(f"{key}.stop ({spec['stop']}) must exceed {key}.start ({spec['start']})")
        return cls(start, stop, n_chan)

    @property
    def freqs(self) -> np.ndarray:
        """Channel frequencies, Hz (band edges inclusive)."""
        return np.linspace(float(self.start), float(self.stop), int(self.n_chan))

    @property
    def channel_width_hz(self) -> float:
        """The channel spacing, Hz."""
        return (float(self.stop) - float(self.start)) / (int(self.n_chan) - 1)

    @property
    def nyquist_delay_s(self) -> float:
        """The largest delay the channels resolve, ``1 / (2 dnu)``, s."""
        return 1.0 / (2.0 * self.channel_width_hz)

    def check_grid(self, freqs: np.ndarray, *, what: str) -> None:
        """Raise ValueError naming ``what`` and config ``frequency`` if ``freqs`` is not this band's grid.

        The grids agree when they have the same number of channels and agree to 1e-9 of the spacing.
        """
        f = np.asarray(freqs, dtype=float)
        mine = self.freqs
        if f.shape != mine.shape or not np.allclose(f, mine, rtol=0.0, atol=1e-9 * self.channel_width_hz):
            got = f"{f.size} channels" + (f" {f[0]:.6g}..{f[-1]:.6g} Hz" if f.size else "")
            raise ValueError(
                f"{what} has {got}, but config frequency (start {self.start:.6g}, stop {self.stop:.6g}, "
                f"n_chan {self.n_chan}) gives {self.n_chan} channels {mine[0]:.6g}..{mine[-1]:.6g} Hz: "
                "it was made under another config; rerun it (or remove it)"
            )


@dataclass(frozen=True)
class BeamModel(_Plain):
    """Config ``beam``: the nominal beam and the beam file.

    The nominal Airy aperture (m), the reference frequency of beam-size errors (Hz), the baseline beam
    (``sqrt_power`` or ``voltage``) and the beam file of beam ``uvbeam`` (or None).
    """

    aperture: float
    ref_freq: float
    baseline: str = "sqrt_power"
    uvbeam_file: str | None = None

    def simulation(self) -> BeamModel:
        """What a simulation uses of it: the file is a rule input, not a param."""
        return dataclasses.replace(self, uvbeam_file=None)


@dataclass(frozen=True)
class GainModel(_Plain):
    """Config ``gains``: the smooth gains' amplitude and delay sigmas (``g = exp(gamma + 2 pi i tau nu)``)."""

    amp_sigma: float
    delay_sigma: float


@dataclass(frozen=True)
class PolyOutlier(_Plain):
    """Config ``poly_outlier``: the antenna an error set with ``outlier`` stretches, and its stretch."""

    antenna: int = 0
    stretch: float = 1.1


@dataclass(frozen=True)
class ArrayShape(_Plain):
    """A config ``arrays`` entry and what the config checks need of it: its longest baseline (m) and sizes."""

    name: str
    hex_num: int
    sep: float
    split: bool
    n_ant: int
    n_bl: int
    longest_bl_m: float


@dataclass(frozen=True)
class NoiseLevel(_Plain):
    """A thermal-noise level (config ``noise.levels``): its name, the SEFD (Jy) and its integration time (s)."""

    name: str
    sefd_jy: float
    integration_s: float


@dataclass(frozen=True)
class GainStructure(_Plain):
    """A config ``gain_structures`` entry: spectral structure on the true gains.

    A ripple (rms of ``r`` in ``g (1 + r)``), a cable reflection (delay, amplitude) and whether the
    calibration follows it channel by channel (``tracked``).
    """

    name: str
    ripple: float = 0.0
    reflection_delay_s: float = 0.0
    reflection_amplitude: float = 0.0
    tracked: bool = False

    @classmethod
    def from_config(cls, name: str, spec: Mapping[str, Any]) -> GainStructure:
        """Read an entry; raises ConfigError naming ``gain_structures.<name>.<key>`` for an unknown or bad value."""
        key = f"gain_structures.{name}"
        known = {"ripple", "reflection_delay_s", "reflection_amplitude", "tracked"}
        unknown = sorted(set(spec or {}) - known)
        if unknown:
            raise ConfigError(f"{key}.{unknown[0]} is not a gain structure key ({sorted(known)})")
        spec = spec or {}
        values = {k: _number(spec.get(k, 0.0), f"{key}.{k}", nonneg=True) for k in sorted(known - {"tracked"})}
        return cls(_name(name, key), tracked=bool(spec.get("tracked", False)), **values)


@dataclass(frozen=True)
class Smoother(_Plain):
    """A config ``smoothing`` entry: a smoother of the gain solutions.

    A DPSS fit over frequency (``freq_scale_mhz``, ``eigenval_cutoff``), a Gaussian running average over a
    track's snapshots (``time_fwhm_s``), or both.
    """

    name: str
    freq_scale_mhz: float | None = None
    eigenval_cutoff: float | None = None
    time_fwhm_s: float | None = None

    @classmethod
    def from_config(cls, name: str, spec: Mapping[str, Any] | None, band: Band) -> Smoother:
        """Read and check an entry on ``band``: the parts as the schema says, and a DPSS basis that exists.

        Raises
        ------
        ConfigError
            Naming ``smoothing.<name>``: neither part, one frequency key without the other, a non-positive
            FWHM, or a frequency part :func:`nonred.calibrate.smoothing.dpss_basis` refuses on the band (a
            scale whose delay half-width reaches the Nyquist delay, a cutoff that keeps no mode).
        """
        key = f"smoothing.{name}"
        spec = dict(spec or {})
        unknown = sorted(set(spec) - {"freq_scale_mhz", "eigenval_cutoff", "time_fwhm_s"})
        if unknown:
            raise ConfigError(
                f"{key}.{unknown[0]} is not a smoother key (freq_scale_mhz, eigenval_cutoff, time_fwhm_s)"
            )
        has = [k in spec for k in ("freq_scale_mhz", "eigenval_cutoff")]
        if any(has) and not all(has):
            raise ConfigError(f"{key}: freq_scale_mhz and eigenval_cutoff go together")
        scale = cutoff = fwhm = None
        if all(has):
            scale = _number(spec["freq_scale_mhz"], f"{key}.freq_scale_mhz", positive=True)
            cutoff = _number(spec["eigenval_cutoff"], f"{key}.eigenval_cutoff")
            if not 0 < cutoff < 1:
                raise ConfigError(f"{key}.eigenval_cutoff must lie in (0, 1), got {cutoff:g}")
            try:
                dpss_basis(band.freqs, freq_scale_mhz=scale, eigenval_cutoff=cutoff)
            except ValueError as err:
                raise ConfigError(f"{key} on the band of config frequency: {err}") from err
        if spec.get("time_fwhm_s") is not None:
            fwhm = _number(spec["time_fwhm_s"], f"{key}.time_fwhm_s", positive=True)
        if scale is None and fwhm is None:
            raise ConfigError(f"{key}: give freq_scale_mhz and eigenval_cutoff, time_fwhm_s, or both")
        return cls(_name(name, key), scale, cutoff, fwhm)

    @property
    def freq_part(self) -> dict[str, float] | None:
        """``{freq_scale_mhz, eigenval_cutoff}`` of the frequency fit, or None (a time-only smoother)."""
        if self.freq_scale_mhz is None:
            return None
        return {"freq_scale_mhz": float(self.freq_scale_mhz), "eigenval_cutoff": float(self.eigenval_cutoff)}


@dataclass(frozen=True)
class DelayFilter(_Plain):
    """A config ``filters`` entry: DAYENU removing ``|tau| < horizon |b| / c + standoff`` to ``tol``."""

    name: str
    horizon: float
    standoff_ns: float
    tol: float

    @classmethod
    def from_config(
        cls, name: str, spec: Mapping[str, Any], band: Band, arrays: Mapping[str, ArrayShape]
    ) -> DelayFilter:
        """Read and check an entry: its half-width on the longest baseline of every array below Nyquist.

        Raises
        ------
        ConfigError
            Naming ``filters.<name>`` (and the array and baseline) when ``horizon |b| / c + standoff`` of
            the longest baseline of some configured array reaches the Nyquist delay ``1 / (2 dnu)`` of the band:
            DAYENU would then remove every delay, and the whole window would look clean.
        """
        key = f"filters.{name}"
        spec = dict(spec or {})
        unknown = sorted(set(spec) - {"horizon", "standoff_ns", "tol"})
        if unknown:
            raise ConfigError(f"{key}.{unknown[0]} is not a filter key (horizon, standoff_ns, tol)")
        horizon = _number(spec.get("horizon"), f"{key}.horizon", nonneg=True)
        standoff = _number(spec.get("standoff_ns"), f"{key}.standoff_ns", nonneg=True)
        tol = _number(spec.get("tol"), f"{key}.tol")
        if not 0 < tol < 1:
            raise ConfigError(f"{key}.tol must lie in (0, 1), got {tol:g}")
        out = cls(_name(name, key), horizon, standoff, tol)
        for arr in arrays.values():
            out.check_array(arr, band)
        return out

    def check_array(self, array: ArrayShape, band: Band) -> None:
        """Raise ConfigError naming ``filters.<name>`` if the filter is too wide for ``array`` on ``band``.

        Too wide: the half-width on the array's longest baseline reaches the band's Nyquist delay ``1 / (2 dnu)``.
        """
        width = float(self.half_width_s(np.array([array.longest_bl_m]))[0])
        nyquist = band.nyquist_delay_s
        if width >= nyquist:
            raise ConfigError(
                f"filters.{self.name}: half-width horizon |b| / c + standoff_ns = {width * 1e9:.4g} ns on the "
                f"longest baseline of array {array.name!r} ({array.longest_bl_m:.1f} m) reaches the band's Nyquist "
                f"delay 1 / (2 dnu) = {nyquist * 1e9:.4g} ns (config frequency): the filter would remove every "
                f"delay; lower filters.{self.name}.standoff_ns or horizon"
            )

    def half_width_s(self, bl_length_m: np.ndarray) -> np.ndarray:
        """Half-width of the removed delays per baseline, s (:func:`nonred.analyse.delay_filter.filter_half_width`)."""
        return filter_half_width(bl_length_m, horizon=self.horizon, standoff_ns=self.standoff_ns)


@dataclass(frozen=True)
class Track(_Plain):
    """A config ``tracks`` entry: snapshots at zenith LST ``start_h, start_h + step_min, ...`` up to ``stop_h``."""

    name: str
    start_h: float
    stop_h: float
    step_min: float

    @classmethod
    def from_config(cls, name: str, spec: Mapping[str, Any]) -> Track:
        """Read and check an entry (:func:`nonred.study.tracks.snapshot_lsts`); raises ConfigError naming the key."""
        key = f"tracks.{name}"
        _name(name, key)
        snapshot_lsts(spec, where=key)
        return cls(name, float(spec["start_h"]), float(spec["stop_h"]), float(spec["step_min"]))

    @property
    def spec(self) -> dict[str, float]:
        """The entry as config gives it: ``start_h``, ``stop_h``, ``step_min``."""
        return {"start_h": self.start_h, "stop_h": self.stop_h, "step_min": self.step_min}

    @property
    def lsts(self) -> np.ndarray:
        """The snapshots' zenith LSTs, hours (:func:`nonred.study.tracks.snapshot_lsts`)."""
        return snapshot_lsts(self.spec, where=f"tracks.{self.name}")

    @property
    def fields(self) -> list[str]:
        """The snapshots' field names ``lst{H}h``."""
        return snapshot_fields(self.spec, where=f"tracks.{self.name}")

    @property
    def times_s(self) -> np.ndarray:
        """The snapshots' times from the first, s."""
        return snapshot_times_s(self.spec, where=f"tracks.{self.name}")


@dataclass(frozen=True)
class DiffuseSky(_Plain):
    """A config ``diffuse`` entry: the seeded ``synchrotron`` model at ``nside`` or a HEALPix ``file`` map.

    ``extra`` holds the synchrotron model's parameters given in the entry (``(key, value)`` pairs, overriding
    :data:`nonred.sky.diffuse.SYNCHROTRON_DEFAULTS`); ``nside`` of a file is read from the file.
    """

    name: str
    model: str
    nside: int
    seed: int | None = None
    lmax: int | None = None
    path: str | None = None
    frame: str | None = None
    unit: str | None = None
    freq_hz: Any = None
    beta: float | None = None
    extra: tuple[tuple[str, Any], ...] = field(default=())

    @property
    def spec(self) -> dict[str, Any]:
        """The entry as config gives it (for :func:`nonred.sky.diffuse.diffuse_sky`): the keys set, and ``extra``."""
        keys = ("seed", "lmax") if self.model == "synchrotron" else ("path", "frame", "unit", "freq_hz", "beta")
        out: dict[str, Any] = {"model": self.model}
        if self.model == "synchrotron":
            out["nside"] = self.nside
        for k in keys:
            v = getattr(self, k)
            if v is not None:
                out[k] = list(v) if isinstance(v, tuple) else v
        out.update(dict(self.extra))
        return out

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> DiffuseSky | None:
        """Rebuild from :func:`as_params`'s form (``extra`` and ``freq_hz`` back to tuples)."""
        if params is None:
            return None
        d = dict(params)
        d["extra"] = tuple(tuple(kv) for kv in d.get("extra", ()))
        if isinstance(d.get("freq_hz"), list):
            d["freq_hz"] = tuple(d["freq_hz"])
        return cls(**d)

    @classmethod
    def from_config(
        cls, name: str, spec: Mapping[str, Any], band: Band, arrays: Mapping[str, ArrayShape]
    ) -> DiffuseSky:
        """Read and check an entry: model, keys, the file (read as the rule will) and the memory it needs.

        Raises
        ------
        ConfigError
            Naming ``diffuse.<name>`` (and the key): an unknown model or key, a bad ``nside``, a ``file`` map
            that is missing, unreadable (truncated, not a HEALPix table), has UNSEEN (non-finite) or negative
            pixels or a unit that cannot be converted, or arrays that do not fit the simulating rules' memory.
        """
        key = f"diffuse.{name}"
        if name == "none" or not isinstance(name, str) or not name.isalnum() or not name[:1].isalpha():
            raise ConfigError(f"{key}: a diffuse sky name is lowercase letters and digits, not 'none'")
        spec = dict(spec or {})
        model = spec.get("model")
        if model not in DIFFUSE_KEYS:
            raise ConfigError(f"{key}.model must be one of {tuple(DIFFUSE_KEYS)}, got {model!r}")
        if model == "synchrotron":
            unknown = sorted(set(spec) - set(DIFFUSE_KEYS[model]) - set(SYNCHROTRON_DEFAULTS))
            if unknown:
                raise ConfigError(f"{key}.{unknown[0]} is not a synchrotron key")
            nside = spec.get("nside")
            if isinstance(nside, bool) or not isinstance(nside, int) or nside < 1 or nside & (nside - 1):
                raise ConfigError(f"{key}.nside must be a positive power of two, got {nside!r}")
            extra = tuple((k, spec[k]) for k in spec if k not in DIFFUSE_KEYS[model])
            sky = cls(name, model, nside, seed=spec.get("seed"), lmax=spec.get("lmax"), extra=extra)
        else:
            unknown = sorted(set(spec) - set(DIFFUSE_KEYS[model]))
            if unknown:
                raise ConfigError(f"{key}.{unknown[0]} is not a key of a file map {DIFFUSE_KEYS[model]}")
            if not spec.get("path"):
                raise ConfigError(f"{key}.path is required when {key}.model is 'file'")
            freq_hz = spec.get("freq_hz")
            freq_hz = tuple(float(f) for f in freq_hz) if isinstance(freq_hz, (list, tuple)) else freq_hz
            nside = _check_map_file(key, spec, band)
            sky = cls(
                name,
                model,
                nside,
                path=str(spec["path"]),
                frame=spec.get("frame"),
                unit=spec.get("unit"),
                freq_hz=freq_hz,
                beta=None if spec.get("beta") is None else float(spec["beta"]),
            )
        sky.check_memory(band, arrays, key=key)
        return sky

    def check_memory(self, band: Band, arrays: Mapping[str, ArrayShape], *, key: str) -> None:
        """Raise ConfigError naming ``key`` if the sky does not fit a simulating rule's declared memory.

        The estimate (:func:`nonred.sky.diffuse.diffuse_memory_bytes`) is of the sky and a snapshot of the
        configured array with the most baselines; the limit the smallest of :data:`RULE_MEM_MB` of the
        simulating rules.
        """
        if not arrays:
            return
        big = max(arrays.values(), key=lambda a: a.n_bl)
        need = diffuse_memory_bytes(self.nside, band.n_chan, n_ant=big.n_ant, n_bl=big.n_bl)
        limit_rule = min(SIMULATING_RULES, key=lambda r: RULE_MEM_MB[r])
        limit = RULE_MEM_MB[limit_rule] * 1e6
        if need > limit:
            raise ConfigError(
                f"{key}.nside {self.nside}: the diffuse sky's arrays and a snapshot of array {big.name!r} "
                f"({band.n_chan} channels, {big.n_bl} baselines) need about {need / 1e6:,.0f} MB, more than the "
                f"{RULE_MEM_MB[limit_rule]} MB rule {limit_rule} declares; take a smaller nside"
            )


def _check_map_file(key: str, spec: Mapping[str, Any], band: Band) -> int:
    """Read a ``file`` diffuse map as rule ``diffuse_sky`` will; its nside, or ConfigError naming ``key.path``."""
    path = Path(str(spec["path"]))
    where = f"{key}.path {str(path)!r}"
    if not path.is_file():
        raise ConfigError(f"{where}: no such file")
    map_freqs = band.freqs if spec.get("freq_hz") is None else np.atleast_1d(np.asarray(spec["freq_hz"], float))
    try:
        maps, _, nside = read_healpix_fits(path, freqs=map_freqs, frame=spec.get("frame"), unit=spec.get("unit"))
    except ImportError as err:
        raise ConfigError(f"{where}: reading a HEALPix map needs healpy ({err})") from err
    except Exception as err:  # astropy / healpy raise OSError, ValueError, TypeError, KeyError for bad files
        raise ConfigError(
            f"{where}: not a readable HEALPix map of non-negative pixels ({type(err).__name__}: {err})"
        ) from err
    del maps  # read to check it (UNSEEN and negative pixels are refused by read_healpix_fits); the rule reads it again
    return int(nside)


@dataclass(frozen=True)
class Calibration(_Plain):
    """Config ``calibration``'s lincal tolerances: convergence ``tol`` and ``max_iter``."""

    tol: float
    max_iter: int


@dataclass(frozen=True)
class PowerSpectrum(_Plain):
    """Config ``pspec``: the delay taper and the astropy cosmology."""

    taper: str
    cosmology: str


@dataclass(frozen=True)
class WindowMetrics(_Plain):
    """Config ``metrics``: the low-k corner of the window, h/Mpc."""

    lowk_kperp: float
    lowk_kpar: float


@dataclass(frozen=True)
class Settings:
    """The config's definitions as typed objects, keyed by name (:func:`read_settings`)."""

    band: Band
    beam: BeamModel
    gains: GainModel
    lat_deg: float
    arrays: Mapping[str, ArrayShape]
    noise: Mapping[str, NoiseLevel]
    gain_structures: Mapping[str, GainStructure]
    smoothers: Mapping[str, Smoother]
    filters: Mapping[str, DelayFilter]
    tracks: Mapping[str, Track]
    diffuse: Mapping[str, DiffuseSky]
    calibration: Calibration
    pspec: PowerSpectrum
    metrics: WindowMetrics
    levels: Mapping[str, Mapping[str, float]]
    poly_levels: Mapping[str, Mapping[str, Any]] | None
    error_sets: Mapping[str, Mapping[str, float]] | None
    poly_outlier: PolyOutlier

    def _get(self, table: Mapping[str, Any], section: str, name: str) -> Any:
        if name not in table:
            raise ConfigError(f"{section} {name!r} is not defined under config '{section}' ({sorted(table)})")
        return table[name]

    def noise_level(self, name: str) -> NoiseLevel | None:
        """The noise level ``name`` (None for ``none``)."""
        return None if name == "none" else self._get(self.noise, "noise.levels", name)

    def gain_structure(self, name: str) -> GainStructure | None:
        """The gain structure ``name`` (None for ``smooth``)."""
        return None if name == "smooth" else self._get(self.gain_structures, "gain_structures", name)

    def smoother(self, name: str) -> Smoother | None:
        """The smoother ``name`` (None for ``none``)."""
        return None if name == "none" else self._get(self.smoothers, "smoothing", name)

    def delay_filter(self, name: str, array: str | None = None) -> DelayFilter | None:
        """The delay filter ``name`` (None for ``none``), checked on ``array`` if given (``check_array``)."""
        if name == "none":
            return None
        filt = self._get(self.filters, "filters", name)
        if array is not None:
            filt.check_array(self._get(self.arrays, "arrays", array), self.band)
        return filt

    def track(self, name: str) -> Track | None:
        """The track ``name`` (None for ``none``)."""
        return None if name == "none" else self._get(self.tracks, "tracks", name)

    def diffuse_sky(self, name: str) -> DiffuseSky | None:
        """The diffuse sky ``name`` (None for ``none``)."""
        return None if name == "none" else self._get(self.diffuse, "diffuse", name)

    def sigmas(self, errors: str, beam: str) -> dict[str, Any]:
        """The error sigmas of an ``{errors}`` name for ``beam`` (:func:`nonred.names.parse_errors`).

        Raises
        ------
        ConfigError
            For a bad name, or a poly stretch or main-lobe sigma at or above ``1 / POLY_SIGMA_K``.
        """
        try:
            sigmas = parse_errors(
                errors, self.levels, sets=self.error_sets or None, beam=beam, poly_levels=self.poly_levels
            )
        except ValueError as err:
            raise ConfigError(str(err)) from err
        for typ in POLY_FACTOR_TYPES:
            if typ in sigmas:
                _check_factor_sigma(sigmas[typ], f"errors {errors!r} (beam {beam}): {typ}")
        return sigmas

    def outlier_for(self, sigmas: Mapping[str, Any]) -> PolyOutlier | None:
        """The outlier antenna when ``sigmas`` turn it on, else None."""
        return self.poly_outlier if float(sigmas.get(OUTLIER_KEY, 0.0) or 0.0) else None


def _check_factor_sigma(sigma: Any, key: str) -> None:
    limit = 1.0 / POLY_SIGMA_K
    if not isinstance(sigma, str) and float(sigma) >= limit:
        raise ConfigError(
            f"{key} sigma {float(sigma):g} is at least 1 / {POLY_SIGMA_K:g} = {limit:.4g}: the draws 1 + sigma z "
            f"(z standard normal, not truncated) could make a beam stretch or scale negative"
        )


def _arrays(config: Mapping[str, Any]) -> dict[str, ArrayShape]:

    shapes: dict[tuple[int, bool], Any] = {}
    out = {}
    for name, spec in (config.get("arrays") or {}).items():
        shape = (int(spec["hex_num"]), bool(spec.get("split", True)))
        if shape not in shapes:
            try:
                shapes[shape] = build_layout(shape[0], 1.0, split=shape[1])
            except ValueError as err:
                raise ConfigError(f"arrays.{name}: {err}") from err
        unit = shapes[shape]
        sep = _number(spec["sep"], f"arrays.{name}.sep", positive=True)
        longest = float(np.max(np.abs(unit.bl_length))) * sep if unit.bl_length.size else 0.0
        out[name] = ArrayShape(name, shape[0], sep, shape[1], int(unit.n_ant), int(unit.bl_length.size), longest)
    return out


def _poly_levels(config: Mapping[str, Any]) -> Mapping[str, Any]:
    levels = config.get("poly_errors") or None
    table = DEFAULT_POLY_LEVELS if levels is None else levels
    for typ in POLY_FACTOR_TYPES:
        for lv in LEVELS:
            value = (table.get(typ) or {}).get(lv)
            if value is not None:
                _check_factor_sigma(value, f"poly_errors.{typ}.{lv}")
    return levels


def _error_sets(config: Mapping[str, Any]) -> Mapping[str, Mapping[str, float]] | None:
    sets = config.get("error_sets") or None
    try:
        check_error_sets(sets)
    except ValueError as err:
        raise ConfigError(f"error_sets: {err}") from err
    for name, entry in (sets or {}).items():
        for typ in POLY_FACTOR_TYPES:
            if typ in (entry or {}):
                _check_factor_sigma(entry[typ], f"error_sets.{name}.{typ}")
    return sets


def _build(config: Mapping[str, Any]) -> Settings:
    band = Band.from_config(config["frequency"])
    b = config.get("beam") or {}
    beam = BeamModel(
        aperture=_number(b.get("aperture"), "beam.aperture", positive=True),
        ref_freq=_number(b.get("ref_freq"), "beam.ref_freq", positive=True),
        baseline=str(b.get("baseline", "sqrt_power")),
        uvbeam_file=None if not b.get("uvbeam_file") else str(b["uvbeam_file"]),
    )
    g = config.get("gains") or {}
    gains = GainModel(
        _number(g.get("amp_sigma"), "gains.amp_sigma", nonneg=True),
        _number(g.get("delay_sigma"), "gains.delay_sigma", nonneg=True),
    )
    arrays = _arrays(config)
    noise_cfg = config.get("noise") or {}
    noise = {}
    for name, t in (noise_cfg.get("levels") or {}).items():
        key = f"noise.levels.{name}"
        sefd = _number(noise_cfg.get("sefd_jy"), "noise.sefd_jy", positive=True)
        noise[name] = NoiseLevel(_name(name, key), sefd, _number(t, key, positive=True))
    o = config.get("poly_outlier") or {}
    stretch = _number(o.get("stretch", 1.1), "poly_outlier.stretch", positive=True)
    antenna = o.get("antenna", 0)
    if isinstance(antenna, bool) or not isinstance(antenna, int) or antenna < 0:
        raise ConfigError(f"poly_outlier.antenna must be a non-negative antenna index, got {antenna!r}")
    c = config.get("calibration") or {}
    p = config.get("pspec") or {}
    m = config.get("metrics") or {}
    return Settings(
        band=band,
        beam=beam,
        gains=gains,
        lat_deg=_number((config.get("sky") or {}).get("lat_deg"), "sky.lat_deg"),
        arrays=arrays,
        noise=noise,
        gain_structures={n: GainStructure.from_config(n, s) for n, s in (config.get("gain_structures") or {}).items()},
        smoothers={n: Smoother.from_config(n, s, band) for n, s in (config.get("smoothing") or {}).items()},
        filters={
            n: DelayFilter.from_config(n, s, band, _filter_arrays(config, n, arrays))
            for n, s in (config.get("filters") or {}).items()
        },
        tracks=_tracks(config),
        diffuse={n: DiffuseSky.from_config(n, s, band, arrays) for n, s in (config.get("diffuse") or {}).items()},
        calibration=Calibration(_number(c.get("tol"), "calibration.tol", positive=True), int(c.get("max_iter", 100))),
        pspec=PowerSpectrum(str(p.get("taper", "blackmanharris")), str(p.get("cosmology", "Planck18"))),
        metrics=WindowMetrics(
            _number(m.get("lowk_kperp"), "metrics.lowk_kperp", positive=True),
            _number(m.get("lowk_kpar"), "metrics.lowk_kpar", positive=True),
        ),
        levels=config["errors"],
        poly_levels=_poly_levels(config),
        error_sets=_error_sets(config),
        poly_outlier=PolyOutlier(int(antenna), stretch),
    )


def _named_in(block: Any, axis: str, name: str) -> bool:
    """Whether some list under key ``axis`` anywhere in ``block`` (nested dicts and lists) holds ``name``."""
    if isinstance(block, Mapping):
        return any(
            (k == axis and isinstance(v, list) and name in v) or _named_in(v, axis, name) for k, v in block.items()
        )
    if isinstance(block, list):
        return any(_named_in(v, axis, name) for v in block)
    return False


def _filter_arrays(config: Mapping[str, Any], name: str, arrays: Mapping[str, ArrayShape]) -> dict[str, ArrayShape]:
    """The arrays a filter is checked on when the config is read: those the config's scenarios filter with it.

    Those of the sweeps naming it and the study's array if a study slice names it; a filter no scenario names
    is checked on the array with the shortest longest baseline (if it is too wide there, it is too wide for every
    array). A job asking for the filter on another array (a target given on the command line) is checked when
    its params are formed (:meth:`Settings.delay_filter` with ``array``).
    """
    found = [a for entry in config.get("sweeps") or [] if name in (entry.get("filters") or []) for a in entry["arrays"]]
    study = config.get("study") or {}
    if _named_in(study, "filters", name):
        found.append(study.get("array", "hera"))
    used = {a: arrays[a] for a in dict.fromkeys(found) if a in arrays}
    if used or not arrays:
        return used
    smallest = min(arrays.values(), key=lambda a: a.longest_bl_m)
    return {smallest.name: smallest}


def _tracks(config: Mapping[str, Any]) -> dict[str, Track]:
    tracks = config.get("tracks") or {}
    if not isinstance(tracks, Mapping):
        raise ConfigError(f"tracks must be a mapping name -> {{start_h, stop_h, step_min}}, got {tracks!r}")
    return {n: Track.from_config(n, s) for n, s in tracks.items()}


_CACHE: dict[str, Settings] = {}


def read_settings(config: Mapping[str, Any]) -> Settings:
    """Read and check the config's definitions once (:class:`Settings`); raises ConfigError naming the key.

    The result is kept for the same config (by its JSON form), so that the Snakefile's check and the rules'
    params share one reading.
    """
    text = json.dumps(config, sort_keys=True, default=str)
    if text not in _CACHE:
        _CACHE[text] = _build(config)
    return _CACHE[text]

"""Per-antenna non-redundancy (Table 1 of Orosz et al. 2019) and instrumental gains.

Three kinds of antenna-to-antenna variation are drawn, each independent
per antenna and per axis (east ``x``, north ``y``), normal with mean 0:

``position``
    offsets ``dx, dy`` of the antenna from its nominal site, m (``dz = 0``);
``beamsize``
    the half-power width of the beam at ``ref_freq`` is changed by
    ``N(0, sigma)`` deg along each axis and turned back into aperture radii
    ``a_x, a_y`` (see :func:`nonred.beams.aperture_for_fwhm`);
``pointing``
    angular offsets of the beam centre by ``N(0, sigma)`` deg along each
    axis, stored as direction cosines ``l_pc = sin(offset_x)``,
    ``m_pc = sin(offset_y)``.

Reproducibility: each error type (and the gains) has its own random
stream, ``numpy.random.default_rng([seed, STREAM[name]])``, from which a
fixed-shape block of standard-normal deviates is drawn whatever the
sigma. The sigma only scales those deviates, so for one seed

* the antennas do not depend on the beam model, the cutoff or the
  frequency grid;
* ``position-fiducial`` is ``position-low`` scaled by 0.02 / 0.004;
* the ``fiducial`` scenario combines exactly the deviates of the three
  single-type fiducial scenarios;
* the gains are identical in every scenario;
* ``fiducialx{F}`` is the ``fiducial`` scenario with every deviate scaled
  by ``F`` (``fiducialx1`` *is* ``fiducial``, bit for bit).

The ``{errors}`` grammar (:func:`parse_errors`, :data:`ERRORS_PATTERN`):

``none``
    no errors;
``fiducial``
    all three types at their fiducial level;
``{type}-{level}``
    one type at a Table 1 level, the others 0;
``fiducialx{F}``
    all three types at ``F`` times their fiducial level;
``{type}-fiducialx{F}``
    one type at ``F`` times its fiducial level, the others 0;
``{name}``
    a named set of explicit sigmas from the config (``sets``), e.g.
    ``tight: {position: 0.01, pointing: 0.1}``; missing types are 0.

``F`` is a positive decimal written plainly and canonically, so that each
factor has one spelling (one file name): ``0.25``, ``0.5``, ``2``, ``10``,
``1.5``, but not ``0``, ``2.0``, ``02``, ``.5``, ``1e-1``. A set name is
lowercase letters and digits starting with a letter and may not be a name
of the built-in grammar, an error type or a level.

Gain structure (:func:`gain_ripple`, :func:`cable_reflection`,
:func:`add_gain_structure`) multiplies the smooth gains of
:func:`draw_gains` by per-antenna, per-channel factors, each from its own
stream, so the smooth gains themselves never change.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

__all__ = [
    "ERROR_TYPES",
    "LEVELS",
    "DEFAULT_LEVELS",
    "STREAM",
    "FACTOR_PATTERN",
    "SET_NAME_PATTERN",
    "ERRORS_PATTERN",
    "AntennaErrors",
    "check_error_sets",
    "errors_pattern",
    "parse_errors",
    "standard_deviates",
    "stream_rng",
    "draw_antennas",
    "draw_gains",
    "gain_ripple",
    "cable_reflection",
    "add_gain_structure",
]

#: Kinds of antenna-to-antenna variation.
ERROR_TYPES: tuple[str, ...] = ("position", "beamsize", "pointing")

#: Error levels of Table 1.
LEVELS: tuple[str, ...] = ("low", "fiducial", "high")

#: Table 1: standard deviation per antenna and per axis; position in m,
#: beam size in deg of FWHM at the reference frequency, pointing in deg.
DEFAULT_LEVELS: dict[str, dict[str, float]] = {
    "position": {"low": 0.004, "fiducial": 0.02, "high": 0.1},
    "beamsize": {"low": 0.02, "fiducial": 0.1, "high": 0.5},
    "pointing": {"low": 0.04, "fiducial": 0.2, "high": 1.0},
}

#: Fixed identifiers of the random streams (second entry of the seed
#: sequence). Every random quantity of a scenario has its own entry here,
#: including the thermal noise of :mod:`nonred.noise`, so that no two share
#: a stream.
STREAM: dict[str, int] = {
    "position": 1,
    "beamsize": 2,
    "pointing": 3,
    "gain": 4,
    "ripple": 5,
    "reflection": 6,
    "noise": 7,
}

#: A scale factor of the fiducial set: a positive decimal in canonical form
#: (no leading zeros, no trailing zeros after the point, no exponent).
FACTOR_PATTERN = r"(?:[1-9][0-9]*(?:\.[0-9]*[1-9])?|0\.[0-9]*[1-9])"

#: The name of a config error set: lowercase letters and digits, starting
#: with a letter (no ``-`` or ``_``, which separate parts of file names).
SET_NAME_PATTERN = r"[a-z][a-z0-9]*"

_TYPE_ALT = "|".join(ERROR_TYPES)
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


@dataclass(frozen=True)
class AntennaErrors:
    """The simulated state of every antenna.

    Attributes
    ----------
    dpos : ndarray, shape (n_ant, 3)
        Offsets from the nominal east-north-up positions, m (``dz = 0``).
    aperture_x, aperture_y : ndarray, shape (n_ant,)
        Aperture radii along east and north, m.
    pointing_l, pointing_m : ndarray, shape (n_ant,)
        Direction cosines of each beam's pointing centre.
    """

    dpos: np.ndarray
    aperture_x: np.ndarray
    aperture_y: np.ndarray
    pointing_l: np.ndarray
    pointing_m: np.ndarray

    def __post_init__(self) -> None:
        n = np.shape(self.dpos)[0] if np.ndim(self.dpos) == 2 else -1
        if np.shape(self.dpos) != (n, 3):
            raise ValueError(f"dpos must have shape (n_ant, 3), got {np.shape(self.dpos)}")
        for name in ("aperture_x", "aperture_y", "pointing_l", "pointing_m"):
            if np.shape(getattr(self, name)) != (n,):
                raise ValueError(f"{name} must have shape ({n},), got {np.shape(getattr(self, name))}")
        if np.any(~(self.aperture_x > 0)) or np.any(~(self.aperture_y > 0)):
            raise ValueError("aperture radii must be positive")

    @property
    def n_ant(self) -> int:
        """Number of antennas."""
        return int(self.dpos.shape[0])

    @classmethod
    def ideal(cls, n_ant: int, *, aperture: float = 6.0) -> AntennaErrors:
        """Identical, perfectly placed, zenith-pointed antennas."""
        return cls(
            dpos=np.zeros((n_ant, 3)),
            aperture_x=np.full(n_ant, float(aperture)),
            aperture_y=np.full(n_ant, float(aperture)),
            pointing_l=np.zeros(n_ant),
            pointing_m=np.zeros(n_ant),
        )


def _check_levels(levels: Mapping[str, Mapping[str, float]]) -> None:
    for t in ERROR_TYPES:
        if t not in levels:
            raise ValueError(f"error levels lack the type {t!r}; expected types {ERROR_TYPES}")
        for lv in LEVELS:
            if lv not in levels[t]:
                raise ValueError(f"error levels of {t!r} lack the level {lv!r}; expected levels {LEVELS}")
            if not float(levels[t][lv]) >= 0:
                raise ValueError(f"sigma of {t}-{lv} must be non-negative, got {levels[t][lv]!r}")


def _builtin(name: str) -> bool:
    return re.fullmatch(_BUILTIN_PATTERN, name) is not None


def check_error_sets(sets: Mapping[str, Mapping[str, float]] | None) -> dict[str, dict[str, float]]:
    """Validate named error sets and complete them with zeros.

    Parameters
    ----------
    sets : mapping or None
        ``{name: {type: sigma}}``; types from :data:`ERROR_TYPES` (position
        in m, beam size in deg of FWHM, pointing in deg), missing ones are
        0. ``None`` means no sets.

    Returns
    -------
    dict
        ``{name: {type: sigma}}`` with every type present, as floats.

    Raises
    ------
    ValueError
        If a name is not of the form :data:`SET_NAME_PATTERN`, clashes with
        the built-in grammar (or is an error type or a level), names an
        unknown type, or a sigma is negative or not finite.
    """
    if sets is None:
        return {}
    if not isinstance(sets, Mapping):
        raise ValueError(f"error sets must be a mapping name -> {{type: sigma}}, got {type(sets).__name__}")
    out: dict[str, dict[str, float]] = {}
    for name, sig in sets.items():
        if isinstance(name, str) and (_builtin(name) or name in ERROR_TYPES or name in LEVELS):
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
        unknown = sorted(set(sig) - set(ERROR_TYPES))
        if unknown:
            raise ValueError(f"error set {name!r} has unknown types {unknown}; expected some of {ERROR_TYPES}")
        full = {}
        for t in ERROR_TYPES:
            val = float(sig.get(t, 0.0))
            if not (np.isfinite(val) and val >= 0):
                raise ValueError(f"sigma of {t} in error set {name!r} must be finite and non-negative, got {val!r}")
            full[t] = val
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


def parse_errors(
    name: str,
    levels: Mapping[str, Mapping[str, float]] = DEFAULT_LEVELS,
    *,
    sets: Mapping[str, Mapping[str, float]] | None = None,
) -> dict[str, float]:
    """Standard deviation of each error type for an ``{errors}`` wildcard value.

    Parameters
    ----------
    name : str
        ``"none"`` (no errors), ``"fiducial"`` (all three types at their
        fiducial level), ``"{type}-{level}"`` (that type only), with type
        in :data:`ERROR_TYPES` and level in :data:`LEVELS`;
        ``"fiducialx{F}"`` (every type at ``F`` times its fiducial level),
        ``"{type}-fiducialx{F}"`` (that type only), with ``F`` matching
        :data:`FACTOR_PATTERN`; or the name of one of ``sets``.
    levels : mapping
        ``levels[type][level]`` = sigma (the config's ``errors`` section).
    sets : mapping or None, optional
        Named sets of explicit sigmas, ``{name: {type: sigma}}``; types left
        out are 0 (see :func:`check_error_sets`).

    Returns
    -------
    dict
        ``{type: sigma}`` for every type in :data:`ERROR_TYPES`.

    Raises
    ------
    ValueError
        If ``name`` is not one of the forms above, ``levels`` lacks a
        needed entry, or ``sets`` is invalid.

    Notes
    -----
    A scaled sigma is ``F * fiducial`` in floating point; as
    :func:`draw_antennas` only scales fixed deviates by it,
    ``fiducialx1`` gives exactly the ``fiducial`` antennas.
    """
    _check_levels(levels)
    named = check_error_sets(sets)
    sigmas = {t: 0.0 for t in ERROR_TYPES}
    if name == "none":
        return sigmas
    if name == "fiducial":
        return {t: float(levels[t]["fiducial"]) for t in ERROR_TYPES}
    if isinstance(name, str) and name in named:
        return dict(named[name])
    typ, sep, lev = str(name).partition("-")
    if sep and typ in ERROR_TYPES and lev in LEVELS:
        sigmas[typ] = float(levels[typ][lev])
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
        for t in ERROR_TYPES if scaled.group("type") is None else (scaled.group("type"),):
            sigmas[t] = factor * float(levels[t]["fiducial"])
        return sigmas
    allowed = ", ".join(f"{t}-{lv}" for t in ERROR_TYPES for lv in LEVELS)
    extra = f"; or a named set: {', '.join(sorted(named))}" if named else ""
    raise ValueError(
        f"unknown errors value {name!r}; expected 'none', 'fiducial' or one of: {allowed}; "
        f"or 'fiducialx{{F}}' / '{{type}}-fiducialx{{F}}' with F a positive decimal (e.g. 0.5, 2){extra}"
    )


def standard_deviates(seed: int, stream: str, shape: tuple[int, ...]) -> np.ndarray:
    """Standard-normal deviates of one named random stream.

    Parameters
    ----------
    seed : int
        Non-negative scenario seed.
    stream : str
        A key of :data:`STREAM`.
    shape : tuple of int

    Returns
    -------
    ndarray
        Drawn from ``numpy.random.default_rng([seed, STREAM[stream]])``.
    """
    return stream_rng(seed, stream).standard_normal(shape)


def stream_rng(seed: int, stream: str) -> np.random.Generator:
    """The generator of one named random stream, ``default_rng([seed, STREAM[stream]])``.

    Parameters
    ----------
    seed : int
        Non-negative scenario seed.
    stream : str
        A key of :data:`STREAM`.

    Returns
    -------
    numpy.random.Generator
    """
    if stream not in STREAM:
        raise ValueError(f"unknown random stream {stream!r}; expected one of {tuple(STREAM)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return np.random.default_rng([int(seed), STREAM[stream]])


def draw_antennas(
    n_ant: int,
    *,
    sigmas: Mapping[str, float],
    seed: int,
    nominal_aperture: float = 6.0,
    ref_freq: float = 150e6,
) -> AntennaErrors:
    """Draw position, beam-size and pointing errors for every antenna.

    Parameters
    ----------
    n_ant : int
        Number of antennas.
    sigmas : mapping
        ``{type: sigma}`` for each type of :data:`ERROR_TYPES` (as returned
        by :func:`parse_errors`): position in m, beam size in deg of FWHM
        at ``ref_freq``, pointing in deg.
    seed : int
        Scenario seed; each type uses its own stream (see module notes).
    nominal_aperture : float, optional
        Aperture radius of an ideal antenna, m (6 m: FWHM 9.83 deg at 150 MHz).
    ref_freq : float, optional
        Frequency at which the FWHM is perturbed, Hz.

    Returns
    -------
    AntennaErrors

    Notes
    -----
    The nominal width is the exact half-power width of the Airy pattern,
    ``FWHM_0 = 2 arcsin(x_h c / (2 pi nu a))`` with ``x_h = 1.6163``
    (:func:`nonred.beams.fwhm_deg`; 9.831 deg for 6 m at 150 MHz, against
    9.829 deg from the rounded ``1.03 c / (2 a nu)``). Along each axis
    ``FWHM = FWHM_0 + sigma z`` and ``a = x_h c / (2 pi nu sin(FWHM / 2))``;
    the Gaussian beam shares the half-power point, so the same radii serve
    both beam models.
    """
    if isinstance(n_ant, bool) or not isinstance(n_ant, (int, np.integer)) or n_ant < 1:
        raise ValueError(f"n_ant must be a positive integer, got {n_ant!r}")
    unknown = set(sigmas) - set(ERROR_TYPES)
    missing = set(ERROR_TYPES) - set(sigmas)
    if unknown or missing:
        raise ValueError(
            f"sigmas must have exactly the keys {ERROR_TYPES}; unknown {sorted(unknown)}, missing {sorted(missing)}"
        )
    for t in ERROR_TYPES:
        if not float(sigmas[t]) >= 0:
            raise ValueError(f"sigma of {t} must be non-negative, got {sigmas[t]!r}")
    if not nominal_aperture > 0:
        raise ValueError(f"nominal_aperture must be positive, got {nominal_aperture}")

    shape = (int(n_ant), 2)
    z_pos = standard_deviates(seed, "position", shape)
    z_beam = standard_deviates(seed, "beamsize", shape)
    z_point = standard_deviates(seed, "pointing", shape)

    dpos = np.zeros((int(n_ant), 3))
    dpos[:, :2] = float(sigmas["position"]) * z_pos

    from nonred.beams import fwhm_deg  # here: the beams (scipy.special, astropy) are not needed to parse a config

    fwhm0 = fwhm_deg("airy", ref_freq, aperture=nominal_aperture)
    fwhm = fwhm0 + float(sigmas["beamsize"]) * z_beam
    if np.any(fwhm <= 0):
        raise ValueError("a beam-size error made a FWHM non-positive; the beamsize sigma is too large")
    # nonred.beams.aperture_for_fwhm written as a ratio to the nominal width,
    # so that a zero error returns the nominal radius exactly.
    half0 = np.sin(np.radians(fwhm0) / 2.0)
    aperture = nominal_aperture * half0 / np.sin(np.radians(fwhm) / 2.0)

    offset = np.radians(float(sigmas["pointing"]) * z_point)
    return AntennaErrors(
        dpos=dpos,
        aperture_x=aperture[:, 0].copy(),
        aperture_y=aperture[:, 1].copy(),
        pointing_l=np.sin(offset[:, 0]),
        pointing_m=np.sin(offset[:, 1]),
    )


def draw_gains(
    freqs: np.ndarray,
    n_ant: int,
    *,
    seed: int,
    amp_sigma: float = 0.2,
    delay_sigma: float = 0.5e-9,
) -> np.ndarray:
    """Draw smooth instrumental gains ``g_i(nu) = exp(gamma_i + 2 pi i tau_i nu)``.

    Parameters
    ----------
    freqs : array_like, shape (n_freq,)
        Frequencies, Hz.
    n_ant : int
    seed : int
        Scenario seed; the gains use their own stream, so they are the same
        for every error scenario, beam and cutoff.
    amp_sigma : float, optional
        Standard deviation of the log-amplitude ``gamma``.
    delay_sigma : float, optional
        Standard deviation of the delay ``tau``, s.

    Returns
    -------
    ndarray, shape (n_freq, n_ant), complex128
    """
    freqs = np.asarray(freqs, dtype=float)
    if freqs.ndim != 1:
        raise ValueError(f"freqs must be one-dimensional, got shape {freqs.shape}")
    if isinstance(n_ant, bool) or not isinstance(n_ant, (int, np.integer)) or n_ant < 1:
        raise ValueError(f"n_ant must be a positive integer, got {n_ant!r}")
    if not (amp_sigma >= 0 and delay_sigma >= 0):
        raise ValueError("amp_sigma and delay_sigma must be non-negative")
    z = standard_deviates(seed, "gain", (2, int(n_ant)))
    gamma = amp_sigma * z[0]
    tau = delay_sigma * z[1]
    return np.exp(gamma[None, :] + 2j * np.pi * tau[None, :] * freqs[:, None]).astype(np.complex128)


def _check_freqs_nant(freqs: np.ndarray, n_ant: int) -> np.ndarray:
    freqs = np.asarray(freqs, dtype=float)
    if freqs.ndim != 1:
        raise ValueError(f"freqs must be one-dimensional, got shape {freqs.shape}")
    if isinstance(n_ant, bool) or not isinstance(n_ant, (int, np.integer)) or n_ant < 1:
        raise ValueError(f"n_ant must be a positive integer, got {n_ant!r}")
    return freqs


def gain_ripple(freqs: np.ndarray, n_ant: int, *, level: float, seed: int) -> np.ndarray:
    """Fractional white-noise ripple of the gains, the factor ``1 + r_i(nu)``.

    ``r_i(nu) = level (z1 + i z2) / sqrt(2)`` with ``z1, z2`` independent
    standard-normal deviates for every channel and antenna, from the stream
    ``"ripple"``. ``level`` is therefore the rms of the complex ``|r|``
    (``E|r|^2 = level^2``); each of the real and imaginary parts has rms
    ``level / sqrt(2)``, so the log-amplitude and the phase (rad) each
    scatter by about ``level / sqrt(2)`` for ``level << 1``.

    Parameters
    ----------
    freqs : array_like, shape (n_freq,)
        Frequencies, Hz (only their number matters: the ripple is white).
    n_ant : int
    level : float
        rms of ``|r|``, non-negative; 0 gives exactly 1.
    seed : int
        Scenario seed. The deviates are a fixed block scaled by ``level``,
        so the levels of one seed are scaled copies of each other.

    Returns
    -------
    ndarray, shape (n_freq, n_ant), complex128
    """
    freqs = _check_freqs_nant(freqs, n_ant)
    level = float(level)
    if not (np.isfinite(level) and level >= 0):
        raise ValueError(f"level must be finite and non-negative, got {level!r}")
    z = standard_deviates(seed, "ripple", (2, freqs.size, int(n_ant)))
    scale = level / np.sqrt(2.0)
    return (1.0 + scale * z[0]) + 1j * (scale * z[1])


def cable_reflection(freqs: np.ndarray, n_ant: int, *, delay_s: float, amplitude: float, seed: int) -> np.ndarray:
    """Gain factor of a cable reflection, ``1 + A exp(2 pi i nu tau + i phi_i)``.

    The reflected copy of the signal arrives ``tau`` later with amplitude
    ``A``; the phase ``phi_i`` of each antenna is uniform on ``[0, 2 pi)``,
    from the stream ``"reflection"``. In the delay transform of
    :mod:`nonred.pspec` (kernel ``exp(+2 pi i nu tau)``) the term
    ``exp(+2 pi i nu tau)`` of the gain appears at delay ``-tau``; in a
    visibility ``g_i conj(g_j) V`` the reflections of the two antennas put
    copies of ``V`` at ``-tau`` and ``+tau``.

    Parameters
    ----------
    freqs : array_like, shape (n_freq,)
        Frequencies, Hz.
    n_ant : int
    delay_s : float
        Delay of the reflection, s (e.g. about 1e-6 for a 150 m cable).
    amplitude : float
        ``A``, non-negative; 0 gives exactly 1.
    seed : int
        Scenario seed.

    Returns
    -------
    ndarray, shape (n_freq, n_ant), complex128
    """
    freqs = _check_freqs_nant(freqs, n_ant)
    amplitude = float(amplitude)
    delay_s = float(delay_s)
    if not (np.isfinite(amplitude) and amplitude >= 0):
        raise ValueError(f"amplitude must be finite and non-negative, got {amplitude!r}")
    if not np.isfinite(delay_s):
        raise ValueError(f"delay_s must be finite, got {delay_s!r}")
    phi = stream_rng(seed, "reflection").uniform(0.0, 2.0 * np.pi, int(n_ant))
    return 1.0 + amplitude * np.exp(1j * (2.0 * np.pi * delay_s * freqs[:, None] + phi[None, :]))


def add_gain_structure(
    gains: np.ndarray,
    freqs: np.ndarray,
    *,
    seed: int,
    ripple_level: float = 0.0,
    reflection_delay_s: float = 0.0,
    reflection_amplitude: float = 0.0,
) -> np.ndarray:
    """Multiply gains by a ripple (:func:`gain_ripple`) and a reflection (:func:`cable_reflection`).

    Parameters
    ----------
    gains : array_like, shape (n_freq, n_ant), complex
        Smooth gains, e.g. from :func:`draw_gains`.
    freqs : array_like, shape (n_freq,)
        Frequencies, Hz.
    seed : int
        Scenario seed (each structure uses its own stream).
    ripple_level : float, optional
        rms of ``|r|``; 0 (default) for no ripple.
    reflection_delay_s, reflection_amplitude : float, optional
        The reflection; amplitude 0 (default) for none.

    Returns
    -------
    ndarray, shape (n_freq, n_ant), complex128
        A new array; with no structure asked for, an exact copy of ``gains``.
    """
    out = np.array(gains, dtype=np.complex128)
    freqs = np.asarray(freqs, dtype=float)
    if out.ndim != 2 or freqs.shape != (out.shape[0],):
        raise ValueError(
            f"gains must have shape (n_freq, n_ant) with n_freq = freqs.size; got {out.shape}, {freqs.shape}"
        )
    n_ant = out.shape[1]
    if ripple_level != 0:
        out *= gain_ripple(freqs, n_ant, level=ripple_level, seed=seed)
    if reflection_amplitude != 0:
        out *= cable_reflection(freqs, n_ant, delay_s=reflection_delay_s, amplitude=reflection_amplitude, seed=seed)
    return out

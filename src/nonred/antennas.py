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
* the gains are identical in every scenario.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from nonred.beams import fwhm_deg

__all__ = [
    "ERROR_TYPES",
    "LEVELS",
    "DEFAULT_LEVELS",
    "STREAM",
    "AntennaErrors",
    "parse_errors",
    "standard_deviates",
    "draw_antennas",
    "draw_gains",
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

#: Fixed identifiers of the random streams (second entry of the seed sequence).
STREAM: dict[str, int] = {"position": 1, "beamsize": 2, "pointing": 3, "gain": 4}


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


def parse_errors(name: str, levels: Mapping[str, Mapping[str, float]] = DEFAULT_LEVELS) -> dict[str, float]:
    """Standard deviation of each error type for an ``{errors}`` wildcard value.

    Parameters
    ----------
    name : str
        ``"none"`` (no errors), ``"fiducial"`` (all three types at their
        fiducial level) or ``"{type}-{level}"`` (that type only), with type
        in :data:`ERROR_TYPES` and level in :data:`LEVELS`.
    levels : mapping
        ``levels[type][level]`` = sigma (the config's ``errors`` section).

    Returns
    -------
    dict
        ``{type: sigma}`` for every type in :data:`ERROR_TYPES`.

    Raises
    ------
    ValueError
        If ``name`` is not one of the forms above, or ``levels`` lacks a
        needed entry.
    """
    _check_levels(levels)
    sigmas = {t: 0.0 for t in ERROR_TYPES}
    if name == "none":
        return sigmas
    if name == "fiducial":
        return {t: float(levels[t]["fiducial"]) for t in ERROR_TYPES}
    typ, sep, lev = str(name).partition("-")
    if sep and typ in ERROR_TYPES and lev in LEVELS:
        sigmas[typ] = float(levels[typ][lev])
        return sigmas
    allowed = ", ".join(f"{t}-{lv}" for t in ERROR_TYPES for lv in LEVELS)
    raise ValueError(f"unknown errors value {name!r}; expected 'none', 'fiducial' or one of: {allowed}")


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
    if stream not in STREAM:
        raise ValueError(f"unknown random stream {stream!r}; expected one of {tuple(STREAM)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng([int(seed), STREAM[stream]])
    return rng.standard_normal(shape)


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
            f"sigmas must have exactly the keys {ERROR_TYPES}; "
            f"unknown {sorted(unknown)}, missing {sorted(missing)}"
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

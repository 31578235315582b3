"""Per-antenna non-redundancy (Table 1 of Orosz et al. 2019) and instrumental gains.

Three kinds of antenna-to-antenna variation are drawn, each independent
per antenna and per axis (east ``x``, north ``y``), normal with mean 0:

``position``
    offsets ``dx, dy`` of the antenna from its nominal site, m (``dz = 0``);
``beamsize``
    the half-power width of the beam at ``ref_freq`` is changed by
    ``N(0, sigma)`` deg along each axis and turned back into aperture radii
    ``a_x, a_y`` (see :func:`nonred.instrument.beams.aperture_for_fwhm`);
``pointing``
    angular offsets of the beam centre by ``N(0, sigma)`` deg along each
    axis, stored as direction cosines ``l_pc = sin(offset_x)``,
    ``m_pc = sin(offset_y)``.

Reproducibility: each error type (and the gains) has its own random
stream, ``numpy.random.default_rng([seed, STREAM[name]])`` (:mod:`nonred.streams`), from which a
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

The ``{errors}`` names that choose the sigmas (``none``, ``fiducial``,
``{type}-{level}``, ``fiducialx{F}``, ``{type}-fiducialx{F}``, named sets)
are read by :func:`nonred.names.parse_errors`; the random streams are
those of :mod:`nonred.streams`. Both are re-exported here for old imports.

Gain structure (:func:`gain_ripple`, :func:`cable_reflection`,
:func:`add_gain_structure`) multiplies the smooth gains of
:func:`draw_gains` by per-antenna, per-channel factors, each from its own
stream, so the smooth gains themselves never change.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from nonred.instrument.beams import fwhm_deg
from nonred.instrument.polybeam import draw_poly_perturbations
from nonred.names import (
    ERROR_TYPES,
    beam_error_types,
)
from nonred.streams import standard_deviates, stream_rng

__all__ = [
    "AntennaErrors",
    "draw_antennas",
    "draw_scenario_antennas",
    "draw_gains",
    "gain_ripple",
    "cable_reflection",
    "add_gain_structure",
]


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
    (:func:`nonred.instrument.beams.fwhm_deg`; 9.831 deg for 6 m at 150 MHz, against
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

    fwhm0 = fwhm_deg("airy", ref_freq, aperture=nominal_aperture)
    fwhm = fwhm0 + float(sigmas["beamsize"]) * z_beam
    if np.any(fwhm <= 0):
        raise ValueError("a beam-size error made a FWHM non-positive; the beamsize sigma is too large")
    # nonred.instrument.beams.aperture_for_fwhm written as a ratio to the nominal width,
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


def draw_scenario_antennas(
    n_ant: int,
    *,
    sigmas: Mapping[str, float | str],
    beam: str,
    seed: int,
    nominal_aperture: float = 6.0,
    ref_freq: float = 150e6,
    outlier_antenna: int = 0,
    outlier_stretch: float = 1.1,
):
    """The antennas of a scenario for any beam: :func:`draw_antennas`, and the per-antenna beam perturbations.

    Parameters
    ----------
    n_ant : int
        Number of antennas.
    sigmas : mapping
        :func:`nonred.names.parse_errors` of the scenario's ``{errors}`` with
        the same ``beam``: Table 1's types for ``airy`` / ``gaussian``;
        ``position``, ``mainlobe``, ``stretch``, ``rotation``, ``sidelobe``
        and ``outlier`` (0 or 1) for ``poly``; ``position``, ``stretch``,
        ``rotation`` and ``outlier`` for ``uvbeam``.
    beam : {"airy", "gaussian", "poly", "uvbeam"}
    seed : int
        Scenario seed. Positions come from the ``position`` stream as for
        the Airy beam (so one seed moves the antennas alike for every beam);
        the poly perturbations from the ``polybeam`` stream
        (:func:`nonred.instrument.polybeam.draw_poly_perturbations`, fixed draw order),
        and so do the stretches and rotations of ``uvbeam``: with the same
        seed and levels they are exactly the poly beam's.
    nominal_aperture, ref_freq : float, optional
        As in :func:`draw_antennas` (the poly and uvbeam beams ignore them).
    outlier_antenna : int, optional
        Antenna made the outlier when ``sigmas["outlier"]`` is 1 (config ``poly_outlier``).
    outlier_stretch : float, optional
        Its stretch along both axes.

    Returns
    -------
    antennas : AntennaErrors
        Positions (and, for the Airy-like beams, apertures and pointings;
        nominal for ``poly`` and ``uvbeam``).
    poly : nonred.instrument.polybeam.PolyBeams or None
        The per-antenna perturbations (``beam="poly"``; for ``"uvbeam"`` with
        the main-lobe and sidelobe terms neutral: read its ``xstretch``,
        ``ystretch`` and ``rotation_deg``), else None.

    Raises
    ------
    ValueError
        If ``sigmas`` does not have the types of ``beam``, or the outlier antenna is not in the array.
    """
    if beam not in ("poly", "uvbeam"):
        return draw_antennas(
            n_ant, sigmas=sigmas, seed=seed, nominal_aperture=nominal_aperture, ref_freq=ref_freq
        ), None
    expected = set(beam_error_types(beam))
    if not expected <= set(sigmas) or set(sigmas) - expected - {"outlier"}:
        raise ValueError(
            f"sigmas of beam {beam} must have the types {sorted(expected)} (and outlier), got {sorted(sigmas)}"
        )
    flat = {"position": float(sigmas["position"]), "beamsize": 0.0, "pointing": 0.0}
    antennas = draw_antennas(n_ant, sigmas=flat, seed=seed, nominal_aperture=nominal_aperture, ref_freq=ref_freq)
    outlier = int(outlier_antenna) if float(sigmas.get("outlier", 0.0)) else None
    if outlier is not None and not 0 <= outlier < n_ant:
        raise ValueError(f"poly_outlier.antenna {outlier} is not an antenna of this array (0 to {n_ant - 1})")
    rotation = sigmas["rotation"]
    poly = draw_poly_perturbations(
        int(n_ant),
        mainlobe=float(sigmas.get("mainlobe", 0.0)),
        stretch=float(sigmas["stretch"]),
        rotation=rotation if isinstance(rotation, str) else float(rotation),
        sidelobe=float(sigmas.get("sidelobe", 0.0)),
        outlier=outlier,
        outlier_stretch=float(outlier_stretch),
        rng=stream_rng(seed, "polybeam"),
    )
    return antennas, poly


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
    :mod:`nonred.analyse.pspec` (kernel ``exp(+2 pi i nu tau)``) the term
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

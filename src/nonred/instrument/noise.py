"""Thermal noise of the visibilities (radiometer equation).

Convention
----------
The noise of one complex visibility is ``n = N (a + i b)`` with ``a, b``
independent standard-normal deviates, so ``N`` is the rms of *each* of the
real and imaginary parts and ``E|n|^2 = 2 N^2``. This is the "noise N" of
the noise convention of :mod:`nonred.calibrate.redcal` (``ln|V|`` then has variance
``(N/S)^2``) and the ``noise_std`` attribute of the vis files (docs/design.md).
For one baseline of two identical antennas, one polarisation, channel width
``dnu`` and integration ``t``, the radiometer equation gives

    ``N = SEFD / sqrt(2 dnu t)``,

with ``SEFD = 2 k_B T_sys / A_eff`` the system-equivalent flux density of
one antenna.

HERA-like defaults
------------------
:data:`HERA_DEFAULT` (from :func:`hera_noise_budget`) is an order-of-
magnitude budget for a HERA antenna at 150 MHz, assumed here, not taken
from the paper (which has no noise):

* ``T_sky = 180 K (nu / 180 MHz)^-2.6``, the power-law sky temperature of
  a synchrotron-dominated sky away from the Galactic plane that the
  PAPER/HERA sensitivity forecasts use (Parsons et al. 2012 style):
  289.2 K at 150 MHz;
* ``T_rcv = 100 K`` receiver temperature, so ``T_sys = 389.2 K``;
* a 14 m dish with aperture efficiency 0.6:
  ``A_eff = 0.6 pi (7 m)^2 = 92.4 m^2``;
* ``SEFD = 2 k_B T_sys / A_eff = 11 635 Jy``;
* integration: HERA's 10.7 s correlator integrations, one per LST bin of
  10.7 s, accumulated over 100 nights of a season: ``t = 1070 s``.

With the config's 202 kHz channels (20 MHz in 100 channels) this gives
``N = 0.56 Jy``.

Random numbers: :func:`noise_rng` draws from the stream ``"noise"`` of
:data:`nonred.streams.STREAM`, distinct from the antenna-error, gain,
ripple and reflection streams, so adding noise changes nothing else.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import astropy.constants as const
import astropy.units as u
import numpy as np

from nonred.streams import stream_rng

__all__ = [
    "HERA_T_RCV_K",
    "HERA_DISH_DIAMETER_M",
    "HERA_APERTURE_EFFICIENCY",
    "HERA_T_INT_S",
    "HERA_N_NIGHTS",
    "HERA_REF_FREQ_HZ",
    "NoiseBudget",
    "sky_temperature",
    "sefd_jy",
    "hera_noise_budget",
    "HERA_DEFAULT",
    "noise_std",
    "noise_rng",
    "add_noise",
]

#: Receiver temperature, K (assumed).
HERA_T_RCV_K = 100.0
#: HERA dish diameter, m.
HERA_DISH_DIAMETER_M = 14.0
#: Aperture efficiency ``A_eff / (pi D^2 / 4)`` (assumed).
HERA_APERTURE_EFFICIENCY = 0.6
#: Duration of one HERA correlator integration (and of one LST bin), s.
HERA_T_INT_S = 10.7
#: Nights of a season accumulated into one LST bin (assumed).
HERA_N_NIGHTS = 100
#: Frequency at which the default budget is evaluated (the band centre), Hz.
HERA_REF_FREQ_HZ = 150.0e6


@dataclass(frozen=True)
class NoiseBudget:
    """The numbers of a radiometer-equation noise estimate.

    Attributes
    ----------
    freq_hz : float
        Frequency of the estimate, Hz.
    t_sky_k, t_rcv_k, t_sys_k : float
        Sky, receiver and system temperatures, K.
    dish_diameter_m, aperture_efficiency, a_eff_m2 : float
        Dish, efficiency and effective area (m^2).
    sefd_jy : float
        System-equivalent flux density, Jy.
    t_int_s : float
        One integration (= LST bin width), s.
    n_nights : int
        Nights accumulated per LST bin.
    integration_s : float
        Total integration ``t_int_s * n_nights``, s.
    """

    freq_hz: float
    t_sky_k: float
    t_rcv_k: float
    t_sys_k: float
    dish_diameter_m: float
    aperture_efficiency: float
    a_eff_m2: float
    sefd_jy: float
    t_int_s: float
    n_nights: int
    integration_s: float

    def as_dict(self) -> dict[str, float]:
        """The budget as a plain dict (e.g. for dataset attributes)."""
        return asdict(self)


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and positive, got {value!r}")
    return value


def sky_temperature(freq_hz: float) -> float:
    """Sky brightness temperature ``180 K (nu / 180 MHz)^-2.6``, K.

    Parameters
    ----------
    freq_hz : float
        Frequency, Hz.
    """
    freq_hz = _positive("freq_hz", freq_hz)
    return float(180.0 * (freq_hz / 180.0e6) ** -2.6)


def sefd_jy(*, t_sys_k: float, a_eff_m2: float) -> float:
    """System-equivalent flux density ``2 k_B T_sys / A_eff``, Jy.

    Parameters
    ----------
    t_sys_k : float
        System temperature, K.
    a_eff_m2 : float
        Effective collecting area of one antenna, m^2.
    """
    t_sys = _positive("t_sys_k", t_sys_k) * u.K
    a_eff = _positive("a_eff_m2", a_eff_m2) * u.m**2
    return float((2 * const.k_B * t_sys / a_eff).to_value(u.Jy))


def hera_noise_budget(
    freq_hz: float = HERA_REF_FREQ_HZ,
    *,
    t_rcv_k: float = HERA_T_RCV_K,
    dish_diameter_m: float = HERA_DISH_DIAMETER_M,
    aperture_efficiency: float = HERA_APERTURE_EFFICIENCY,
    t_int_s: float = HERA_T_INT_S,
    n_nights: int = HERA_N_NIGHTS,
) -> NoiseBudget:
    """A HERA-like SEFD and integration time (see the module notes).

    Parameters
    ----------
    freq_hz : float, optional
        Frequency at which ``T_sky`` is evaluated, Hz.
    t_rcv_k : float, optional
        Receiver temperature, K.
    dish_diameter_m, aperture_efficiency : float, optional
        ``A_eff = aperture_efficiency * pi * dish_diameter_m^2 / 4``.
    t_int_s : float, optional
        One integration (LST bin width), s.
    n_nights : int, optional
        Nights accumulated per LST bin.

    Returns
    -------
    NoiseBudget
    """
    t_sky = sky_temperature(freq_hz)
    t_rcv = float(t_rcv_k)
    if not (np.isfinite(t_rcv) and t_rcv >= 0):
        raise ValueError(f"t_rcv_k must be finite and non-negative, got {t_rcv_k!r}")
    eff = _positive("aperture_efficiency", aperture_efficiency)
    if eff > 1:
        raise ValueError(f"aperture_efficiency must not exceed 1, got {eff!r}")
    diameter = _positive("dish_diameter_m", dish_diameter_m)
    if isinstance(n_nights, bool) or not isinstance(n_nights, (int, np.integer)) or n_nights < 1:
        raise ValueError(f"n_nights must be a positive integer, got {n_nights!r}")
    t_int = _positive("t_int_s", t_int_s)
    a_eff = eff * np.pi * (diameter / 2.0) ** 2
    t_sys = t_sky + t_rcv
    return NoiseBudget(
        freq_hz=float(freq_hz),
        t_sky_k=t_sky,
        t_rcv_k=t_rcv,
        t_sys_k=t_sys,
        dish_diameter_m=diameter,
        aperture_efficiency=eff,
        a_eff_m2=float(a_eff),
        sefd_jy=sefd_jy(t_sys_k=t_sys, a_eff_m2=a_eff),
        t_int_s=t_int,
        n_nights=int(n_nights),
        integration_s=t_int * int(n_nights),
    )


#: The default HERA-like budget at 150 MHz (SEFD 11 635 Jy, 1070 s).
HERA_DEFAULT: NoiseBudget = hera_noise_budget()


def noise_std(*, sefd_jy: float, channel_width_hz: float, integration_s: float) -> float:
    """Radiometer noise of one visibility, ``SEFD / sqrt(2 dnu t)``, Jy.

    Parameters
    ----------
    sefd_jy : float
        System-equivalent flux density of each antenna, Jy (non-negative;
        0 gives no noise).
    channel_width_hz : float
        Channel width ``dnu``, Hz.
    integration_s : float
        Integration time ``t``, s.

    Returns
    -------
    float
        ``N``, the standard deviation of *each* of the real and imaginary
        parts of the noise (the convention of :mod:`nonred.calibrate.redcal`), Jy.
    """
    sefd = float(sefd_jy)
    if not (np.isfinite(sefd) and sefd >= 0):
        raise ValueError(f"sefd_jy must be finite and non-negative, got {sefd_jy!r}")
    dnu = _positive("channel_width_hz", channel_width_hz)
    t = _positive("integration_s", integration_s)
    return float(sefd / np.sqrt(2.0 * dnu * t))


def noise_rng(seed: int) -> np.random.Generator:
    """Generator of the thermal noise of a scenario: ``default_rng([seed, STREAM["noise"]])``.

    Parameters
    ----------
    seed : int
        Non-negative scenario seed.
    """
    return stream_rng(seed, "noise")


def add_noise(vis: np.ndarray, *, std: float | np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Return a noisy copy ``vis + std (a + i b)``, ``a, b`` independent standard normals.

    Parameters
    ----------
    vis : array_like, complex
        Noise-free visibilities, Jy (any shape).
    std : float or array_like
        ``N``, the rms of each of the real and imaginary parts, Jy;
        non-negative, a scalar or broadcastable to ``vis`` (e.g. shape
        ``(n_freq, 1)`` for a noise level per channel).
    rng : numpy.random.Generator
        Source of the deviates: ``2 * vis.size`` standard normals are drawn,
        the real parts first (in C order), then the imaginary parts.

    Returns
    -------
    ndarray, complex128, shape of ``vis``
        A new array; ``vis`` itself is not changed.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    vis = np.asarray(vis)
    std = np.asarray(std, dtype=float)
    if not (np.all(np.isfinite(std)) and np.all(std >= 0)):
        raise ValueError("std must be finite and non-negative")
    try:
        np.broadcast_shapes(std.shape, vis.shape)
    except ValueError:
        raise ValueError(f"std of shape {std.shape} does not broadcast to vis of shape {vis.shape}") from None
    if np.broadcast_shapes(std.shape, vis.shape) != vis.shape:
        raise ValueError(f"std of shape {std.shape} would enlarge vis of shape {vis.shape}")
    z = rng.standard_normal((2,) + vis.shape)
    out = vis.astype(np.complex128)  # a copy
    out += std * (z[0] + 1j * z[1])
    return out

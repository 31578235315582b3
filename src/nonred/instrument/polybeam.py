"""HERA-like voltage beams: the Chebyshev fit of Fagnoni et al. 2019 and its per-antenna perturbations.

The fitted beam (hera_sim's ``PolyBeam.like_fagnoni19``; HERA Memo 81) is the
E-field amplitude, normalised at zenith,

.. math::

    A(\\theta, \\nu) = T(x) / T(-1), \\qquad x = 2 \\sin(\\theta / s) - 1,
    \\qquad s = (\\nu / 100\\,\\mathrm{MHz})^{-0.6975},

with ``T`` the Chebyshev series :data:`FAGNONI19_COEFFS` and ``theta`` the
zenith angle (rad). ``A`` depends on ``theta / s`` only, so every angular
width scales exactly as ``s``.

The perturbations follow hera_sim 4.x ``PerturbedPolyBeam`` (Choudhuri, Bull
& Garsden 2021) term by term, so its parameters mean the same here:

1. Stretch and rotation (only for an antenna whose ``xstretch`` or
   ``ystretch`` differs from 1): with ``X = theta cos(az)``,
   ``Y = theta sin(az)`` and ``a`` the rotation,
   ``X_s = (X cos a - Y sin a) / xstretch``,
   ``Y_s = (X sin a + Y cos a) / ystretch`` and the beam is evaluated at
   ``theta_s = min(hypot(X_s, Y_s), pi / 2)``. The ``xstretch`` axis lies
   at azimuth ``-a`` (a positive rotation turns it from east towards south).
2. Step ``w = [1 + tanh((theta_s - theta_ml) / dtheta)] / 2`` between main
   lobe and sidelobes (``theta_ml`` = ``mainlobe_width``, ``dtheta`` =
   ``transition_width``).
3. Sidelobes: ``A <- A [1 + w * perturb_scale * p(theta_s)]`` with
   ``p = scale * sum_n c_n sin(4 n theta_s) + zeropoint`` (``n`` from 0,
   so ``c_0`` has no effect). ``scale`` and ``zeropoint`` are fixed per
   antenna on hera_sim's grid of 1000 angles in ``[0, pi/2]``; note that
   hera_sim's formula maps that grid's range to ``[-0.5, 1.5]`` (its
   comment says ``[-0.5, 0.5]``); we follow the code.
4. Main lobe: ``A <- A + (1 - w) [G(theta_s; sigma mainlobe_scale) - G(theta_s; sigma)]``,
   ``G`` a unit-peak Gaussian, ``sigma = mainlobe_width / 2``; this term does
   not scale with frequency.

Azimuth is measured from east through north, ``az = atan2(m, l)``, with
``l`` (east) and ``m`` (north) the direction cosines, as pyuvdata's az-za
beams; ``theta = atan2(hypot(l, m), n)``.

Evaluation: ``T`` as a function of ``u = theta_s / s`` on ``[0, pi]`` is
tabulated as a piecewise cubic Hermite interpolant (exact values and
derivatives at :data:`TABLE_CELLS` + 1 nodes); its largest error is below
1e-10 (checked in the tests against ``numpy.polynomial.chebyshev.chebval``).
``u <= pi`` holds for every direction above the horizon when ``s >= 1/2``,
i.e. up to :data:`MAX_FREQ_HZ` (about 270 MHz); higher frequencies are
refused.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, cached_property
from typing import Any

import numpy as np
import scipy.optimize
import scipy.special
from numpy.polynomial import chebyshev

__all__ = [
    "FAGNONI19_COEFFS",
    "SPECTRAL_INDEX",
    "REF_FREQ_HZ",
    "MAX_FREQ_HZ",
    "TABLE_CELLS",
    "MAINLOBE_WIDTH_RAD",
    "TRANSITION_WIDTH_RAD",
    "N_PERTURB_COEFFS",
    "OUTLIER_STRETCH",
    "PERTURBATION_LEVELS",
    "width_scale",
    "direction_angles",
    "poly_voltage",
    "poly_fwhm_deg",
    "poly_omega_p",
    "poly_omega_pp",
    "PolyBeams",
    "draw_poly_perturbations",
]

#: Chebyshev coefficients of the fitted HERA beam (hera_sim ``PolyBeam.like_fagnoni19``).
FAGNONI19_COEFFS: np.ndarray = np.array(
    [
        0.29778665,
        -0.44821433,
        0.27338272,
        -0.10030698,
        -0.01195859,
        0.06063853,
        -0.04593295,
        0.0107879,
        0.01390283,
        -0.01881641,
        -0.00177106,
        0.01265177,
        -0.00568299,
        -0.00333975,
        0.00452368,
        0.00151808,
        -0.00593812,
        0.00351559,
    ]
)
FAGNONI19_COEFFS.flags.writeable = False

#: Power-law index of the beam width with frequency, ``s = (nu / REF_FREQ_HZ)^SPECTRAL_INDEX``.
SPECTRAL_INDEX: float = -0.6975
#: Reference frequency of the width scaling, Hz.
REF_FREQ_HZ: float = 1.0e8
#: Highest frequency at which ``theta / s <= pi`` over the whole hemisphere (``s = 1/2``), Hz.
MAX_FREQ_HZ: float = REF_FREQ_HZ * 0.5 ** (1.0 / SPECTRAL_INDEX)
#: Cells of the cubic table of ``T(2 sin u - 1) / T(-1)`` on ``u`` in ``[0, pi]``.
TABLE_CELLS: int = 16384
#: hera_sim ``PerturbedPolyBeam`` defaults: main-lobe width and step width, rad.
MAINLOBE_WIDTH_RAD: float = 0.3
TRANSITION_WIDTH_RAD: float = 0.05
#: Sine coefficients per antenna in the sidelobe modulation (Choudhuri et al. 2021).
N_PERTURB_COEFFS: int = 8
#: hera_sim's fixed grid on which the sidelobe series is rescaled.
_RESCALE_GRID = np.linspace(0.0, np.pi / 2.0, 1000)
#: Stretch of the outlier antenna, the same along both axes (Choudhuri et al. 2021: their pipeline,
#: philbull/non-redundant-pipeline generate_sims.py, sets ``xstretch`` to 1.1 and then ``ystretch = xstretch``).
OUTLIER_STRETCH: float = 1.1

#: Proposed low / fiducial / high levels of the poly-beam error types. ``mainlobe``
#: and ``stretch`` are the standard deviations of ``mainlobe_scale`` and of each of
#: ``xstretch``, ``ystretch`` about 1; ``rotation`` the standard deviation of the
#: rotation in deg or ``"uniform"`` (uniform in [0, 360) deg); ``sidelobe`` the
#: ``perturb_scale`` (coefficients standard normal).
PERTURBATION_LEVELS: dict[str, dict[str, float | str]] = {
    # 0.01 and 0.02: Choudhuri, Bull & Garsden 2021 (arXiv:2101.02684); 0.05 ours
    # (2.5x their larger value, half the outlier's 10 per cent).
    "mainlobe": {"low": 0.01, "fiducial": 0.02, "high": 0.05},
    # as mainlobe: 0.01, 0.02 from Choudhuri et al. 2021; 0.05 ours.
    "stretch": {"low": 0.01, "fiducial": 0.02, "high": 0.05},
    # 10 deg Gaussian and uniform in [0, 360): Choudhuri et al. 2021; 5 deg ours.
    # A rotation acts only on a stretched beam (combine with "stretch").
    "rotation": {"low": 5.0, "fiducial": 10.0, "high": "uniform"},
    # 0.05 and 0.2: Choudhuri et al. 2021; 0.1: hera_sim's PerturbedPolyBeam default.
    "sidelobe": {"low": 0.05, "fiducial": 0.1, "high": 0.2},
}


def width_scale(freqs: np.ndarray | float) -> np.ndarray:
    """Width factor ``s = (nu / 100 MHz)^(-0.6975)`` of the fitted beam.

    Parameters
    ----------
    freqs : array_like
        Frequencies, Hz, finite and positive.

    Returns
    -------
    ndarray, shape of ``freqs``
    """
    freqs = np.asarray(freqs, dtype=float)
    if np.any(~np.isfinite(freqs)) or np.any(freqs <= 0):
        raise ValueError("frequencies must be finite and positive (Hz)")
    return (freqs / REF_FREQ_HZ) ** SPECTRAL_INDEX


def _checked_scale(freqs: np.ndarray) -> np.ndarray:
    s = width_scale(freqs)
    if np.any(freqs > MAX_FREQ_HZ):
        raise ValueError(
            f"the poly beam fit is defined up to {MAX_FREQ_HZ / 1e6:.1f} MHz (theta / s <= pi); "
            f"got {np.max(freqs) / 1e6:.1f} MHz"
        )
    return s


def _profile_exact(u: np.ndarray) -> np.ndarray:
    """``T(2 sin u - 1) / T(-1)`` by ``chebval`` (hera_sim's formula)."""
    return chebyshev.chebval(2.0 * np.sin(u) - 1.0, FAGNONI19_COEFFS) / chebyshev.chebval(-1.0, FAGNONI19_COEFFS)


@cache
def _profile_table() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Cubic Hermite coefficients ``(a, b, c, d)`` per cell and ``1 / h``.

    On cell ``i`` with local coordinate ``t in [0, 1]`` the profile is
    ``a + t (b + t (c + t d))``; values and derivatives are exact at the nodes.
    """
    nodes = np.linspace(0.0, np.pi, TABLE_CELLS + 1)
    h = np.pi / TABLE_CELLS
    t0 = chebyshev.chebval(-1.0, FAGNONI19_COEFFS)
    f = chebyshev.chebval(2.0 * np.sin(nodes) - 1.0, FAGNONI19_COEFFS) / t0
    df = chebyshev.chebval(2.0 * np.sin(nodes) - 1.0, chebyshev.chebder(FAGNONI19_COEFFS)) * 2.0 * np.cos(nodes) / t0
    f0, f1, d0, d1 = f[:-1], f[1:], h * df[:-1], h * df[1:]
    a = f0.copy()
    a[0] = 1.0  # T(-1) / T(-1), exactly
    b = d0
    c = 3.0 * (f1 - f0) - 2.0 * d0 - d1
    d = 2.0 * (f0 - f1) + d0 + d1
    for arr in (a, b, c, d):
        arr.flags.writeable = False
    return a, b, c, d, 1.0 / h


def _profile_into(u_over_h: np.ndarray, out: np.ndarray, idx: np.ndarray, tmp: np.ndarray) -> None:
    """Tabulated profile at ``u = u_over_h * h`` written into ``out`` (all buffers one shape).

    ``u_over_h`` is overwritten with the local cell coordinate.
    """
    a, b, c, d, _ = _profile_table()
    np.copyto(idx, u_over_h, casting="unsafe")  # floor, as u >= 0
    np.minimum(idx, TABLE_CELLS - 1, out=idx)  # u = pi exactly falls in the last cell
    np.subtract(u_over_h, idx, out=u_over_h)
    np.take(d, idx, out=out)
    for coef in (c, b, a):
        out *= u_over_h
        np.take(coef, idx, out=tmp)
        out += tmp


def direction_angles(l: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Zenith angle and azimuth of directions given by their direction cosines.

    Parameters
    ----------
    l, m : array_like
        Direction cosines towards east and north; broadcast together.
        Directions with ``l^2 + m^2 >= 1`` are put on the horizon.

    Returns
    -------
    za : ndarray
        ``atan2(hypot(l, m), sqrt(1 - l^2 - m^2))``, rad, in ``[0, pi/2]``.
    az : ndarray
        ``atan2(m, l)``, rad, east through north (0 at zenith).
    """
    l, m = np.broadcast_arrays(np.asarray(l, dtype=float), np.asarray(m, dtype=float))
    rho = np.hypot(l, m)
    n = np.sqrt(np.clip(1.0 - rho * rho, 0.0, None))
    return np.arctan2(rho, n), np.arctan2(m, l)


def poly_voltage(za: np.ndarray, freqs: np.ndarray, *, exact: bool = False) -> np.ndarray:
    """The fitted (unperturbed) voltage beam ``A(za, nu)``.

    Parameters
    ----------
    za : array_like
        Zenith angles, rad, in ``[0, pi/2]``; any shape ``S``.
    freqs : array_like
        Frequencies, Hz, up to :data:`MAX_FREQ_HZ`; shape ``F``.
    exact : bool, optional
        Evaluate the Chebyshev series with ``chebval`` instead of the cubic
        table that :meth:`PolyBeams.voltage` uses (they differ by < 1e-10).

    Returns
    -------
    ndarray, shape ``F + S``
        E-field amplitude, 1 at zenith.
    """
    za = np.asarray(za, dtype=float)
    freqs = np.asarray(freqs, dtype=float)
    if np.any(~np.isfinite(za)) or np.any(za < 0) or np.any(za > np.pi / 2):
        raise ValueError("zenith angles must lie in [0, pi/2] rad")
    s = _checked_scale(freqs)
    trailing = (1,) * za.ndim
    za = za.reshape((1,) * freqs.ndim + za.shape)
    if exact:
        return _profile_exact(za / s.reshape(s.shape + trailing))
    inv = _profile_table()[4] / s  # the same rounding as PolyBeams.voltage
    u_over_h = np.array(za * inv.reshape(inv.shape + trailing))
    out = np.empty_like(u_over_h)
    _profile_into(u_over_h, out, np.empty(u_over_h.shape, dtype=np.intp), np.empty_like(u_over_h))
    return out


def poly_fwhm_deg(freq: float) -> float:
    """Full width at half maximum of the fitted power beam ``A^2``, deg.

    Solves ``A(theta)^2 = 1/2`` with Brent's method on the exact series,
    bracketed by the first sign change on a 0.001 rad grid.

    Parameters
    ----------
    freq : float
        Frequency, Hz.

    Returns
    -------
    float
        ``2 theta_h`` in degrees.
    """
    s = float(_checked_scale(np.asarray(freq, dtype=float)))

    def excess(theta: float | np.ndarray) -> float | np.ndarray:
        return _profile_exact(np.asarray(theta) / s) ** 2 - 0.5

    grid = np.arange(0.0, np.pi / 2, 1.0e-3)
    below = np.flatnonzero(excess(grid) < 0)
    if below.size == 0:
        raise ValueError(f"the poly beam has no half-power point above the horizon at {freq:.4g} Hz")
    i = below[0]
    theta = scipy.optimize.brentq(excess, grid[i - 1], grid[i], xtol=1.0e-14)
    return float(np.degrees(2.0 * theta))


@cache
def _legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    return scipy.special.roots_legendre(n)


def _hemisphere_integral(freqs: np.ndarray, n: int, power: int) -> np.ndarray:
    """``2 pi int_0^{pi/2} A^power sin(theta) dtheta`` by Gauss-Legendre in ``theta``.

    As in :mod:`nonred.instrument.beams`, the nodes are in the polar angle: ``A`` has odd
    powers of ``theta`` near zenith, so in ``cos(theta)`` the integrand would
    have a square-root singularity there and converge slowly.
    """
    freqs = np.atleast_1d(np.asarray(freqs, dtype=float))
    if n < 16:
        raise ValueError(f"need at least 16 quadrature nodes, got {n}")
    s = _checked_scale(freqs)
    nodes, weights = _legendre(int(n))
    theta = (nodes + 1.0) * (np.pi / 4.0)
    w = weights * (np.pi / 4.0) * np.sin(theta)
    out = np.empty(freqs.shape)
    for idx, sf in np.ndenumerate(s):
        out[idx] = 2.0 * np.pi * np.dot(w, _profile_exact(theta / sf) ** power)
    return out


def poly_omega_p(freqs: np.ndarray, *, n: int = 2048) -> np.ndarray:
    """Solid angle of the fitted power beam, ``Omega_p = int A^2 dOmega`` over the hemisphere, sr.

    Parameters
    ----------
    freqs : array_like
        Frequencies, Hz.
    n : int, optional
        Gauss-Legendre nodes in the polar angle.

    Returns
    -------
    ndarray, shape of ``freqs`` (at least 1-D)
    """
    return _hemisphere_integral(freqs, n, 2)


def poly_omega_pp(freqs: np.ndarray, *, n: int = 2048) -> np.ndarray:
    """``Omega_pp = int A^4 dOmega`` over the hemisphere, sr (power-spectrum normalisation).

    Parameters as in :func:`poly_omega_p`.
    """
    return _hemisphere_integral(freqs, n, 4)


def _sidelobe_series(coeffs: np.ndarray, za: np.ndarray) -> np.ndarray:
    """``sum_n c_n sin(4 n za)`` per antenna: coeffs ``(n_ant, k)``, za ``(n_ant, ...)``."""
    out = np.zeros(za.shape)
    extra = (1,) * (za.ndim - 1)
    for k in range(1, coeffs.shape[1]):  # the n = 0 term is sin(0) = 0
        out += coeffs[:, k].reshape((-1,) + extra) * np.sin(4.0 * k * za)
    return out


_VAR_NAMES = {
    "mainlobe_scale": "beam_mainlobe_scale",
    "xstretch": "beam_xstretch",
    "ystretch": "beam_ystretch",
    "rotation_deg": "beam_rotation_deg",
}
_ATTR_NAMES = {
    "perturb_scale": "beam_perturb_scale",
    "mainlobe_width": "beam_mainlobe_width_rad",
    "transition_width": "beam_transition_width_rad",
}


@dataclass(frozen=True, eq=False)
class PolyBeams:
    """Per-antenna perturbed poly beams of one array (hera_sim ``PerturbedPolyBeam`` conventions).

    Parameters
    ----------
    mainlobe_scale : ndarray, shape (n_ant,)
        Factor on the width of the main-lobe Gaussian (1: unperturbed).
    xstretch, ystretch : ndarray, shape (n_ant,)
        Stretch factors of the beam along its two axes (1: unperturbed).
    rotation_deg : ndarray, shape (n_ant,)
        Rotation of the stretched axes, deg.
    perturb_coeffs : ndarray, shape (n_ant, n_coeff)
        Sine coefficients ``c_n`` of the sidelobe modulation.
    perturb_scale : float
        Amplitude of the sidelobe modulation, in ``[0, 1)`` (0: none).
    mainlobe_width : float
        Main-lobe width ``theta_ml``, rad.
    transition_width : float
        Width of the main-lobe/sidelobe step, rad.
    """

    mainlobe_scale: np.ndarray
    xstretch: np.ndarray
    ystretch: np.ndarray
    rotation_deg: np.ndarray
    perturb_coeffs: np.ndarray
    perturb_scale: float = 0.0
    mainlobe_width: float = MAINLOBE_WIDTH_RAD
    transition_width: float = TRANSITION_WIDTH_RAD

    def __post_init__(self) -> None:
        names = ("mainlobe_scale", "xstretch", "ystretch", "rotation_deg")
        arrays = {k: np.array(getattr(self, k), dtype=float) for k in names}
        coeffs = np.array(self.perturb_coeffs, dtype=float)
        n_ant = arrays["mainlobe_scale"].shape[0] if arrays["mainlobe_scale"].ndim == 1 else -1
        for k, v in arrays.items():
            if v.ndim != 1 or v.shape[0] != n_ant:
                raise ValueError(f"{k} must have shape (n_ant,) like mainlobe_scale, got {v.shape}")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{k} must be finite")
        if coeffs.ndim != 2 or coeffs.shape[0] != n_ant or coeffs.shape[1] < 1 or not np.all(np.isfinite(coeffs)):
            raise ValueError(
                f"perturb_coeffs must be finite with shape (n_ant, n_coeff) = ({n_ant}, k), got {coeffs.shape}"
            )
        for k in ("mainlobe_scale", "xstretch", "ystretch"):
            if np.any(arrays[k] <= 0):
                raise ValueError(f"{k} must be positive, got min {arrays[k].min()}")
        if not 0.0 <= self.perturb_scale < 1.0:
            raise ValueError(
                f"perturb_scale must lie in [0, 1) (else the beam can go negative), got {self.perturb_scale}"
            )
        if not (self.mainlobe_width > 0 and self.transition_width > 0):
            raise ValueError("mainlobe_width and transition_width must be positive (rad)")
        for k, v in arrays.items():
            v.flags.writeable = False
            object.__setattr__(self, k, v)
        coeffs.flags.writeable = False
        object.__setattr__(self, "perturb_coeffs", coeffs)
        object.__setattr__(self, "perturb_scale", float(self.perturb_scale))
        object.__setattr__(self, "mainlobe_width", float(self.mainlobe_width))
        object.__setattr__(self, "transition_width", float(self.transition_width))

    @property
    def n_ant(self) -> int:
        """Number of antennas."""
        return int(self.mainlobe_scale.shape[0])

    @classmethod
    def nominal(cls, n_ant: int, *, n_coeff: int = N_PERTURB_COEFFS) -> PolyBeams:
        """``n_ant`` identical unperturbed beams (every parameter neutral)."""
        if n_ant < 1:
            raise ValueError(f"n_ant must be at least 1, got {n_ant}")
        ones = np.ones(n_ant)
        return cls(ones, ones, ones, np.zeros(n_ant), np.zeros((n_ant, n_coeff)))

    def _sidelobe_normalisation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """hera_sim's per-antenna ``(scale, zeropoint)`` on its fixed grid, and which antennas are modulated."""
        return self._normalisation

    @cached_property
    def _normalisation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # computed once per instance (the parameters are frozen): every voltage() call of a chunked simulation reuses it
        p = _sidelobe_series(self.perturb_coeffs, np.broadcast_to(_RESCALE_GRID, (self.n_ant, _RESCALE_GRID.size)))
        lo, hi = p.min(axis=1), p.max(axis=1)
        active = (hi > lo) & (self.perturb_scale > 0)
        span = np.where(active, hi - lo, 1.0)
        return 2.0 / span, -0.5 - 2.0 * lo / span, active

    def _stretched_za(self, l: np.ndarray, m: np.ndarray) -> np.ndarray:
        """``theta_s`` per antenna and direction, shape ``(n_ant, n_src)``."""
        za, _ = direction_angles(l, m)
        rho = np.hypot(l, m)
        safe = np.where(rho > 0, rho, 1.0)
        ca, sa = np.where(rho > 0, l / safe, 1.0), m / safe
        out = np.broadcast_to(za, (self.n_ant, za.size)).copy()
        stretched = np.flatnonzero((self.xstretch != 1.0) | (self.ystretch != 1.0))
        if stretched.size:
            a = np.radians(self.rotation_deg[stretched])[:, None]
            xs = (ca * np.cos(a) - sa * np.sin(a)) / self.xstretch[stretched, None]
            ys = (ca * np.sin(a) + sa * np.cos(a)) / self.ystretch[stretched, None]
            out[stretched] = np.minimum(za * np.hypot(xs, ys), np.pi / 2)
        return out

    def _modulation(self, za_s: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Frequency-independent factor and offset ``(M1, M2)`` with ``A = T M1 + M2`` (None: 1 or 0)."""
        scale, zero, side = self._sidelobe_normalisation()
        main = self.mainlobe_scale != 1.0
        if not (side.any() or main.any()):
            return None, None
        step = 0.5 * (1.0 + np.tanh((za_s - self.mainlobe_width) / self.transition_width))
        factor = None
        if side.any():
            p = _sidelobe_series(self.perturb_coeffs, za_s) * scale[:, None] + zero[:, None]
            factor = np.where(side[:, None], 1.0 + step * (self.perturb_scale * p), 1.0)
        offset = None
        if main.any():
            w = self.mainlobe_width / 2.0
            g0 = np.exp(-0.5 * (za_s / w) ** 2)
            g1 = np.exp(-0.5 * (za_s / (w * self.mainlobe_scale[:, None])) ** 2)
            offset = np.where(main[:, None], (1.0 - step) * (g1 - g0), 0.0)
        return factor, offset

    def voltage(self, l: np.ndarray, m: np.ndarray, freqs: np.ndarray) -> np.ndarray:
        """Voltage beam ``A_i`` of every antenna towards every source.

        Parameters
        ----------
        l, m : ndarray, shape (n_src,)
            Direction cosines (east, north); ``l^2 + m^2 <= 1``.
        freqs : ndarray, shape (n_freq,)
            Frequencies, Hz, up to :data:`MAX_FREQ_HZ`.

        Returns
        -------
        ndarray, shape (n_freq, n_ant, n_src), float64
            E-field amplitude, 1 at zenith for an unperturbed antenna.
        """
        l, m = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (l, m))
        freqs = np.atleast_1d(np.asarray(freqs, dtype=float))
        if l.ndim != 1 or l.shape != m.shape or freqs.ndim != 1:
            raise ValueError(f"l, m must be 1-D of one length and freqs 1-D; got {l.shape}, {m.shape}, {freqs.shape}")
        if not (np.all(np.isfinite(l)) and np.all(np.isfinite(m))):
            raise ValueError("direction cosines must be finite")
        s = _checked_scale(freqs)
        za_s = self._stretched_za(l, m)
        factor, offset = self._modulation(za_s)
        inv = _profile_table()[4] / s
        n_src = l.size
        out = np.empty((freqs.size, self.n_ant, n_src))
        chunk = max(1, 65536 // self.n_ant)  # a (n_ant, chunk) slice stays in cache
        for j0 in range(0, n_src, chunk):
            sl = slice(j0, min(n_src, j0 + chunk))
            z = za_s[:, sl]
            fac = None if factor is None else factor[:, sl]
            off = None if offset is None else offset[:, sl]
            t = np.empty(z.shape)
            idx = np.empty(z.shape, dtype=np.intp)
            tmp = np.empty(z.shape)
            val = np.empty(z.shape)
            for f in range(freqs.size):
                np.multiply(z, inv[f], out=t)
                _profile_into(t, val, idx, tmp)
                if fac is not None:
                    val *= fac
                if off is not None:
                    val += off
                out[f, :, sl] = val
        return out

    def to_dataset_vars(self) -> dict[str, Any]:
        """The per-antenna parameters as vis-file variables (hera_sim's names).

        Returns
        -------
        dict
            ``"data_vars"``: ``{name: (dims, array)}`` for ``beam_mainlobe_scale``,
            ``beam_xstretch``, ``beam_ystretch``, ``beam_rotation_deg`` (``ant``)
            and ``beam_perturb_coeffs`` (``ant``, ``coeff``); ``"attrs"``:
            ``beam_perturb_scale``, ``beam_mainlobe_width_rad``,
            ``beam_transition_width_rad``. Ready for ``xarray.Dataset(**d)``
            or ``ds.assign(d["data_vars"]).assign_attrs(d["attrs"])``.
        """
        data_vars: dict[str, Any] = {v: (("ant",), np.array(getattr(self, k))) for k, v in _VAR_NAMES.items()}
        data_vars["beam_perturb_coeffs"] = (("ant", "coeff"), np.array(self.perturb_coeffs))
        attrs = {v: float(getattr(self, k)) for k, v in _ATTR_NAMES.items()}
        return {"data_vars": data_vars, "attrs": attrs}

    @classmethod
    def from_dataset(cls, ds: Any) -> PolyBeams:
        """Rebuild the beams from a dataset holding :meth:`to_dataset_vars`'s variables and attributes."""
        missing = [v for v in (*_VAR_NAMES.values(), "beam_perturb_coeffs") if v not in ds]
        missing += [a for a in _ATTR_NAMES.values() if a not in ds.attrs]
        if missing:
            raise ValueError(f"dataset lacks the poly-beam records {missing}")
        kwargs: dict[str, Any] = {k: np.asarray(ds[v].values, dtype=float) for k, v in _VAR_NAMES.items()}
        kwargs["perturb_coeffs"] = np.asarray(ds["beam_perturb_coeffs"].transpose("ant", "coeff").values, dtype=float)
        kwargs.update({k: float(ds.attrs[v]) for k, v in _ATTR_NAMES.items()})
        return cls(**kwargs)


def draw_poly_perturbations(
    n_ant: int,
    *,
    mainlobe: float,
    stretch: float,
    rotation: float | str,
    sidelobe: float,
    outlier: int | None,
    rng: np.random.Generator,
    outlier_stretch: float = OUTLIER_STRETCH,
) -> PolyBeams:
    """Draw per-antenna beam perturbations as in Choudhuri et al. 2021.

    The draws are made in a fixed order (main-lobe scale, x stretch, y
    stretch, rotation, sidelobe coefficients; ``n_ant`` or ``(n_ant, 8)``
    each) whatever the levels, so switching one error type on or off does not
    change the others. A zero level gives the neutral value exactly.

    Parameters
    ----------
    n_ant : int
        Number of antennas.
    mainlobe : float
        Standard deviation of ``mainlobe_scale`` about 1.
    stretch : float
        Standard deviation of ``xstretch`` and ``ystretch`` (independent) about 1.
    rotation : float or "uniform"
        Standard deviation of the rotation, deg, or ``"uniform"`` in [0, 360) deg.
    sidelobe : float
        ``perturb_scale`` in [0, 1), with standard-normal coefficients.
    outlier : int or None
        Index of one antenna whose stretches are set to ``outlier_stretch``.
    rng : numpy.random.Generator
    outlier_stretch : float, optional
        The outlier's stretch along both axes (default :data:`OUTLIER_STRETCH`).

    Returns
    -------
    PolyBeams
    """
    if n_ant < 1:
        raise ValueError(f"n_ant must be at least 1, got {n_ant}")
    for name, v in (("mainlobe", mainlobe), ("stretch", stretch), ("sidelobe", sidelobe)):
        if not (np.isfinite(v) and v >= 0):
            raise ValueError(f"{name} level must be finite and non-negative, got {v}")
    if isinstance(rotation, str):
        if rotation != "uniform":
            raise ValueError(f"rotation must be a sigma in deg or 'uniform', got {rotation!r}")
    elif not (np.isfinite(rotation) and rotation >= 0):
        raise ValueError(f"rotation sigma must be finite and non-negative (deg), got {rotation}")
    if outlier is not None and not 0 <= outlier < n_ant:
        raise ValueError(f"outlier antenna {outlier} is not in [0, {n_ant})")
    z_main, z_x, z_y = (rng.standard_normal(n_ant) for _ in range(3))
    u_rot = rng.random(n_ant) if rotation == "uniform" else rng.standard_normal(n_ant)
    z_coeffs = rng.standard_normal((n_ant, N_PERTURB_COEFFS))
    xstretch, ystretch = 1.0 + stretch * z_x, 1.0 + stretch * z_y
    if outlier is not None:
        if not (np.isfinite(outlier_stretch) and outlier_stretch > 0):
            raise ValueError(f"outlier_stretch must be positive, got {outlier_stretch}")
        xstretch[outlier] = ystretch[outlier] = float(outlier_stretch)
    rot = 360.0 * u_rot if rotation == "uniform" else rotation * u_rot
    return PolyBeams(
        mainlobe_scale=1.0 + mainlobe * z_main,
        xstretch=xstretch,
        ystretch=ystretch,
        rotation_deg=rot,
        perturb_coeffs=z_coeffs if sidelobe > 0 else np.zeros((n_ant, N_PERTURB_COEFFS)),
        perturb_scale=sidelobe,
    )

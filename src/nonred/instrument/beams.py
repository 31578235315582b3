"""Primary power beams of the antennas: Airy (Eq. 4-5 of Orosz et al. 2019) and Gaussian.

Both beams are functions of the direction cosines ``(l, m)`` (east, north)
through the scaled offset

.. math::

    x = k \\rho, \\qquad \\rho = \\sqrt{a_x^2 (l - l_{pc})^2 + a_y^2 (m - m_{pc})^2},
    \\qquad k = 2 \\pi \\nu / c,

where ``a_x``, ``a_y`` are the effective aperture radii along the two axes
(m) and ``(l_pc, m_pc)`` is the pointing centre. The Airy power pattern is
``B = [2 J1(x) / x]^2`` (``B = 1`` at ``x = 0``). The Gaussian beam is
``B = 2^{-(x / x_h)^2}`` with ``x_h`` the half-power argument of the Airy
pattern, so that the two beams share the half-power contour at every
frequency (same FWHM, the same ``1/nu`` scaling, the same response to
pointing and shape errors) and differ only in their wings.

For a circular beam of radius ``a`` the half-power direction satisfies
``sin(theta_h) = x_h / (k a)``, so the full width at half maximum is
``FWHM = 2 arcsin(x_h c / (2 pi nu a))``; with ``x_h = 1.6163`` this is the
familiar ``~1.03 c / (2 a nu)`` (9.83 deg for ``a = 6 m`` at 150 MHz).
Beam-size errors are defined on this exact half-power width.
"""

from __future__ import annotations

from functools import cache

import numba
import numpy as np
import scipy.optimize
import scipy.special
from astropy import constants

__all__ = [
    "BEAM_KINDS",
    "C_LIGHT",
    "half_power_argument",
    "airy_power",
    "gaussian_power",
    "power_beam",
    "fwhm_deg",
    "aperture_for_fwhm",
    "omega_p",
    "omega_pp",
    "BASELINE_BEAMS",
    "TABLE_STEP",
    "AnalyticBeams",
]

#: Speed of light, m/s.
C_LIGHT: float = float(constants.c.to_value("m/s"))

#: Beam models understood by :func:`power_beam`.
BEAM_KINDS = ("airy", "gaussian")


def _airy_voltage(x: np.ndarray) -> np.ndarray:
    """The signed amplitude pattern ``2 J1(x) / x`` (limit 1 at ``x = 0``)."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < 1.0e-8  # the series 1 - x^2/8 is then exact to double precision
    safe = np.where(small, 1.0, x)
    return np.where(small, 1.0, 2.0 * scipy.special.j1(safe) / safe)


def _airy_profile(x: np.ndarray) -> np.ndarray:
    """``[2 J1(x) / x]^2`` with its limit 1 at ``x = 0``."""
    amp = _airy_voltage(x)
    return amp * amp


@cache
def half_power_argument() -> float:
    """Argument ``x_h`` at which ``[2 J1(x)/x]^2 = 1/2`` (about 1.6163).

    Solved numerically between 0.5 and the first null (3.83).
    """
    return float(
        scipy.optimize.brentq(lambda x: _airy_profile(x) - 0.5, 0.5, 3.8, xtol=1.0e-15, rtol=4.0 * np.finfo(float).eps)
    )


def _gaussian_profile(x: np.ndarray) -> np.ndarray:
    """``2^{-(x/x_h)^2}``: a Gaussian with the Airy pattern's half-power point."""
    x = np.asarray(x, dtype=float)
    return np.exp(-np.log(2.0) * (x / half_power_argument()) ** 2)


_PROFILES = {"airy": _airy_profile, "gaussian": _gaussian_profile}


def _check_kind(kind: str) -> None:
    if kind not in _PROFILES:
        raise ValueError(f"unknown beam kind {kind!r}; expected one of {BEAM_KINDS}")


def _scaled_offset(
    l: np.ndarray,
    m: np.ndarray,
    freqs: np.ndarray,
    a_x: np.ndarray | float,
    a_y: np.ndarray | float,
    l_pc: np.ndarray | float,
    m_pc: np.ndarray | float,
) -> np.ndarray:
    """``k rho`` with shape ``freqs.shape + antenna shape + direction shape``."""
    freqs = np.asarray(freqs, dtype=float)
    if np.any(~np.isfinite(freqs)) or np.any(freqs <= 0):
        raise ValueError("frequencies must be finite and positive (Hz)")
    l, m = np.broadcast_arrays(np.asarray(l, dtype=float), np.asarray(m, dtype=float))
    a_x, a_y, l_pc, m_pc = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (a_x, a_y, l_pc, m_pc)))
    if np.any(~(a_x > 0)) or np.any(~(a_y > 0)):
        raise ValueError("aperture radii a_x, a_y must be positive (m)")
    nf, na, ns = freqs.ndim, a_x.ndim, l.ndim

    def put(arr: np.ndarray, before: int, after: int) -> np.ndarray:
        return arr.reshape((1,) * before + arr.shape + (1,) * after)

    k = put(2.0 * np.pi * freqs / C_LIGHT, 0, na + ns)
    dl = put(l, nf + na, 0) - put(l_pc, nf, ns)
    dm = put(m, nf + na, 0) - put(m_pc, nf, ns)
    rho = np.sqrt((put(a_x, nf, ns) * dl) ** 2 + (put(a_y, nf, ns) * dm) ** 2)
    return k * rho


def airy_power(
    l: np.ndarray,
    m: np.ndarray,
    freqs: np.ndarray,
    *,
    a_x: np.ndarray | float,
    a_y: np.ndarray | float,
    l_pc: np.ndarray | float = 0.0,
    m_pc: np.ndarray | float = 0.0,
) -> np.ndarray:
    """Airy power beam of Eq. 5, ``[2 J1(k rho) / (k rho)]^2``.

    Parameters
    ----------
    l, m : array_like
        Direction cosines (east, north) of the directions; broadcast
        together, shape ``S`` (e.g. ``(n_src,)``).
    freqs : array_like
        Frequencies, Hz, shape ``F`` (e.g. ``(n_freq,)``).
    a_x, a_y : array_like or float
        Aperture radii along east and north, m; broadcast with ``l_pc``
        and ``m_pc`` to the antenna shape ``A`` (e.g. ``(n_ant,)`` or ``()``).
    l_pc, m_pc : array_like or float, optional
        Pointing centre of each antenna, direction cosines.

    Returns
    -------
    ndarray, shape ``F + A + S``
        Power response, 1 at the pointing centre.
    """
    return _airy_profile(_scaled_offset(l, m, freqs, a_x, a_y, l_pc, m_pc))


def gaussian_power(
    l: np.ndarray,
    m: np.ndarray,
    freqs: np.ndarray,
    *,
    a_x: np.ndarray | float,
    a_y: np.ndarray | float,
    l_pc: np.ndarray | float = 0.0,
    m_pc: np.ndarray | float = 0.0,
) -> np.ndarray:
    """Gaussian power beam with the Airy beam's half-power contour.

    ``B = exp(-ln 2 (k rho / x_h)^2)`` with ``x_h`` from
    :func:`half_power_argument`; parameters and shapes as in
    :func:`airy_power`.
    """
    return _gaussian_profile(_scaled_offset(l, m, freqs, a_x, a_y, l_pc, m_pc))


def power_beam(
    kind: str,
    l: np.ndarray,
    m: np.ndarray,
    freqs: np.ndarray,
    *,
    a_x: np.ndarray | float,
    a_y: np.ndarray | float,
    l_pc: np.ndarray | float = 0.0,
    m_pc: np.ndarray | float = 0.0,
) -> np.ndarray:
    """Power beam of the given kind (``"airy"`` or ``"gaussian"``).

    See :func:`airy_power` for the parameters and the output shape.

    Raises
    ------
    ValueError
        If ``kind`` is not one of :data:`BEAM_KINDS`.
    """
    _check_kind(kind)
    return _PROFILES[kind](_scaled_offset(l, m, freqs, a_x, a_y, l_pc, m_pc))


def _gaussian_voltage(x: np.ndarray) -> np.ndarray:
    return np.sqrt(_gaussian_profile(x))


_VOLTAGES = {"airy": _airy_voltage, "gaussian": _gaussian_voltage}


def voltage_beam(
    kind: str,
    l: np.ndarray,
    m: np.ndarray,
    freqs: np.ndarray,
    *,
    a_x: np.ndarray | float,
    a_y: np.ndarray | float,
    l_pc: np.ndarray | float = 0.0,
    m_pc: np.ndarray | float = 0.0,
) -> np.ndarray:
    """Signed amplitude (voltage) pattern whose square is :func:`power_beam`.

    For the Airy beam this is ``2 J1(k rho) / (k rho)``, negative in the odd
    sidelobes. ``A_i A_j`` is the physical baseline response; the paper's
    ``sqrt(B_i B_j) = |A_i A_j|`` equals it wherever the two patterns share
    a sign, and differs near the nulls of non-identical beams.
    """
    _check_kind(kind)
    return _VOLTAGES[kind](_scaled_offset(l, m, freqs, a_x, a_y, l_pc, m_pc))


def fwhm_deg(kind: str, freq: float, *, aperture: float = 6.0) -> float:
    """Full width at half maximum of a circular zenith beam, deg.

    Found by solving ``B(sin theta) = 1/2`` for the polar angle ``theta``
    with Brent's method on the beam itself (not on a closed formula).

    Parameters
    ----------
    kind : {"airy", "gaussian"}
    freq : float
        Frequency, Hz.
    aperture : float, optional
        Aperture radius ``a``, m.

    Returns
    -------
    float
        ``2 theta_h`` in degrees.

    Raises
    ------
    ValueError
        If the half-power point lies beyond the horizon (aperture too small
        for the frequency) or the inputs are not positive.
    """
    _check_kind(kind)
    if not (freq > 0 and aperture > 0):
        raise ValueError(f"freq and aperture must be positive, got {freq} Hz and {aperture} m")

    def excess(theta: float) -> float:
        b = power_beam(kind, np.sin(theta), 0.0, freq, a_x=aperture, a_y=aperture)
        return float(b) - 0.5

    if excess(np.pi / 2) > 0:
        raise ValueError(f"a {aperture} m aperture at {freq:.4g} Hz has no half-power point above the horizon")
    # The first null of the Airy pattern bounds the main lobe; below it B is monotonic.
    ka = 2.0 * np.pi * freq * aperture / C_LIGHT
    upper = np.arcsin(min(1.0, 3.8 / ka))
    theta = scipy.optimize.brentq(excess, 0.0, upper, xtol=1.0e-14)
    return float(np.degrees(2.0 * theta))


def aperture_for_fwhm(kind: str, fwhm: np.ndarray | float, freq: float) -> np.ndarray | float:
    """Aperture radius whose zenith beam has a given FWHM (inverse of :func:`fwhm_deg`).

    Both beam kinds have the same half-power point by construction, so
    the answer does not depend on ``kind`` (it is checked, not used).

    Parameters
    ----------
    kind : {"airy", "gaussian"}
    fwhm : float or ndarray
        Full width at half maximum, deg, in (0, 180).
    freq : float
        Frequency, Hz.

    Returns
    -------
    float or ndarray
        ``a = x_h c / (2 pi nu sin(FWHM / 2))``, m.
    """
    _check_kind(kind)
    fwhm_arr = np.asarray(fwhm, dtype=float)
    if np.any(~(fwhm_arr > 0)) or np.any(~(fwhm_arr < 180)):
        raise ValueError("FWHM must lie strictly between 0 and 180 deg")
    if not freq > 0:
        raise ValueError(f"freq must be positive, got {freq}")
    a = half_power_argument() * C_LIGHT / (2.0 * np.pi * freq * np.sin(np.radians(fwhm_arr) / 2.0))
    return float(a) if np.ndim(a) == 0 else a


@cache
def _legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1] (scipy's fast large-n rule)."""
    return scipy.special.roots_legendre(n)


def _hemisphere_integral(kind: str, freqs: np.ndarray, aperture: float, n: int, power: int) -> np.ndarray:
    """``int B^power dOmega`` over the upper hemisphere for a circular zenith beam.

    ``dOmega = sin(theta) dtheta dphi``; the beam depends on ``sin(theta)``
    only, so the azimuthal integral is ``2 pi`` and the polar one is done by
    Gauss-Legendre quadrature with ``n`` nodes on ``[0, pi/2]``.
    """
    _check_kind(kind)
    freqs = np.atleast_1d(np.asarray(freqs, dtype=float))
    if n < 16:
        raise ValueError(f"need at least 16 quadrature nodes, got {n}")
    nodes, weights = _legendre(int(n))
    theta = (nodes + 1.0) * (np.pi / 4.0)
    w = weights * (np.pi / 4.0) * np.sin(theta)
    out = np.empty(freqs.shape)
    for idx, f in np.ndenumerate(freqs):
        b = power_beam(kind, np.sin(theta), 0.0, f, a_x=aperture, a_y=aperture)
        out[idx] = 2.0 * np.pi * np.dot(w, b**power)
    return out


def omega_p(kind: str, freqs: np.ndarray, *, aperture: float = 6.0, n: int = 2048) -> np.ndarray:
    """Beam solid angle ``Omega_p = int B dOmega`` over the upper hemisphere, sr.

    Parameters
    ----------
    kind : {"airy", "gaussian"}
    freqs : array_like
        Frequencies, Hz.
    aperture : float, optional
        Nominal aperture radius, m (circular, zenith-pointed beam).
    n : int, optional
        Gauss-Legendre nodes in the polar angle; 2048 resolve the Airy
        sidelobes (about ``k a / pi`` of them, ~6 at 150 MHz) far below 1e-10.

    Returns
    -------
    ndarray, shape of ``freqs``
    """
    return _hemisphere_integral(kind, freqs, aperture, n, 1)


def omega_pp(kind: str, freqs: np.ndarray, *, aperture: float = 6.0, n: int = 2048) -> np.ndarray:
    """Integral of the squared beam, ``Omega_pp = int B^2 dOmega``, sr.

    Used in the power-spectrum normalisation (Eq. 8). Parameters as in
    :func:`omega_p`.
    """
    return _hemisphere_integral(kind, freqs, aperture, n, 2)


#: How the beams of two antennas combine into a baseline beam: the paper's
#: ``sqrt(B_i B_j)`` or the signed product ``A_i A_j`` of voltage patterns.
BASELINE_BEAMS = ("sqrt_power", "voltage")

#: Node spacing of the tabulated voltage profiles, in units of the argument
#: ``x = k rho``. Cubic Hermite interpolation with exact derivatives errs by
#: at most ``h^4 max|A''''| / 384``: 3e-16 for ``h = 2^-10`` (the fourth
#: derivative of ``2 J1(x)/x`` is at most 1/8, at ``x = 0``), i.e. rounding level.
TABLE_STEP: float = 2.0**-10


def _voltage_derivative(kind: str, x: np.ndarray) -> np.ndarray:
    """Exact ``dA/dx`` of the voltage profile: ``-2 J2(x)/x`` (Airy), ``-ln2 x A / x_h^2`` (Gaussian)."""
    x = np.asarray(x, dtype=float)
    if kind == "airy":
        safe = np.where(x == 0, 1.0, x)
        return np.where(x == 0, 0.0, -2.0 * scipy.special.jv(2, safe) / safe)
    return -np.log(2.0) * x / half_power_argument() ** 2 * _gaussian_voltage(x)


@cache
def _profile_table(kind: str, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Voltage profile and ``h``-scaled derivative at ``x = 0, h, ..., (n_nodes - 1) h``."""
    x = np.arange(n_nodes) * TABLE_STEP
    return _VOLTAGES[kind](x), _voltage_derivative(kind, x) * TABLE_STEP


@numba.njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _hermite_kernel(rho, k, f_tab, d_tab, absolute, out):  # pragma: no cover - compiled
    """``out[f, a, s] = A(k[f] rho[a, s])`` by cubic Hermite interpolation of the table."""
    n_ant, n_src = rho.shape
    inv_h = 1.0 / TABLE_STEP
    for a in numba.prange(n_ant):
        for fi in range(k.size):
            kf = k[fi] * inv_h
            for s in range(n_src):
                u = kf * rho[a, s]
                i = int(u)
                t = u - i
                t2 = t * t
                t3 = t2 * t
                v = (
                    (2.0 * t3 - 3.0 * t2 + 1.0) * f_tab[i]
                    + (t3 - 2.0 * t2 + t) * d_tab[i]
                    + (3.0 * t2 - 2.0 * t3) * f_tab[i + 1]
                    + (t3 - t2) * d_tab[i + 1]
                )
                out[fi, a, s] = abs(v) if absolute else v


def _per_antenna(name: str, val, shape: tuple[int, ...]) -> np.ndarray:
    """A per-antenna parameter as a float array of ``shape`` (a scalar is broadcast)."""
    arr = np.asarray(val, dtype=float)
    if arr.ndim == 0:
        arr = np.full(shape, float(arr))
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


class AnalyticBeams:
    """Per-antenna Airy or Gaussian beams as the simulator's pluggable beam object.

    The simulator forms ``Z_in = c_i(r_n, nu) sqrt(S_n) exp(+2 pi i nu x_i . r_n / c)``
    and ``V = Z Z^H``; :meth:`voltage` returns the antenna factor ``c_i``:
    ``sqrt(B_i) = |A_i|`` for the paper's baseline beam ``sqrt(B_i B_j)``
    (``baseline="sqrt_power"``), the signed pattern ``A_i`` for the
    physical ``A_i A_j`` (``baseline="voltage"``).

    Parameters
    ----------
    kind : {"airy", "gaussian"}
    a_x, a_y : array_like, shape (n_ant,)
        Aperture radii along east and north, m.
    l_pc, m_pc : array_like, shape (n_ant,), or float, optional
        Pointing centres, direction cosines.
    baseline : {"sqrt_power", "voltage"}, optional
        How two antennas' beams combine (see above).
    tabulated : bool, optional
        Evaluate the profile by cubic Hermite interpolation of a table in
        ``x = k rho`` (:data:`TABLE_STEP`; absolute error below 1e-15,
        several times faster than the Bessel function) rather than exactly
        with :func:`scipy.special.j1`.
    """

    def __init__(
        self,
        kind: str,
        *,
        a_x: np.ndarray,
        a_y: np.ndarray,
        l_pc: np.ndarray | float = 0.0,
        m_pc: np.ndarray | float = 0.0,
        baseline: str = "sqrt_power",
        tabulated: bool = True,
    ) -> None:
        _check_kind(kind)
        if baseline not in BASELINE_BEAMS:
            raise ValueError(f"unknown baseline beam {baseline!r}; expected one of {BASELINE_BEAMS}")
        a_x = np.asarray(a_x, dtype=float)
        if a_x.ndim != 1:
            raise ValueError(f"a_x must be 1-D (one radius per antenna), got shape {a_x.shape}")
        self.a_x = _per_antenna("a_x", a_x, a_x.shape)
        self.a_y = _per_antenna("a_y", a_y, a_x.shape)
        self.l_pc = _per_antenna("l_pc", l_pc, a_x.shape)
        self.m_pc = _per_antenna("m_pc", m_pc, a_x.shape)
        if np.any(self.a_x <= 0) or np.any(self.a_y <= 0):
            raise ValueError("aperture radii a_x, a_y must be positive (m)")
        self.kind = kind
        self.baseline = baseline
        self.tabulated = bool(tabulated)

    @property
    def n_ant(self) -> int:
        """Number of antennas."""
        return self.a_x.size

    def _rho(self, l: np.ndarray, m: np.ndarray) -> np.ndarray:
        """``rho = sqrt(a_x^2 (l - l_pc)^2 + a_y^2 (m - m_pc)^2)``, m, shape (n_ant, n_src)."""
        dl = self.a_x[:, None] * (l[None, :] - self.l_pc[:, None])
        dm = self.a_y[:, None] * (m[None, :] - self.m_pc[:, None])
        return np.sqrt(dl * dl + dm * dm)

    def voltage(self, l: np.ndarray, m: np.ndarray, freqs: np.ndarray) -> np.ndarray:
        """Each antenna's factor in ``Z`` towards each direction.

        Parameters
        ----------
        l, m : array_like, shape (n_src,)
            Direction cosines (east, north).
        freqs : array_like, shape (n_freq,)
            Frequencies, Hz.

        Returns
        -------
        ndarray, shape (n_freq, n_ant, n_src), float64
            ``|A_i|`` (``sqrt_power``) or ``A_i`` (``voltage``); 1 at the pointing centre.
        """
        l = np.atleast_1d(np.asarray(l, dtype=float))
        m = np.atleast_1d(np.asarray(m, dtype=float))
        freqs = np.atleast_1d(np.asarray(freqs, dtype=float))
        if l.ndim != 1 or l.shape != m.shape:
            raise ValueError(f"l and m must be 1-D of equal length, got {l.shape} and {m.shape}")
        if freqs.ndim != 1 or np.any(~np.isfinite(freqs)) or np.any(freqs <= 0):
            raise ValueError("freqs must be a 1-D array of finite, positive frequencies (Hz)")
        pars = {"a_x": self.a_x, "a_y": self.a_y, "l_pc": self.l_pc, "m_pc": self.m_pc}
        if not self.tabulated:
            if self.baseline == "sqrt_power":
                return np.sqrt(power_beam(self.kind, l, m, freqs, **pars))
            return voltage_beam(self.kind, l, m, freqs, **pars)
        rho = self._rho(l, m)
        k = 2.0 * np.pi * freqs / C_LIGHT
        x_max = float(k.max() * rho.max()) if rho.size else 0.0
        n_nodes = 1 << max(10, int(np.ceil(np.log2(x_max / TABLE_STEP + 3.0))))
        f_tab, d_tab = _profile_table(self.kind, n_nodes)
        out = np.empty((freqs.size, self.n_ant, l.size))
        _hermite_kernel(rho, k, f_tab, d_tab, self.baseline == "sqrt_power", out)
        return out

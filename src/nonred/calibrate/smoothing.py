"""Smoothing of gain solutions over frequency (DPSS least squares) and time (Gaussian running average).

This follows what HERA's pipeline does to redundant-calibration gains
(hera_cal ``smooth_cal``):

- **Frequency** (hera_cal ``filter_1d``, mode ``dpss_leastsq``): per antenna,
  one average delay ``tau`` is removed (the peak of the zero-padded FFT of the
  weighted gain spectrum, refined by Newton steps on
  ``|sum_nu w g exp(-2 pi i nu tau)|^2``); the rephased gain
  ``gain_unsmoothed * exp(-2 pi i nu tau)`` is fitted by weighted least squares
  onto the discrete prolate spheroidal sequences (DPSS) of delay half-width
  ``1 / freq_scale`` (``freq_scale`` in MHz: 10 MHz is 100 ns, 30 MHz is
  33 ns), and the delay is put back. Sign: a gain ``exp(2 pi i nu tau0)``
  gives ``tau = tau0`` (with ``nu`` the absolute frequency in Hz).
- **Time** (hera_cal ``time_filter``): a weighted Gaussian running average,
  FWHM in seconds, with the series mirrored at both ends ("reflect": the end
  sample is not repeated).

Mode count. The DPSS of ``N`` channels of width ``dnu`` with delay half-width
``W`` have half-bandwidth ``NW = N dnu W``; mode ``k`` has concentration
eigenvalue ``lambda_k`` (its fraction of power inside ``|tau| < W``), close to
1 for ``k < 2 NW`` and falling exponentially after. Every mode with
``lambda_k > eigenval_cutoff`` is kept, so ``K ~ 2 NW + (2 / pi^2) ln(4 N)
ln(4 / cutoff)`` (Slepian 1978; Karnik et al. 2020): for 100 channels of
200 kHz (NW = 2 and 0.67), K = 11 at 10 MHz / 1e-9 and K = 8 at 30 MHz / 1e-12. (hera_filters
0.1.7's ``dpss_operator`` keeps one mode fewer: it uses the index of the last
mode above the cutoff as the count.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal.windows
import xarray as xr

from nonred.settings import Smoother

__all__ = [
    "smooth_track_gains",
    "SmoothResult",
    "dpss_basis",
    "fit_delay",
    "smooth_gains_freq",
    "smooth_gains_time",
    "smoothed_calibration",
    "time_kernel_matrix",
]

#: Zero-padding factor of the FFT that finds the delay peak.
FFT_OVERSAMPLE = 8
#: Newton steps that refine the FFT peak (at most), and the step (in half padded bins) that ends them.
NEWTON_STEPS = 10
NEWTON_TOL = 1.0e-9
#: Relative tolerance on the channel spacing for the DPSS basis (as hera_filters).
SPACING_RTOL = 1.0e-3
#: Gaussian kernel images farther than this many standard deviations are dropped.
KERNEL_SIGMAS = 12.0


@dataclass(frozen=True)
class SmoothResult:
    """Result of :func:`smooth_gains_freq`.

    Attributes
    ----------
    gain : numpy.ndarray
        Smoothed gains, (n_freq, n_ant), complex, dimensionless.
    delay_s : numpy.ndarray
        Delay removed before the fit, (n_ant,), s: the fit is on ``gain * exp(-2 pi i nu delay_s)``.
    weight : numpy.ndarray
        Fit weights as used, (n_freq,) or (n_freq, n_ant), dimensionless.
    n_modes : int
        Number of DPSS modes fitted (K).
    eigenvalues : numpy.ndarray
        Concentration eigenvalues of the kept modes, (K,).
    """

    gain: np.ndarray
    delay_s: np.ndarray
    weight: np.ndarray
    n_modes: int
    eigenvalues: np.ndarray


def _freqs(freqs, n_freq: int) -> np.ndarray:
    f = np.asarray(freqs, dtype=float)
    if f.shape != (n_freq,):
        raise ValueError(f"freqs must have shape ({n_freq},), got {f.shape}")
    if n_freq < 2:
        raise ValueError(f"at least 2 frequency channels are needed, got {n_freq}")
    return f


def _channel_width(freqs: np.ndarray) -> float:
    """Channel spacing (Hz) of uniformly spaced, increasing frequencies."""
    diff = np.diff(freqs)
    dnu = float(np.median(diff))
    if not dnu > 0 or not np.allclose(diff, dnu, rtol=0.0, atol=SPACING_RTOL * dnu):
        raise ValueError("freqs must be increasing and uniformly spaced for the DPSS basis")
    return dnu


def _weights(weights, shape: tuple[int, int], *, what: str) -> np.ndarray:
    """Validated non-negative weights, (n,) or (n, m), none of whose columns is all zero."""
    n, m = shape
    if weights is None:
        return np.ones(n)
    w = np.asarray(weights, dtype=float)
    if w.shape not in ((n,), (n, m)):
        raise ValueError(f"weights must have shape ({n},) or ({n}, {m}), got {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("weights must be finite and non-negative")
    empty = ~np.any(w > 0, axis=0)
    if np.any(empty):
        which = "all" if w.ndim == 1 else f"{what} {np.flatnonzero(empty)[:10].tolist()}"
        raise ValueError(f"weights are all zero for {which}: nothing to fit")
    return w


def fit_delay(gains: np.ndarray, freqs: np.ndarray, *, weights: np.ndarray | None = None) -> np.ndarray:
    """The delay that best flattens the phase of each antenna's gain spectrum.

    The delay maximises ``|S(tau)| = |sum_nu w(nu) g(nu) exp(-2 pi i nu tau)|``:
    the peak of the FFT zero-padded :data:`FFT_OVERSAMPLE` times, refined by
    at most :data:`NEWTON_STEPS` Newton steps on ``|S|^2`` (each step at most half a
    padded bin). A gain ``exp(2 pi i nu tau0)`` gives ``tau0`` to rounding
    (1e-6 ns in the tests); a delay is found modulo ``1 / dnu``, in
    ``[-1 / (2 dnu), 1 / (2 dnu))``.

    Parameters
    ----------
    gains : numpy.ndarray
        Complex gains, (n_freq,) or (n_freq, n_ant).
    freqs : numpy.ndarray
        Channel frequencies, (n_freq,), Hz, uniformly spaced.
    weights : numpy.ndarray, optional
        Non-negative weights, (n_freq,) or (n_freq, n_ant); 1 if omitted.

    Returns
    -------
    numpy.ndarray
        Delay per antenna, s: shape (n_ant,), or a scalar array for 1-D gains.
    """
    g = np.asarray(gains)
    one = g.ndim == 1
    g2 = g[:, None] if one else g
    if g2.ndim != 2:
        raise ValueError(f"gains must be (n_freq,) or (n_freq, n_ant), got shape {g.shape}")
    n_freq, n_ant = g2.shape
    f = _freqs(freqs, n_freq)
    dnu = _channel_width(f)
    w = _weights(weights, (n_freq, n_ant), what="antennas")
    y = (w[:, None] if w.ndim == 1 else w) * g2
    n_fft = int(2 ** np.ceil(np.log2(FFT_OVERSAMPLE * n_freq)))
    spec = np.abs(np.fft.fft(y, n=n_fft, axis=0))
    tau = np.fft.fftfreq(n_fft, dnu)[np.argmax(spec, axis=0)]
    tau = _newton_peak(y, f - f.mean(), tau, max_step=0.5 / (n_fft * dnu))
    return tau[0] if one else tau


def _newton_peak(y: np.ndarray, x: np.ndarray, tau: np.ndarray, *, max_step: float) -> np.ndarray:
    """Refine the maxima of ``|sum_x y exp(-2 pi i x tau)|^2`` by damped Newton steps (vectorised)."""
    two_pi_x = (2 * np.pi * x)[:, None]
    for _ in range(NEWTON_STEPS):
        terms = y * np.exp(-1j * two_pi_x * tau[None, :])
        s0 = terms.sum(axis=0)
        s1 = (-1j * two_pi_x * terms).sum(axis=0)
        s2 = (-(two_pi_x**2) * terms).sum(axis=0)
        d1 = 2 * np.real(np.conj(s0) * s1)
        d2 = 2 * (np.abs(s1) ** 2 + np.real(np.conj(s0) * s2))
        ok = np.isfinite(d2) & (d2 < 0)
        step = np.clip(np.where(ok, -d1 / np.where(ok, d2, -1.0), 0.0), -max_step, max_step)
        tau = tau + step
        if np.all(np.abs(step) <= NEWTON_TOL * max_step):
            break
    return tau


def dpss_basis(freqs: np.ndarray, *, freq_scale_mhz: float, eigenval_cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    """The DPSS modes of delay half-width ``1 / freq_scale`` with concentration above a cutoff.

    Parameters
    ----------
    freqs : numpy.ndarray
        Channel frequencies, (n_freq,), Hz, uniformly spaced.
    freq_scale_mhz : float
        Frequency scale, MHz; the delay half-width is ``W = 1 / (freq_scale_mhz * 1e6)`` s.
    eigenval_cutoff : float
        Keep the modes whose concentration eigenvalue exceeds it, in (0, 1).

    Returns
    -------
    basis : numpy.ndarray
        (n_freq, K), real, orthonormal columns (unit 2-norm), ``NW = n_freq * dnu * W``.
    eigenvalues : numpy.ndarray
        (K,), the concentration eigenvalues of the kept modes, decreasing.
    """
    f = np.asarray(freqs, dtype=float)
    if f.ndim != 1:
        raise ValueError(f"freqs must be 1-D, got shape {f.shape}")
    f = _freqs(f, f.size)
    if not freq_scale_mhz > 0:
        raise ValueError(f"freq_scale_mhz must be positive, got {freq_scale_mhz}")
    if not 0 < eigenval_cutoff < 1:
        raise ValueError(f"eigenval_cutoff must lie in (0, 1), got {eigenval_cutoff}")
    n = f.size
    nw = n * _channel_width(f) / (float(freq_scale_mhz) * 1e6)
    if nw >= n / 2:
        raise ValueError(
            f"freq_scale_mhz={freq_scale_mhz} gives a delay half-width beyond the Nyquist delay "
            f"(NW = {nw:.3g} >= n_freq / 2 = {n / 2:g}): nothing would be smoothed"
        )
    cut = float(eigenval_cutoff)
    k_max = 2 * nw + 2 / np.pi**2 * np.log(4 * n) * np.log(4 / (cut * (1 - cut))) + 4
    k_max = int(min(n, np.ceil(k_max)))
    while True:
        vectors, ratios = scipy.signal.windows.dpss(n, nw, k_max, return_ratios=True)
        keep = ratios > cut
        if not keep[-1] or k_max == n:
            break
        k_max = min(n, 2 * k_max)
    if not keep[0]:
        raise ValueError(f"no DPSS mode has a concentration above eigenval_cutoff={cut:g} (NW = {nw:.3g})")
    k = int(np.argmin(keep)) if not keep.all() else keep.size
    return np.ascontiguousarray(vectors[:k].T), ratios[:k]


def smooth_gains_freq(
    gains: np.ndarray,
    freqs: np.ndarray,
    *,
    freq_scale_mhz: float,
    eigenval_cutoff: float,
    weights: np.ndarray | None = None,
) -> SmoothResult:
    """Smooth each antenna's gains over frequency: delay removed, DPSS weighted least squares, delay restored.

    For each antenna, with ``tau`` from :func:`fit_delay` and ``B`` from
    :func:`dpss_basis`, the coefficients ``c`` minimise
    ``sum_nu w(nu) |g(nu) exp(-2 pi i nu tau) - (B c)(nu)|^2`` and the smoothed
    gain is ``(B c)(nu) exp(2 pi i nu tau)``. A channel of zero weight does not
    enter the fit and receives the fitted (interpolated) value. One normal
    matrix ``B^T W B`` (K x K) is formed per distinct weight column and
    pseudo-inverted in one batch; all antennas are then solved at once.

    Parameters
    ----------
    gains : numpy.ndarray
        Complex gains, (n_freq, n_ant), dimensionless.
    freqs : numpy.ndarray
        Channel frequencies, (n_freq,), Hz, uniformly spaced.
    freq_scale_mhz : float
        Frequency scale, MHz (delay half-width ``1 / freq_scale``).
    eigenval_cutoff : float
        DPSS concentration cutoff, in (0, 1).
    weights : numpy.ndarray, optional
        Non-negative fit weights, (n_freq,) shared by all antennas or
        (n_freq, n_ant); 1 if omitted. At least K channels of every antenna
        must have positive weight.

    Returns
    -------
    SmoothResult
    """
    g = np.asarray(gains)
    if g.ndim != 2:
        raise ValueError(f"gains must be (n_freq, n_ant), got shape {g.shape}")
    n_freq, n_ant = g.shape
    f = _freqs(freqs, n_freq)
    w = _weights(weights, (n_freq, n_ant), what="antennas")
    basis, eigenvalues = dpss_basis(f, freq_scale_mhz=freq_scale_mhz, eigenval_cutoff=eigenval_cutoff)
    n_modes = basis.shape[1]
    n_good = np.count_nonzero(w > 0, axis=0)
    if np.any(n_good < n_modes):
        raise ValueError(
            f"{int(np.min(n_good))} channels with positive weight cannot constrain {n_modes} DPSS modes"
            + ("" if w.ndim == 1 else f" (antennas {np.flatnonzero(n_good < n_modes)[:10].tolist()})")
        )
    tau = fit_delay(g, f, weights=w)
    rephase = np.exp(-2j * np.pi * np.outer(f, tau))
    w_full = w[:, None] if w.ndim == 1 else w
    rhs = (w_full * g * rephase).T @ basis  # (n_ant, K)
    patterns, which = (w[None, :], np.zeros(n_ant, int)) if w.ndim == 1 else _unique_columns(w)
    normal = np.einsum("fk,uf,fl->ukl", basis, patterns, basis)
    inverse = np.linalg.pinv(normal, hermitian=True)
    if patterns.shape[0] == 1:
        coef = rhs @ inverse[0]
    else:
        coef = np.einsum("akl,al->ak", inverse[which], rhs)
    smooth = (basis @ coef.T) * np.conj(rephase)
    return SmoothResult(gain=smooth, delay_s=tau, weight=w, n_modes=n_modes, eigenvalues=eigenvalues)


def _unique_columns(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct columns of ``w`` (as rows) and each column's index into them."""
    patterns, which = np.unique(w.T, axis=0, return_inverse=True)
    return patterns, which.reshape(-1)


def time_kernel_matrix(times_s: np.ndarray, *, fwhm_s: float) -> np.ndarray:
    """Gaussian kernel between the samples of a mirrored time series.

    Entry ``[i, j]`` is the sum of ``exp(-dt^2 / (2 sigma^2))``, ``sigma = fwhm
    / (2 sqrt(2 ln 2))``, over sample ``j`` and its images under reflection at
    the first and last samples (repeated: the series continued as
    ``..., g1, g0, g1, ..., g_{n-1}, g_{n-2}, ...``, the end samples not
    doubled), for images within :data:`KERNEL_SIGMAS` sigma. This equals
    hera_cal ``time_filter`` with enough mirrors (its own continuation of a
    second mirror differs).

    Parameters
    ----------
    times_s : numpy.ndarray
        Sample times, (n_time,), s, increasing.
    fwhm_s : float
        Full width at half maximum of the Gaussian, s.

    Returns
    -------
    numpy.ndarray
        (n_time, n_time) non-negative kernel, unnormalised.
    """
    t = np.asarray(times_s, dtype=float)
    if t.ndim != 1 or t.size < 1:
        raise ValueError(f"times_s must be a non-empty 1-D array, got shape {t.shape}")
    if not fwhm_s > 0:
        raise ValueError(f"fwhm_s must be positive, got {fwhm_s}")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise ValueError("times_s must be strictly increasing")
    sigma = float(fwhm_s) / (2 * np.sqrt(2 * np.log(2)))
    if t.size == 1:
        return np.ones((1, 1))
    period = 2 * (t[-1] - t[0])
    n_img = int(np.ceil(KERNEL_SIGMAS * sigma / period)) + 1
    shifts = period * np.arange(-n_img, n_img + 1)
    direct = t[None, :] + shifts[:, None]  # (image, n_time)
    mirror = (2 * t[0] - t)[None, :] + shifts[:, None]
    mirror[:, [0, -1]] = np.inf  # the end samples' reflections coincide with direct images
    images = np.concatenate([direct, mirror])  # (2 * n_shift, n_time)
    dt = t[:, None, None] - images[None, :, :]
    kern = np.exp(-0.5 * (dt / sigma) ** 2)
    kern[np.abs(dt) > KERNEL_SIGMAS * sigma] = 0.0
    return kern.sum(axis=1)


def smooth_gains_time(
    gains: np.ndarray, times_s: np.ndarray, *, fwhm_s: float, weights: np.ndarray | None = None
) -> np.ndarray:
    """Weighted Gaussian running average of gains over time, mirrored at the ends.

    ``out[i] = sum_j K_ij w_j g_j / sum_j K_ij w_j`` with ``K`` from
    :func:`time_kernel_matrix`, for every channel and antenna at once.

    Parameters
    ----------
    gains : numpy.ndarray
        Complex gains, (n_time, ...) (e.g. (n_time, n_freq, n_ant)), dimensionless.
    times_s : numpy.ndarray
        Sample times, (n_time,), s.
    fwhm_s : float
        FWHM of the Gaussian kernel, s (hera_cal's ``filter_scale``, 1800 s by default there).
    weights : numpy.ndarray, optional
        Non-negative weights broadcastable to ``gains``; 1 if omitted. No
        series (channel, antenna) may have all-zero weights.

    Returns
    -------
    numpy.ndarray
        Smoothed gains, same shape as ``gains``.
    """
    g = np.asarray(gains)
    if g.ndim < 1:
        raise ValueError("gains must have a leading time axis")
    n_time = g.shape[0]
    if np.asarray(times_s).shape != (n_time,):
        raise ValueError(f"times_s must have shape ({n_time},), got {np.asarray(times_s).shape}")
    kern = time_kernel_matrix(times_s, fwhm_s=fwhm_s)
    flat = g.reshape(n_time, -1)
    if weights is None:
        return ((kern / kern.sum(axis=1, keepdims=True)) @ flat).reshape(g.shape)
    try:
        w = np.broadcast_to(np.asarray(weights, dtype=float), g.shape).reshape(n_time, -1)
    except ValueError:
        raise ValueError(f"weights of shape {np.shape(weights)} do not broadcast to gains {g.shape}") from None
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("weights must be finite and non-negative")
    if np.any(~np.any(w > 0, axis=0)):
        raise ValueError("weights are all zero over time for some channel/antenna: nothing to average")
    return ((kern @ (w * flat)) / (kern @ w)).reshape(g.shape)


def smoothed_calibration(
    cal: xr.Dataset,
    freqs: np.ndarray | None = None,
    *,
    name: str,
    freq_scale_mhz: float,
    eigenval_cutoff: float,
    weights: np.ndarray | None = None,
) -> xr.Dataset:
    """A cal dataset with its gains smoothed over frequency (:func:`smooth_gains_freq`).

    Apply it to a cal file's ``gain``, whose degeneracies are already fixed
    to the truth: the smoothing then acts after that step.

    Parameters
    ----------
    cal : xarray.Dataset
        A calibration dataset with ``gain`` (freq, ant).
    freqs : numpy.ndarray, optional
        Channel frequencies, Hz; the ``freq`` coordinate of ``cal`` if omitted.
    name : str
        Name of the smoother (a key of config ``smoothing``), stored as attribute ``smoothing``.
    freq_scale_mhz, eigenval_cutoff : float
        As :func:`smooth_gains_freq`.
    weights : numpy.ndarray, optional
        Fit weights, (freq,) or (freq, ant); 1 if omitted.

    Returns
    -------
    xarray.Dataset
        A copy with ``gain`` (smoothed), ``gain_unsmoothed``, ``smooth_delay_s``
        (ant; s), ``smooth_weight`` ((freq,) or (freq, ant)) and attributes
        ``smoothing``, ``smooth_freq_scale_mhz``, ``smooth_eigenval_cutoff``,
        ``smooth_n_modes``; every other variable and attribute kept.
    """
    if "gain" not in cal or cal["gain"].dims != ("freq", "ant"):
        raise ValueError("cal must hold a variable 'gain' with dims ('freq', 'ant')")
    if "gain_unsmoothed" in cal:
        raise ValueError(f"cal is already smoothed (by {cal.attrs.get('smoothing', '?')!r})")
    if not isinstance(name, str) or not name:
        raise ValueError(f"the smoother's name must be a non-empty string, got {name!r}")
    if freqs is None:
        if "freq" not in cal.coords:
            raise ValueError("freqs not given and cal has no 'freq' coordinate")
        freqs = cal["freq"].values
    elif "freq" in cal.coords and not np.allclose(cal["freq"].values, freqs, rtol=1e-12, atol=0.0):
        raise ValueError("freqs differ from the 'freq' coordinate of cal")
    res = smooth_gains_freq(
        cal["gain"].values, freqs, freq_scale_mhz=freq_scale_mhz, eigenval_cutoff=eigenval_cutoff, weights=weights
    )
    out = cal.copy()
    raw_attrs = dict(cal["gain"].attrs)
    out["gain_unsmoothed"] = (
        ("freq", "ant"),
        cal["gain"].values,
        {**raw_attrs, "units": raw_attrs.get("units", "1"), "long_name": "gain solution before smoothing"},
    )
    smooth_long = f"gain solution smoothed over frequency (DPSS, {freq_scale_mhz:g} MHz, cutoff {eigenval_cutoff:g})"
    out["gain"] = (("freq", "ant"), res.gain, {**raw_attrs, "units": "1", "long_name": smooth_long})
    out["smooth_delay_s"] = (
        "ant",
        res.delay_s,
        {"units": "s", "long_name": "delay removed before the fit (on gain_unsmoothed * exp(-2 pi i nu tau))"},
    )
    w_dims = ("freq",) if res.weight.ndim == 1 else ("freq", "ant")
    out["smooth_weight"] = (w_dims, res.weight, {"units": "1", "long_name": "weights of the DPSS fit"})
    out.attrs.update(
        smoothing=name,
        smooth_freq_scale_mhz=float(freq_scale_mhz),
        smooth_eigenval_cutoff=float(eigenval_cutoff),
        smooth_n_modes=int(res.n_modes),
    )
    return out


def smooth_track_gains(
    gains: np.ndarray, freqs: np.ndarray, times_s: np.ndarray, smoother: Smoother | None
) -> np.ndarray:
    """A track's gain solutions smoothed as HERA does: over time (Gaussian), then over frequency (DPSS).

    Parameters
    ----------
    gains : numpy.ndarray
        Complex gain solutions, (n_time, n_freq, n_ant), degeneracies fixed.
    freqs : numpy.ndarray
        Channel frequencies, Hz.
    times_s : numpy.ndarray
        Snapshot times, s (:func:`snapshot_times_s`).
    smoother : nonred.settings.Smoother or None
        The smoother (its frequency part and/or ``time_fwhm_s``); None: the raw gains.

    Returns
    -------
    numpy.ndarray
        Smoothed gains, same shape: :func:`nonred.calibrate.smoothing.smooth_gains_time`
        with ``time_fwhm_s`` if given (the identity for one snapshot), then
        :func:`nonred.calibrate.smoothing.smooth_gains_freq` of each snapshot if the
        smoother has a frequency part.
    """
    g = np.asarray(gains)
    if g.ndim != 3:
        raise ValueError(f"gains must be (n_time, n_freq, n_ant), got shape {g.shape}")
    freq, fwhm = (None, None) if smoother is None else (smoother.freq_part, smoother.time_fwhm_s)
    out = g.astype(np.complex128, copy=True)
    if fwhm is not None and g.shape[0] > 1:
        out = smooth_gains_time(out, np.asarray(times_s, dtype=float), fwhm_s=fwhm)
    if freq is not None:
        for k in range(out.shape[0]):
            out[k] = smooth_gains_freq(out[k], freqs, **freq).gain
    return out

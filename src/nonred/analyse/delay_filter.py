"""DAYENU foreground delay filter (Ewall-Wice et al. 2021, MNRAS 500, 5195; arXiv:2004.11397).

DAYENU removes, per baseline, the delays ``|tau| < W`` with
``W = horizon * |b| / c + standoff`` by the linear filter

    R = (I + C / tol)^-1,   C_ij = sinc(2 W (nu_i - nu_j)),

(``sinc(x) = sin(pi x) / (pi x)``): the inverse of a foreground covariance
flat in ``|tau| < W`` plus a floor ``tol``, the form of hera_filters'
``dayenu_mat_inv`` (with ``filter_factors = [tol]``). ``C`` is diagonalised
by the DPSS of half-bandwidth ``NW = N dnu W``: ``C v_k = mu_k v_k`` with
``mu_k = lambda_k / (2 W dnu)`` (``lambda_k`` the concentration eigenvalue),
so that ``R v_k = v_k / (1 + mu_k / tol)``. Modes concentrated in the window
(``lambda_k ~ 1``) are suppressed by ``~ 2 W dnu tol`` in amplitude; a
spectrally smooth source inside the window leaks a little power into the
poorly concentrated modes (``lambda_k <~ tol``), which pass: its residual
power is below ``tol`` (measured: ~1e-3 tol, 1e-12 of the input for
``tol = 1e-9``; tests/test_delay_filter.py). A band-limited delay mode
outside the window passes unchanged: a Blackman-Harris-tapered tone 500 ns
beyond the edge changes by 2e-4 (rms) for 100 channels of 200 kHz. An
untapered tone does not: its sidelobes fall only as ``1 / (pi B dtau)``
(B the bandwidth) and their part inside the window is removed (7 % rms at
1 us beyond a 100 ns window in 20 MHz).

We build ``R`` from the eigen-decomposition of ``C`` (``numpy.linalg.eigh``)
rather than by inverting ``I + C / tol`` (condition ~ 1 / tol), which keeps
the suppressed components accurate. Flags: with 0/1 weights ``w`` the filter
is hera_filters' ``pinv((I + C / tol) * outer(w, w))``, i.e. DAYENU on the
unflagged channels and zero on the flagged ones.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.constants import c as SPEED_OF_LIGHT

__all__ = ["MATRIX_BATCH", "WIDTH_ROUND_S", "dayenu_filter", "filter_half_width", "filter_matrix"]

#: Filter half-widths are rounded to this (s, 1e-4 ns) before grouping baselines that share a filter (the
#: HERA core's 51,040 baselines give 244 widths). The output moves by up to ~3e-6 of a white-noise input
#: (tol 1e-9) for that change of width: the modes near the cutoff are that sensitive to it.
WIDTH_ROUND_S = 1.0e-13
#: Filter matrices built (eigen-decomposed) at once; bounds the temporaries to ~4 x 64 n_freq^2 floats.
MATRIX_BATCH = 64


def filter_half_width(bl_length_m: np.ndarray, *, horizon: float, standoff_ns: float) -> np.ndarray:
    """Half-width of the filtered delay range, ``horizon * |b| / c + standoff``, s.

    Parameters
    ----------
    bl_length_m : numpy.ndarray
        Baseline lengths, m (the absolute value is used).
    horizon : float
        Multiple of the horizon delay ``|b| / c`` (1 for the horizon), >= 0.
    standoff_ns : float
        Delay added beyond it, ns, >= 0.

    Returns
    -------
    numpy.ndarray
        Half-widths, s, same shape as ``bl_length_m``.
    """
    if not (np.isfinite(horizon) and horizon >= 0):
        raise ValueError(f"horizon must be a non-negative number, got {horizon}")
    if not (np.isfinite(standoff_ns) and standoff_ns >= 0):
        raise ValueError(f"standoff_ns must be a non-negative number, got {standoff_ns}")
    length = np.abs(np.asarray(bl_length_m, dtype=float))
    if not np.all(np.isfinite(length)):
        raise ValueError("bl_length_m must be finite")
    return float(horizon) * length / SPEED_OF_LIGHT + float(standoff_ns) * 1e-9


def _check(freqs, tol: float) -> np.ndarray:
    f = np.asarray(freqs, dtype=float)
    if f.ndim != 1 or f.size < 2 or not np.all(np.isfinite(f)):
        raise ValueError(f"freqs must be a finite 1-D array of at least 2 channels, got shape {f.shape}")
    if not 0 < tol < 1:
        raise ValueError(f"tol must lie in (0, 1), got {tol}")
    return f


def _mask(weights, n_freq: int, n_col: int | None = None) -> np.ndarray:
    """Boolean flags-off mask from 0/1 weights, (n_freq,) or (n_freq, n_col)."""
    shapes = [(n_freq,)] + ([] if n_col is None else [(n_freq, n_col)])
    if weights is None:
        return np.ones(n_freq, bool)
    w = np.asarray(weights, dtype=float)
    if w.shape not in shapes:
        raise ValueError(f"weights must have shape {' or '.join(map(str, shapes))}, got {w.shape}")
    if not np.all((w == 0) | (w == 1)):
        raise ValueError("DAYENU weights must be 0 (flagged) or 1 (used)")
    if np.any(~np.any(w > 0, axis=0)):
        raise ValueError("weights are all zero (every channel flagged) for some baseline: nothing to filter")
    return w > 0


@lru_cache(maxsize=16)  # a batch is <= 64 matrices of n_freq^2 floats (5 MB at 100 channels)
def _cached_matrices(freq_bytes: bytes, key_bytes: bytes, tol: float, mask_bytes: bytes) -> np.ndarray:
    """:func:`_matrices` of a batch of rounded half-width keys, kept for the next call with the same arguments.

    A study job filters many calibrations of the same baselines and channels:
    the eigendecompositions are done once. The arguments are the arrays'
    bytes (float64 frequencies, int64 keys in units of :data:`WIDTH_ROUND_S`,
    boolean channel mask), so that they can be hashed; the result is read-only.
    """
    freqs = np.frombuffer(freq_bytes, dtype=np.float64)
    keys = np.frombuffer(key_bytes, dtype=np.int64)
    mask = np.frombuffer(mask_bytes, dtype=bool)
    mats = _matrices(freqs, keys * WIDTH_ROUND_S, tol, mask)
    mats.flags.writeable = False
    return mats


def _matrices(freqs: np.ndarray, half_widths: np.ndarray, tol: float, mask: np.ndarray) -> np.ndarray:
    """DAYENU matrices (n_width, n_freq, n_freq) for the unflagged channels ``mask``, zero elsewhere."""
    f = freqs[mask]
    diff = f[:, None] - f[None, :]
    cov = np.sinc(2 * half_widths[:, None, None] * diff[None])
    mu, vec = np.linalg.eigh(cov)
    gain = 1.0 / (1.0 + np.clip(mu, 0.0, None) / tol)
    sub = (vec * gain[:, None, :]) @ vec.transpose(0, 2, 1)
    out = np.zeros((half_widths.size, freqs.size, freqs.size))
    idx = np.flatnonzero(mask)
    out[:, idx[:, None], idx[None, :]] = sub
    return out


def filter_matrix(
    freqs: np.ndarray, *, half_width_s: float, tol: float, weights: np.ndarray | None = None
) -> np.ndarray:
    """The DAYENU filter matrix that removes ``|tau| < half_width_s`` to ``tol``.

    Parameters
    ----------
    freqs : numpy.ndarray
        Channel frequencies, (n_freq,), Hz (need not be uniform).
    half_width_s : float
        Half-width of the removed delay range, s, >= 0.
    tol : float
        Tolerance (hera_filters' filter factor), in (0, 1).
    weights : numpy.ndarray, optional
        0/1 channel flags-off weights, (n_freq,); all 1 if omitted.

    Returns
    -------
    numpy.ndarray
        (n_freq, n_freq) real matrix ``R``; the filtered data are ``R @ vis``.
    """
    f = _check(freqs, tol)
    if not (np.isfinite(half_width_s) and half_width_s >= 0):
        raise ValueError(f"half_width_s must be a non-negative number, got {half_width_s}")
    return _matrices(f, np.array([float(half_width_s)]), float(tol), _mask(weights, f.size))[0]


def dayenu_filter(
    vis: np.ndarray,
    freqs: np.ndarray,
    bl_length_m: np.ndarray,
    *,
    horizon: float,
    standoff_ns: float,
    tol: float,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """Remove, per baseline, the delays ``|tau| < horizon |b| / c + standoff`` by DAYENU.

    Baselines whose half-widths agree after rounding to :data:`WIDTH_ROUND_S`
    (and whose weights agree) share one filter matrix, applied to all of them
    with one matrix product.

    Parameters
    ----------
    vis : numpy.ndarray
        Visibilities, (n_freq, n_bl), any units (kept).
    freqs : numpy.ndarray
        Channel frequencies, (n_freq,), Hz.
    bl_length_m : numpy.ndarray
        Baseline lengths, (n_bl,), m.
    horizon, standoff_ns : float
        As :func:`filter_half_width`.
    tol : float
        Tolerance, in (0, 1) (e.g. 1e-9).
    weights : numpy.ndarray, optional
        0/1 flags-off weights, (n_freq,) or (n_freq, n_bl); flagged channels come out zero.

    Returns
    -------
    numpy.ndarray
        Filtered visibilities, (n_freq, n_bl), complex.
    """
    v = np.asarray(vis)
    if v.ndim != 2:
        raise ValueError(f"vis must be (n_freq, n_bl), got shape {v.shape}")
    n_freq, n_bl = v.shape
    f = _check(freqs, tol)
    if f.size != n_freq:
        raise ValueError(f"freqs must have shape ({n_freq},), got {f.shape}")
    length = np.asarray(bl_length_m, dtype=float)
    if length.shape != (n_bl,):
        raise ValueError(f"bl_length_m must have shape ({n_bl},), got {length.shape}")
    width = filter_half_width(length, horizon=horizon, standoff_ns=standoff_ns)
    mask = _mask(weights, n_freq, n_bl)
    width_key = np.round(width / WIDTH_ROUND_S).astype(np.int64)
    if mask.ndim == 1:
        masks, mask_of = mask[None, :], np.zeros(n_bl, int)
    else:
        masks, mask_of = np.unique(mask.T, axis=0, return_inverse=True)
        mask_of = mask_of.reshape(-1)
    data = np.ascontiguousarray(v, dtype=np.complex128)
    out = np.empty_like(data)
    for m, pattern in enumerate(masks):
        in_mask = np.flatnonzero(mask_of == m)
        keys, which = np.unique(width_key[in_mask], return_inverse=True)
        order = np.argsort(which, kind="stable")
        bounds = np.searchsorted(which[order], np.arange(keys.size + 1))
        for start in range(0, keys.size, MATRIX_BATCH):
            stop = min(start + MATRIX_BATCH, keys.size)
            mats = _cached_matrices(
                np.asarray(f, dtype=np.float64).tobytes(),
                np.asarray(keys[start:stop], dtype=np.int64).tobytes(),
                float(tol),
                np.asarray(pattern, dtype=bool).tobytes(),
            )
            for u in range(start, stop):
                cols = in_mask[order[bounds[u] : bounds[u + 1]]]
                block = np.ascontiguousarray(data[:, cols])
                # a real matrix on the real and imaginary parts at once
                out[:, cols] = (mats[u - start] @ block.view(np.float64)).view(np.complex128)
    return out

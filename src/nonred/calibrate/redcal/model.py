"""Model and calibrated visibilities."""

from __future__ import annotations

import numpy as np

from nonred.calibrate.redcal._arrays import baseline_arrays
from nonred.instrument.gains import apply_gains


def model_visibilities(gain, vis, *, ant1, ant2, bl_group, bl_sign=None) -> np.ndarray:
    """Model ``g_i conj(g_j) V_g`` (``conj(V_g)`` for ``bl_sign = -1``) per baseline.

    The gains are applied by :func:`nonred.instrument.gains.apply_gains`, as in the simulator.

    Parameters
    ----------
    gain : array_like, shape (n_freq, n_ant)
    vis : array_like, shape (n_freq, n_group)
    ant1, ant2, bl_group : array_like of int, shape (n_bl,)
    bl_sign : array_like of int, shape (n_bl,), optional
        Orientation of each baseline (default all +1).

    Returns
    -------
    ndarray, shape (n_freq, n_bl), complex
    """
    g = np.atleast_2d(np.asarray(gain, dtype=np.complex128))
    v = np.atleast_2d(np.asarray(vis, dtype=np.complex128))
    a1, a2, grp, sgn, _, _ = baseline_arrays(ant1, ant2, bl_group, bl_sign, g.shape[1], v.shape[1])
    if g.shape[0] != v.shape[0]:
        raise ValueError(f"gain and vis have different numbers of channels: {g.shape[0]} and {v.shape[0]}")
    vg = v[:, grp]
    vg = np.where(sgn < 0, np.conj(vg), vg)
    return apply_gains(vg, g, a1, a2)


def calibrated_visibilities(vis_obs, gain, ant1, ant2) -> np.ndarray:
    """Calibrate data with gains: ``V_obs / (g_i conj(g_j))``.

    Parameters
    ----------
    vis_obs : array_like, shape (n_freq, n_bl)
    gain : array_like, shape (n_freq, n_ant)
    ant1, ant2 : array_like of int, shape (n_bl,)

    Returns
    -------
    ndarray, shape (n_freq, n_bl), complex
    """
    v = np.atleast_2d(np.asarray(vis_obs, dtype=np.complex128))
    g = np.atleast_2d(np.asarray(gain, dtype=np.complex128))
    a1 = np.asarray(ant1, dtype=np.int64)
    a2 = np.asarray(ant2, dtype=np.int64)
    if v.shape[0] != g.shape[0] or v.shape[1] != a1.size or a1.shape != a2.shape:
        raise ValueError(f"inconsistent shapes: vis_obs {v.shape}, gain {g.shape}, ant1 {a1.shape}, ant2 {a2.shape}")
    if np.any(g[:, np.unique(np.concatenate([a1, a2]))] == 0):
        raise ValueError("a gain is zero; cannot calibrate")
    inv = 1.0 / np.where(g == 0, 1.0, g)  # per antenna: two gathers and products instead of a division
    out = np.empty(v.shape, dtype=np.complex128)
    for c in range(v.shape[0]):  # a channel at a time: no full-size temporaries
        np.multiply(np.take(inv[c], a1), np.take(np.conj(inv[c]), a2), out=out[c])
        out[c] *= v[c]
    return out

"""Input checking, orientation and scatter-add helpers shared by the solvers."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

#: Memory budget (bytes) for the per-chunk work arrays when ``chunk`` is None.
CHUNK_BYTES = 256 * 2**20


def _check_integer_1d(name: str, arr: np.ndarray) -> None:
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer) and not np.all(arr == np.round(arr)):
        raise ValueError(f"{name} must hold integers")


def baseline_arrays(ant1, ant2, bl_group, bl_sign, n_ant: int | None, n_group: int | None):
    """Validate the baseline description.

    Returns
    -------
    a1, a2, grp, sgn : ndarray of int64, shape (n_bl,)
    n_ant, n_group : int
        As given, or one more than the largest index.
    """
    a1, a2, grp = np.asarray(ant1), np.asarray(ant2), np.asarray(bl_group)
    sgn = np.ones(a1.shape, dtype=np.int64) if bl_sign is None else np.asarray(bl_sign)
    for name, arr in (("ant1", a1), ("ant2", a2), ("bl_group", grp), ("bl_sign", sgn)):
        _check_integer_1d(name, arr)
    if not (a1.size == a2.size == grp.size == sgn.size):
        raise ValueError(
            "ant1, ant2, bl_group and bl_sign must have equal lengths, got "
            f"{a1.size}, {a2.size}, {grp.size}, {sgn.size}"
        )
    a1, a2, grp, sgn = (x.astype(np.int64) for x in (a1, a2, grp, sgn))
    if np.any((sgn != 1) & (sgn != -1)):
        raise ValueError("bl_sign must be +1 or -1")
    if np.any(a1 == a2):
        raise ValueError("a baseline joins an antenna to itself (ant1 == ant2)")
    if a1.size and min(a1.min(), a2.min(), grp.min()) < 0:
        raise ValueError("antenna and group indices must be non-negative")
    if n_ant is None:
        n_ant = int(max(a1.max(), a2.max())) + 1 if a1.size else 0
    if n_group is None:
        n_group = int(grp.max()) + 1 if grp.size else 0
    if a1.size and max(a1.max(), a2.max()) >= n_ant:
        raise ValueError(f"an antenna index exceeds n_ant - 1 = {n_ant - 1}")
    if grp.size and grp.max() >= n_group:
        raise ValueError(f"a group index exceeds n_group - 1 = {n_group - 1}")
    return a1, a2, grp, sgn, int(n_ant), int(n_group)


def as_vis(vis_obs, n_bl: int) -> np.ndarray:
    """Observed visibilities as a finite complex array of shape (n_freq, n_bl)."""
    v = np.asarray(vis_obs)
    if v.ndim == 1:
        v = v[None, :]
    if v.ndim != 2 or v.shape[1] != n_bl:
        raise ValueError(f"vis_obs must have shape (n_freq, n_bl={n_bl}), got {np.shape(vis_obs)}")
    if not np.all(np.isfinite(v)):
        raise ValueError("vis_obs contains non-finite values")
    return v.astype(np.complex128, copy=False)


def as_weights(weights, n_freq: int, n_bl: int) -> np.ndarray:
    """Weights as an array broadcastable to (n_freq, n_bl): shape (1|n_freq, n_bl)."""
    if weights is None:
        return np.ones((1, n_bl))
    w = np.asarray(weights, dtype=float)
    if w.ndim == 1:
        w = w[None, :]
    if w.ndim != 2 or w.shape[1] != n_bl or w.shape[0] not in (1, n_freq):
        raise ValueError(
            f"weights must have shape (n_bl={n_bl},) or (n_freq={n_freq}, n_bl={n_bl}), got {np.shape(weights)}"
        )
    if not np.all(np.isfinite(w)):
        raise ValueError("weights must be finite")
    if np.any(w < 0):
        raise ValueError("weights must be non-negative")
    return w


def rows_of(w: np.ndarray, sl: slice, shape: tuple[int, int]) -> np.ndarray:
    """Return rows ``sl`` of weights of shape (1|n_freq, n_bl) as a contiguous (n_rows, n_bl) array."""
    part = w if w.shape[0] == 1 else w[sl]
    return np.ascontiguousarray(np.broadcast_to(part, shape))


def orient(vis: np.ndarray, a1: np.ndarray, a2: np.ndarray, sgn: np.ndarray, *, copy: bool = True):
    """Turn every baseline into an ``s = +1`` one (conjugate data, swap antennas).

    With ``copy=False`` the data of flipped baselines are conjugated in place.
    """
    flip = sgn < 0
    if not flip.any():
        return vis, a1, a2
    d = vis.copy() if copy else vis
    d[:, flip] = np.conj(d[:, flip])
    return d, np.where(flip, a2, a1), np.where(flip, a1, a2)


def bincount_rows(idx: np.ndarray, weights: np.ndarray, size: int) -> np.ndarray:
    """Row-wise ``bincount``: ``out[c, k] = sum(weights[c, idx == k])``."""
    n_row = weights.shape[0]
    flat = (np.arange(n_row)[:, None] * size + idx[None, :]).ravel()
    return np.bincount(flat, weights=weights.ravel(), minlength=n_row * size).reshape(n_row, size)


def chunks(n_freq: int, chunk: int | None, per_channel_bytes: float) -> Iterator[slice]:
    """Slices of at most ``chunk`` channels (default: as many as fit in :data:`CHUNK_BYTES`)."""
    if chunk is None:
        chunk = int(max(1, min(n_freq, CHUNK_BYTES // max(per_channel_bytes, 1))))
    if chunk < 1:
        raise ValueError(f"chunk must be a positive number of channels, got {chunk}")
    for start in range(0, n_freq, chunk):
        yield slice(start, min(start + chunk, n_freq))

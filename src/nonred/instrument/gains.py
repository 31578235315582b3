"""The antenna gains' action on visibilities: ``V_obs = g_i conj(g_j) V`` (Eq. 5 of Orosz et al. 2019).

One function, used both where the simulator corrupts the true visibilities
(:func:`nonred.simulate.visibilities.simulate_scenario`) and where redundant
calibration forms its model (:func:`nonred.calibrate.redcal.model.model_visibilities`),
so the two apply the gains with the same products in the same order. It
needs numpy only, so neither side imports the other.
"""

from __future__ import annotations

import numpy as np

__all__ = ["apply_gains"]


def apply_gains(vis: np.ndarray, gains: np.ndarray, ant1: np.ndarray, ant2: np.ndarray) -> np.ndarray:
    """Corrupt visibilities with antenna gains, ``V_obs = g_i conj(g_j) V``.

    Parameters
    ----------
    vis : ndarray, shape (n_freq, n_bl)
        The visibility of each baseline (for a redundant model, each group's
        oriented to the baseline).
    gains : ndarray, shape (n_freq, n_ant)
    ant1, ant2 : ndarray of int, shape (n_bl,)
        The antennas ``i`` and ``j`` of each baseline.

    Returns
    -------
    ndarray, shape (n_freq, n_bl), complex128
        ``(g_i conj(g_j)) V``, the gain product formed first.

    Raises
    ------
    ValueError
        If the shapes disagree or an antenna index is out of range.
    """
    vis = np.asarray(vis)
    gains = np.asarray(gains)
    ant1 = np.asarray(ant1)
    ant2 = np.asarray(ant2)
    if vis.ndim != 2 or gains.ndim != 2 or vis.shape[0] != gains.shape[0]:
        raise ValueError(
            f"vis (n_freq, n_bl) and gains (n_freq, n_ant) must share n_freq; got {vis.shape} and {gains.shape}"
        )
    if ant1.shape != (vis.shape[1],) or ant2.shape != (vis.shape[1],):
        raise ValueError(f"ant1 and ant2 must have shape ({vis.shape[1]},), got {ant1.shape} and {ant2.shape}")
    if ant1.size and (min(ant1.min(), ant2.min()) < 0 or max(ant1.max(), ant2.max()) >= gains.shape[1]):
        raise ValueError(f"antenna indices must lie in [0, {gains.shape[1]})")
    out = gains[:, ant1].astype(np.complex128)  # a fresh array, multiplied in place
    out *= np.conj(gains[:, ant2])
    out *= vis
    return out

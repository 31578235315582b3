"""Baseline weightings for redundant calibration: uniform, binary cutoffs, Gaussian.

Orosz et al. (2019) weight each baseline 1 inside a length cutoff and 0
outside (their Sec. 3); the idea came from the Gaussian down-weighting of
long baselines proposed by Ewall-Wice et al. (2017). Both are written here
as per-baseline weights ``w_b`` that multiply the chi^2 terms of lincal:

- ``nocut``: ``w_b = 1`` for every baseline;
- ``cut{X}``: ``w_b = 1`` if ``|b| <= X sep`` (inclusive), else 0;
- ``gauss{X}``: ``w_b = exp(-|b|^2 / (2 (X sep)^2))`` on every baseline.

With thermal noise every weight is divided by the noise variance of the
data, so that a chi^2 with weights is the noise-weighted one for
``nocut``. Gaussian weights below :data:`MIN_WEIGHT` (relative to the
largest) are set to zero: such baselines change the solution by less than
lincal's tolerance, and dropping them keeps the normal equations well
conditioned.

A Gaussian of width X tends to the unweighted solution as X grows; as X
shrinks towards the scale of the minimum calibratable set (2.31 sep for a
split hexagon) it approaches the binary short-baseline solution. Much
narrower ones (X < 1) weight the shortest groups far above every other
and give a solution of their own (tests/test_weighting.py).
"""

from __future__ import annotations

import numpy as np

from nonred.instrument.layout import Layout
from nonred.names import parse_weighting

__all__ = ["MIN_WEIGHT", "gaussian_weights", "solve_weights"]

#: Relative weight below which a Gaussian-weighted baseline is dropped.
MIN_WEIGHT = 1.0e-12


def gaussian_weights(bl_length: np.ndarray, *, width_m: float) -> np.ndarray:
    """Gaussian weights ``exp(-|b|^2 / (2 width^2))`` of baseline lengths (m)."""
    if not width_m > 0:
        raise ValueError(f"the Gaussian width must be positive, got {width_m}")
    length = np.asarray(bl_length, dtype=float)
    weights = np.exp(-0.5 * (length / float(width_m)) ** 2)
    return np.where(weights >= MIN_WEIGHT * weights.max(initial=0.0), weights, 0.0)


def solve_weights(layout: Layout, cut: str, *, noise_std: float = 0.0) -> tuple[float | None, np.ndarray]:
    """The cutoff and per-baseline weights that calibrate a scenario with weighting ``cut``.

    The cutoff is not applied here: :func:`nonred.calibrate.redcal.calibrate` applies
    it (once) to the weights returned, and records the product as the cal
    file's ``bl_weight``.

    Parameters
    ----------
    layout : Layout
    cut : str
        ``nocut``, ``cut{X}`` or ``gauss{X}`` (X in multiples of ``layout.sep``;
        :func:`nonred.names.parse_weighting`).
    noise_std : float
        Noise of each real component of the data, Jy; if positive, the
        weights are divided by its square (inverse noise variance).

    Returns
    -------
    cutoff : float or None
        The binary cutoff X of ``cut{X}`` (``None`` for ``nocut`` and
        ``gauss``), for :func:`nonred.calibrate.redcal.calibrate`, which masks the
        weights with it and checks it against the minimum calibratable one.
    weights : ndarray, shape (n_bl,)
        The weights before the cutoff: the Gaussian weights or ones, over
        the noise variance.
    """
    kind, scale = parse_weighting(cut)
    if noise_std < 0:
        raise ValueError(f"noise_std must be non-negative, got {noise_std}")
    if kind == "gaussian":
        weights = gaussian_weights(layout.bl_length, width_m=scale * layout.sep)
    else:
        weights = np.ones(layout.n_bl)
    if noise_std > 0:
        weights = weights / noise_std**2
    return (scale if kind == "binary" else None), weights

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

A weighting is read from its name once, into a :class:`Weighting`, which
builds the finished per-baseline weights (the Gaussian or ones, over the
noise variance, zero outside a binary cutoff) and carries the cutoff that
:func:`nonred.calibrate.redcal.calibration.calibrate` checks against the minimum
calibratable one. Nothing downstream parses the name or applies the cutoff again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nonred.instrument.layout import Layout, cutoff_group_mask
from nonred.names import WEIGHTING_KINDS, ConfigError, as_cutoff, format_cut, parse_weighting

__all__ = ["MIN_WEIGHT", "KINDS", "Weighting", "gaussian_weights"]

#: Relative weight below which a Gaussian-weighted baseline is dropped.
MIN_WEIGHT = 1.0e-12

#: The kinds of weighting.
KINDS = ("uniform", *WEIGHTING_KINDS.values())


def gaussian_weights(bl_length: np.ndarray, *, width_m: float) -> np.ndarray:
    """Gaussian weights ``exp(-|b|^2 / (2 width^2))`` of baseline lengths (m)."""
    if not width_m > 0:
        raise ValueError(f"the Gaussian width must be positive, got {width_m}")
    length = np.asarray(bl_length, dtype=float)
    weights = np.exp(-0.5 * (length / float(width_m)) ** 2)
    return np.where(weights >= MIN_WEIGHT * weights.max(initial=0.0), weights, 0.0)


@dataclass(frozen=True)
class Weighting:
    """A baseline weighting of redundant calibration, read once from its name.

    Build it with :meth:`from_name` (a ``{cut}`` wildcard) or :meth:`binary`
    (a cutoff given as a number, e.g. the minimum calibratable one).

    Attributes
    ----------
    name : str
        The ``{cut}`` wildcard (``nocut``, ``cut{X}``, ``gauss{X}``). For a
        binary cutoff that needs more digits than a name allows (built by
        :meth:`binary`), ``cut`` followed by the cutoff's shortest decimal:
        a label, not a wildcard.
    kind : {"uniform", "binary", "gaussian"}
    scale : float or None
        X, in multiples of the array's separation: the cutoff of ``binary``,
        the width of ``gaussian``; None for ``uniform``.
    """

    name: str
    kind: str
    scale: float | None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"weighting kind must be one of {KINDS}, got {self.kind!r}")
        if (self.scale is None) != (self.kind == "uniform"):
            need = "has no" if self.kind == "uniform" else "needs a"
            raise ValueError(f"weighting {self.name!r}: a {self.kind} weighting {need} scale")
        if self.scale is not None and not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"weighting {self.name!r}: the scale must be a positive number, got {self.scale!r}")

    @classmethod
    def from_name(cls, name: str) -> Weighting:
        """Read a ``{cut}`` wildcard (:func:`nonred.names.parse_weighting`).

        Raises
        ------
        ConfigError
            If ``name`` is none of ``nocut``, ``cut{X}``, ``gauss{X}``.
        """
        parsed = parse_weighting(name)
        return cls(name=parsed.name, kind=parsed.kind, scale=parsed.scale)

    @classmethod
    def binary(cls, cutoff: float | str | None) -> Weighting:
        """A binary cutoff given any way :func:`nonred.names.as_cutoff` reads one (None: no cutoff).

        Raises
        ------
        ConfigError
            For anything :func:`nonred.names.as_cutoff` refuses.
        """
        cut = as_cutoff(cutoff)
        if cut is None:
            return cls.from_name(format_cut(None))
        try:
            name = format_cut(cut)
        except ConfigError:  # more digits than a name allows (a computed cutoff): a label only
            name = "cut" + np.format_float_positional(cut, trim="-")
        return cls(name=name, kind="binary", scale=cut)

    @property
    def cutoff(self) -> float | None:
        """The binary cutoff X (None for ``nocut`` and the Gaussians), checked against the minimum calibratable one."""
        return self.scale if self.kind == "binary" else None

    def baseline_weights(self, layout: Layout, *, noise_std: float = 0.0) -> np.ndarray:
        """The finished per-baseline weights of the solve for a layout.

        Parameters
        ----------
        layout : Layout
        noise_std : float
            Noise of each real component of the data, Jy; if positive, the
            weights are divided by its square (inverse noise variance).

        Returns
        -------
        ndarray, shape (n_bl,)
            The Gaussian weights (``gaussian``) or ones, over the noise
            variance, times the cutoff mask (zero outside a ``binary``
            cutoff, inclusive at X sep): exactly the ``bl_weight`` that
            :func:`nonred.calibrate.redcal.calibration.calibrate` solves with and records.

        Raises
        ------
        ValueError
            If ``noise_std`` is negative.
        """
        if noise_std < 0:
            raise ValueError(f"noise_std must be non-negative, got {noise_std}")
        if self.kind == "gaussian":
            weights = gaussian_weights(layout.bl_length, width_m=self.scale * layout.sep)
        else:
            weights = np.ones(layout.n_bl)
        if noise_std > 0:
            weights = weights / noise_std**2
        return weights * self.mask(layout)

    def mask(self, layout: Layout) -> np.ndarray:
        """1 for the baselines inside the cutoff (every one without a cutoff), 0 outside: float, shape (n_bl,)."""
        return cutoff_group_mask(layout, self.cutoff)[layout.bl_group].astype(float)

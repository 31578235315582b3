"""What redundant calibration needs from the layout and the weighting only, built once and reused.

A time track calibrates the same layout with the same weighting many
times (one call per time, or per data set), and a study calibrates each
layout with a dozen weightings. Everything that depends only on the
baselines, the nominal positions and *which* baselines have non-zero
weight is therefore gathered in a :class:`RedcalPlan`, built once and
passed to :func:`nonred.calibrate.redcal.lincal.lincal`, :func:`nonred.calibrate.redcal.logcal.logcal` and
:func:`nonred.calibrate.redcal.calibration.calibrate`:

- the validated baseline arrays;
- the baselines kept by lincal (non-zero weight in some channel), ordered
  by group, their orientation, their groups and the solver's index
  structures (:class:`nonred.calibrate.redcal.linsys.BaselinePlan`);
- the orthonormal bases of the degenerate directions (an SVD of the
  positions);
- the check that every antenna is on a weighted baseline;
- for :func:`calibrate`, the rank test that the weighting's cutoff leaves
  only the degeneracies (:func:`check_cutoff`) and the group-averaging matrix.

The weight *values* may change from call to call (noise weights of each
time, say): only the set of baselines with non-zero weight is fixed, and
every call checks that its weights have that support. Results with a plan
are identical, bit for bit, to those without one (the same arrays are
built either way). :func:`calibrate` without a plan keeps the last few
plans it built (:data:`PLAN_CACHE_SIZE`), keyed on the layout's arrays,
the weighting's cutoff and the weights' support, so a caller that loops over a track
shares them without changing its code.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.sparse

from nonred.calibrate.redcal._arrays import as_weights, baseline_arrays, bincount_rows
from nonred.calibrate.redcal.linsys import BaselinePlan, null_bases
from nonred.calibrate.weighting import Weighting
from nonred.instrument.layout import GROUP_TOL, Layout, cutoff_group_mask, degeneracy_rank_ok, minimum_cutoff

#: Plans kept by :func:`calibration_plan` when :func:`calibrate` is called without one.
PLAN_CACHE_SIZE = 8


@dataclass(frozen=True, eq=False)
class RedcalPlan:
    """The layout- and weighting-dependent part of redundant calibration, built once.

    Build it with :meth:`build` (arrays, as :func:`nonred.calibrate.redcal.lincal.lincal`
    takes them) or :func:`calibration_plan` (a layout and a weighting, as
    :func:`nonred.calibrate.redcal.calibration.calibrate` takes them); treat it as read-only.

    Attributes
    ----------
    ant1, ant2, bl_group, bl_sign : ndarray of int64, shape (n_bl,)
        The validated baselines.
    antpos : ndarray, shape (n_ant, 3)
        Nominal positions (naming the phase-gradient degeneracies).
    n_ant, n_group, n_bl : int
    support : ndarray of bool, shape (n_bl,)
        Baselines with non-zero weight in some channel: the weighting the
        plan is for. Weights passed with the plan must have exactly this
        support (:meth:`check_weights`).
    keep : ndarray of int64, shape (n_kept,)
        ``flatnonzero(support)``, ordered by group (stable): the baselines
        lincal uses, in its order.
    flip : ndarray of bool, shape (n_kept,)
        Kept baselines with ``bl_sign = -1`` (conjugated, antennas swapped).
    used_groups : ndarray of int64, shape (n_used,)
        Groups with a kept baseline, ascending.
    baselines : BaselinePlan
        lincal's index structures for the kept, oriented baselines.
    bases : tuple of ndarray
        :func:`nonred.calibrate.redcal.linsys.null_bases` of ``antpos``.
    coverage_ok : bool
        Every antenna is on a kept baseline. (With per-channel weights each
        call still checks every channel.)
    """

    ant1: np.ndarray
    ant2: np.ndarray
    bl_group: np.ndarray
    bl_sign: np.ndarray
    antpos: np.ndarray
    n_ant: int
    n_group: int
    n_bl: int
    support: np.ndarray
    keep: np.ndarray
    flip: np.ndarray
    used_groups: np.ndarray
    baselines: BaselinePlan
    bases: tuple[np.ndarray, np.ndarray]
    coverage_ok: bool

    @classmethod
    def build(cls, *, ant1, ant2, bl_group, bl_sign=None, antpos, n_group: int | None = None, weights=None):
        """Plan for these baselines and the support of ``weights``.

        Parameters
        ----------
        ant1, ant2, bl_group, bl_sign : array_like of int, shape (n_bl,)
            As for :func:`nonred.calibrate.redcal.lincal.lincal`.
        antpos : array_like, shape (n_ant, 3)
            Nominal positions; ``n_ant`` is taken from it.
        n_group : int, optional
            Number of groups (default: one more than the largest index).
        weights : array_like, shape (n_bl,) or (n_freq, n_bl), optional
            Any weights with the support the plan is for (default: every
            baseline). Only ``weights > 0`` matters.

        Returns
        -------
        RedcalPlan

        Raises
        ------
        ValueError
            On inconsistent baselines or positions, negative weights, or an
            antenna on no baseline of non-zero weight.
        """
        pos = np.asarray(antpos, dtype=float)
        if pos.ndim != 2 or pos.shape[1] not in (2, 3):
            raise ValueError(f"antpos must have shape (n_ant, 3), got {pos.shape}")
        a1, a2, grp, sgn, n_ant, n_group = baseline_arrays(ant1, ant2, bl_group, bl_sign, pos.shape[0], n_group)
        w = as_weights(weights, 1, a1.size) if weights is None or np.ndim(weights) == 1 else np.asarray(weights)
        if w.ndim != 2 or w.shape[1] != a1.size:
            raise ValueError(f"weights must have shape (n_bl={a1.size},) or (n_freq, n_bl), got {np.shape(weights)}")
        if np.any(w < 0):
            raise ValueError("weights must be non-negative")
        support = np.any(w > 0, axis=0)
        keep = np.flatnonzero(support)
        keep = keep[np.argsort(grp[keep], kind="stable")]  # group-contiguous: streaming group sums
        flip = sgn[keep] < 0
        a = np.where(flip, a2[keep], a1[keep])
        b = np.where(flip, a1[keep], a2[keep])
        used_groups, local = np.unique(grp[keep], return_inverse=True)
        _check_coverage(a, b, support[keep][None, :].astype(float), n_ant)
        return cls(
            ant1=a1,
            ant2=a2,
            bl_group=grp,
            bl_sign=sgn,
            antpos=pos,
            n_ant=n_ant,
            n_group=n_group,
            n_bl=int(a1.size),
            support=support,
            keep=keep,
            flip=flip,
            used_groups=used_groups,
            baselines=BaselinePlan.build(a, b, local.ravel(), n_ant, used_groups.size),
            bases=null_bases(pos),
            coverage_ok=True,
        )

    def check_weights(self, w: np.ndarray) -> None:
        """Refuse weights (shape (1|n_freq, n_bl)) whose support is not the plan's.

        Raises
        ------
        ValueError
            If some baseline has non-zero weight where the plan has none or
            is zero in every channel where the plan expects weight.
        """
        if w.shape[-1] != self.n_bl:
            raise ValueError(f"the plan is for {self.n_bl} baselines, the weights have {w.shape[-1]}")
        support = np.any(w > 0, axis=0)
        if not np.array_equal(support, self.support):
            n_diff = int(np.count_nonzero(support != self.support))
            raise ValueError(
                f"the weights' support differs from the plan's on {n_diff} baseline(s): "
                "build a plan for this weighting (RedcalPlan.build or calibration_plan)"
            )

    def check_baselines(self, ant1, ant2, bl_group, bl_sign, n_ant: int, n_group: int) -> None:
        """Refuse a plan built for other baselines than those of the call."""
        same = (
            self.n_ant == n_ant
            and self.n_group == n_group
            and np.asarray(ant1).shape == self.ant1.shape
            and np.array_equal(np.asarray(ant1), self.ant1)
            and np.array_equal(np.asarray(ant2), self.ant2)
            and np.array_equal(np.asarray(bl_group), self.bl_group)
            and (bl_sign is None and np.all(self.bl_sign == 1) or np.array_equal(np.asarray(bl_sign), self.bl_sign))
        )
        if not same:
            raise ValueError("the plan was built for other baselines (ant1, ant2, bl_group, bl_sign, n_ant or n_group)")


def _check_coverage(a: np.ndarray, b: np.ndarray, w: np.ndarray, n_ant: int) -> None:
    """Every antenna must be on a weighted baseline in every channel (rows of ``w``)."""
    cover = bincount_rows(a, w, n_ant) + bincount_rows(b, w, n_ant)
    lonely = np.flatnonzero(np.any(cover <= 0, axis=0))
    if lonely.size:
        raise ValueError(
            f"antenna(s) {lonely[:10].tolist()} have no baseline of non-zero weight "
            "(in at least one channel); their gains cannot be solved"
        )


@dataclass(frozen=True, eq=False)
class CalibrationPlan:
    """A :class:`RedcalPlan` for :func:`~nonred.calibrate.redcal.calibration.calibrate`: layout, weighting, support.

    Attributes
    ----------
    redcal : RedcalPlan
        For the solve (the support of the weighting's finished weights).
    cutoff : float or None
        The weighting's binary cutoff in multiples of ``sep`` (``None``:
        none), already checked against the minimum calibratable one.
    to_group : scipy.sparse.csr_matrix, shape (n_group, n_bl), complex
        Sums the baselines of each group (for the group averages).
    group_count : ndarray of int, shape (n_group,)
        Baselines per group (at least 1).
    layout_key : str
        Digest of the layout's baselines and positions.
    """

    redcal: RedcalPlan
    cutoff: float | None
    to_group: scipy.sparse.csr_matrix
    group_count: np.ndarray
    layout_key: str


def layout_key(layout: Layout) -> str:
    """Digest of what a plan takes from a layout: baselines, groups, signs, positions, ``sep``."""
    h = hashlib.sha1()
    for arr in (layout.ant1, layout.ant2, layout.bl_group, layout.bl_sign, layout.antpos):
        x = np.ascontiguousarray(arr)
        h.update(str((x.dtype.str, x.shape)).encode())
        h.update(x.tobytes())
    h.update(repr((float(layout.sep), int(layout.n_group))).encode())
    return h.hexdigest()


def check_cutoff(layout: Layout, cutoff: float | None) -> None:
    """Refuse a binary cutoff below the minimum calibratable one.

    One rank test at the cutoff decides (a longer cutoff never adds a
    degeneracy); the minimum itself is searched only for the message.

    Raises
    ------
    ValueError
        If ``cutoff`` (in multiples of ``layout.sep``; None: none) leaves more than the four degeneracies.
    """
    if cutoff is None or degeneracy_rank_ok(layout, cutoff_group_mask(layout, cutoff)):
        return
    minimum = minimum_cutoff(layout)
    if cutoff < minimum - GROUP_TOL:
        raise ValueError(
            f"cutoff {cutoff:g} x sep is below the minimum calibratable cutoff "
            f"{minimum:.6g} x sep = {minimum * layout.sep:.6g} m (more baselines are "
            "needed to leave only the four degeneracies)"
        )


_CACHE: OrderedDict[tuple, CalibrationPlan] = OrderedDict()


def calibration_plan(layout: Layout, weighting: Weighting, weights=None, *, cache: bool = True) -> CalibrationPlan:
    """The plan of :func:`~nonred.calibrate.redcal.calibration.calibrate` for a layout, a weighting and its support.

    Parameters
    ----------
    layout : Layout
    weighting : Weighting
        Its cutoff is checked against the minimum calibratable one.
    weights : array_like, shape (n_bl,) or (n_freq, n_bl), optional
        The finished weights the plan is for (default:
        ``weighting.baseline_weights(layout)``). Only ``weights > 0``
        matters; it must be zero outside the weighting's cutoff.
    cache : bool
        Look the plan up in, and store it in, the module's cache of the
        last :data:`PLAN_CACHE_SIZE` plans (keyed on the layout's arrays,
        the cutoff and the support).

    Returns
    -------
    CalibrationPlan

    Raises
    ------
    ValueError
        If the cutoff is below the minimum calibratable one, the weights are
        non-zero outside it, or on the errors of :meth:`RedcalPlan.build`.
    """
    cut = weighting.cutoff
    w = weighting.baseline_weights(layout) if weights is None else np.asarray(weights, dtype=float)
    support = np.any(np.atleast_2d(w) > 0, axis=0)
    lkey = layout_key(layout)
    key = (lkey, cut, hashlib.sha1(np.packbits(support).tobytes()).hexdigest())
    if cache and key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    if support.shape != (layout.n_bl,):
        raise ValueError(f"weights must have shape (n_bl={layout.n_bl},) or (n_freq, n_bl), got {np.shape(w)}")
    outside = int(np.count_nonzero(support & (weighting.mask(layout) == 0)))
    if outside:
        raise ValueError(
            f"weights are non-zero on {outside} baseline(s) outside the cutoff of weighting {weighting.name!r}: "
            "pass the weighting's own weights (Weighting.baseline_weights)"
        )
    check_cutoff(layout, cut)
    red = RedcalPlan.build(
        ant1=layout.ant1,
        ant2=layout.ant2,
        bl_group=layout.bl_group,
        bl_sign=layout.bl_sign,
        antpos=layout.antpos,
        n_group=layout.n_group,
        weights=support.astype(float)[None, :],
    )
    n_bl = layout.n_bl
    to_group = scipy.sparse.csr_matrix(
        (np.ones(n_bl), (layout.bl_group, np.arange(n_bl))), shape=(layout.n_group, n_bl)
    ).astype(np.complex128)
    count = np.maximum(np.bincount(layout.bl_group, minlength=layout.n_group), 1)
    plan = CalibrationPlan(red, cut, to_group, count, lkey)
    if cache:
        _CACHE[key] = plan
        while len(_CACHE) > PLAN_CACHE_SIZE:
            _CACHE.popitem(last=False)
    return plan

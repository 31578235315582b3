"""The linear systems of redundant calibration: Schur complements and projected solves.

Both logcal and every lincal step solve two real least-squares problems per
channel, with design matrices ``A_+ = [P_+ | G]`` (``+1`` on both antennas
of a baseline; amplitudes) and ``A_- = [P_- | G]`` (``+1`` on ``ant1``,
``-1`` on ``ant2``; phases), ``G`` the group indicator, and non-negative
baseline weights ``q``. ``G^T Q G = diag(D)`` is diagonal, so the group
unknowns are eliminated and the antenna Schur complement

    ``S = P^T Q P - B D^-1 B^T``,  ``B = P^T Q G``

is solved. Both ``S`` are singular along the degeneracies: a multiple of
the projector onto the known null vectors is added before the Cholesky
factorisation, which then gives the minimum-norm solution.

logcal (:func:`schur_pair`, :func:`solve_projected`) builds ``S`` by
scatter-adds. lincal builds it at every refresh of every channel, so its
assembly is planned once per layout and weight pattern
(:class:`BaselinePlan`): ``B`` is sparse (``n_ant x n_group``, at most two
non-zeros per baseline) and a group only touches the antennas on its own
baselines, so the groups with few baselines enter ``B D^-1 B^T`` through
the products of their baseline pairs, scattered together with
``P^T Q P`` in one compiled pass (:func:`nonred.calibrate.redcal._kernels.schur_terms`),
and the others through one BLAS ``syrk`` of the dense ``B D^-1/2``
restricted to them (:func:`factor_normal`). The factors stay in place, in
LAPACK's layout, for the later chord steps (:func:`solve_normal`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.linalg.blas
import scipy.linalg.lapack
import scipy.sparse

from nonred.calibrate.redcal import _kernels
from nonred.calibrate.redcal._arrays import bincount_rows


def null_bases(antpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal bases of the degenerate directions in antenna space.

    Returns
    -------
    u_amp : ndarray, shape (n_ant, 1)
        The normalised all-ones vector (overall amplitude).
    u_phase : ndarray, shape (n_ant, rank)
        Spans the overall phase and the phase gradients ``k . x_i`` over the
        nominal positions (three columns for a planar array).
    """
    pos = np.asarray(antpos, dtype=float)
    if pos.ndim != 2 or pos.shape[1] not in (2, 3):
        raise ValueError(f"antpos must have shape (n_ant, 3), got {pos.shape}")
    n = pos.shape[0]
    x = np.column_stack([np.ones(n), pos - pos.mean(axis=0)])
    u, s, _ = np.linalg.svd(x, full_matrices=False)
    rank = int(np.count_nonzero(s > 1.0e-9 * s[0]))
    return np.full((n, 1), 1.0 / np.sqrt(n)), u[:, :rank]


def schur_pair(q: np.ndarray, a: np.ndarray, b: np.ndarray, grp: np.ndarray, n_ant: int, n_grp: int):
    """Amplitude- and phase-type Schur complements by scatter-adds (for logcal).

    Parameters
    ----------
    q : ndarray, shape (n_row, n_bl)
        Non-negative baseline weights, one row per channel.
    a, b, grp : ndarray of int, shape (n_bl,)
        Antennas and group of each (``s = +1``) baseline.
    n_ant, n_grp : int

    Returns
    -------
    s_plus, s_minus : ndarray, shape (n_row, n_ant, n_ant)
    d : ndarray, shape (n_row, n_grp)
        Total weight of each group.
    """
    n_row = q.shape[0]
    deg = bincount_rows(a, q, n_ant) + bincount_rows(b, q, n_ant)
    pair = bincount_rows(a * n_ant + b, q, n_ant * n_ant).reshape(n_row, n_ant, n_ant)
    pair += pair.transpose(0, 2, 1)
    d = bincount_rows(grp, q, n_grp)
    inv_sqrt = np.divide(1.0, np.sqrt(d), out=np.zeros_like(d), where=d > 0)
    qs = q * inv_sqrt[:, grp]
    idx = np.concatenate([a * n_grp + grp, b * n_grp + grp])
    out = []
    for sign in (1.0, -1.0):
        mh = bincount_rows(idx, np.concatenate([qs, sign * qs], axis=1), n_ant * n_grp).reshape(n_row, n_ant, n_grp)
        out.append(_finish_schur(sign * pair, mh, deg))
    return out[0], out[1], d


def _finish_schur(pair: np.ndarray, mh: np.ndarray, deg: np.ndarray) -> np.ndarray:
    """``pair - mh mh^T`` plus ``deg`` on the diagonal (in place on the product)."""
    s = mh @ mh.transpose(0, 2, 1)
    np.subtract(pair, s, out=s)
    diag = np.arange(s.shape[-1])
    s[:, diag, diag] += deg
    return s


#: A group goes into the sparse part of the Gram product ``B D^-1 B^T`` when
#: ``4 n_bl(g)^2 * SPARSE_COST < n_ant^2``: a scattered product costs about
#: ``SPARSE_COST`` times a multiply-add inside the BLAS Gram product (syrk).
SPARSE_COST = 25.0


@dataclass(frozen=True)
class BaselinePlan:
    """Index structures of a set of ``s = +1`` baselines ordered by group, built once per layout.

    The Schur complements are assembled in their upper triangle (C order;
    the lower one of the Fortran view that BLAS and LAPACK get) by
    :func:`nonred.calibrate.redcal._kernels.schur_terms`. The groups are split in two:
    for a group with few baselines the products ``q_b q_b' / D_g`` of its
    baseline pairs ``(b, b')`` are scattered directly; the other ("dense")
    groups form the dense ``n_ant x n_dense`` matrix ``B D^-1/2``, whose Gram
    product is one BLAS call.

    Attributes
    ----------
    a, b, grp : ndarray of int, shape (n_bl,)
        Antennas and group of each baseline; ``grp`` is non-decreasing.
    gstart : ndarray of int, shape (n_grp + 1,)
        The baselines of group ``g`` are ``gstart[g]:gstart[g + 1]``.
    dense_col : ndarray of int, shape (n_grp,)
        Column of a dense group in ``B D^-1/2``; -1 for a sparse group.
    n_ant, n_grp, n_dense : int
    n_pairs : int
        Ordered baseline pairs of the sparse groups (scattered products per assembly).
    row_start, pair_order : ndarray of int, shape (n_ant + 1,) and (n_bl,)
        The baselines sorted by their (smaller, larger) antenna: those whose
        smaller antenna is ``x`` are ``pair_order[row_start[x]:row_start[x + 1]]``.
    """

    a: np.ndarray
    b: np.ndarray
    grp: np.ndarray
    gstart: np.ndarray
    dense_col: np.ndarray
    n_ant: int
    n_grp: int
    n_dense: int
    n_pairs: int
    row_start: np.ndarray
    pair_order: np.ndarray

    @classmethod
    def build(cls, a: np.ndarray, b: np.ndarray, grp: np.ndarray, n_ant: int, n_grp: int) -> BaselinePlan:
        """Plan for baselines ``(a, b, grp)``, which must be ordered by group.

        Raises
        ------
        ValueError
            If ``grp`` decreases somewhere or leaves a group without baselines.
        """
        grp = np.ascontiguousarray(grp, dtype=np.int64)
        if np.any(np.diff(grp) < 0):
            raise ValueError("the baselines of a plan must be ordered by group")
        size = np.bincount(grp, minlength=n_grp)
        if size.size != n_grp or np.any(size == 0):
            raise ValueError(f"every one of the {n_grp} groups of a plan needs a baseline")
        dense = 4.0 * size.astype(float) ** 2 * SPARSE_COST >= n_ant**2
        a = np.ascontiguousarray(a, dtype=np.int64)
        b = np.ascontiguousarray(b, dtype=np.int64)
        lo_ant, hi_ant = np.minimum(a, b), np.maximum(a, b)
        pair_order = np.lexsort((hi_ant, lo_ant)).astype(np.int64)
        return cls(
            a=a,
            b=b,
            grp=grp,
            gstart=np.concatenate([[0], np.cumsum(size)]).astype(np.int64),
            dense_col=np.where(dense, np.cumsum(dense) - 1, -1).astype(np.int64),
            n_ant=int(n_ant),
            n_grp=int(n_grp),
            n_dense=int(dense.sum()),
            n_pairs=int(np.sum(size[~dense] ** 2)),
            row_start=np.concatenate([[0], np.cumsum(np.bincount(lo_ant, minlength=n_ant))]).astype(np.int64),
            pair_order=pair_order,
        )

    def group_sums(self, x: np.ndarray) -> np.ndarray:
        """Per-row sums of ``x`` (n_row, n_bl) over the baselines of each group: (n_row, n_grp).

        The groups are contiguous and none is empty, so this is ``np.add.reduceat``.
        """
        return np.add.reduceat(x, self.gstart[:-1], axis=1)


def spsum(x: np.ndarray, mat: scipy.sparse.csr_matrix) -> np.ndarray:
    """Scatter-add per-baseline rows: ``(mat @ x^T)^T``, shape (n_row, mat.shape[0]).

    One sparse matrix-vector product per row (a product with the whole
    ``x^T`` would first copy it to C order).
    """
    out = np.empty((x.shape[0], mat.shape[0]), dtype=np.result_type(x.dtype, mat.dtype))
    for r in range(x.shape[0]):
        out[r] = mat @ x[r]
    return out


def factor_normal(q: np.ndarray, plan: BaselinePlan, bases, out_amp: np.ndarray, out_ph: np.ndarray) -> None:
    """Assemble and factor the lincal Schur complements for baseline weights ``q`` (n_row, n_bl).

    Per channel, ``S = +-P^T Q P + diag(deg) - B D^-1 B^T`` is built in
    place in the upper triangle of ``out_amp[c]`` / ``out_ph[c]``: one
    compiled pass (:func:`nonred.calibrate.redcal._kernels.schur_terms`) gives the
    pair, degree and sparse-group terms and the dense ``B D^-1/2``, one BLAS
    call subtracts the Gram product of the dense groups. Then the multiple
    of the null-space projector is added and LAPACK ``potrf`` factors it in
    place: ``out[c].T`` (Fortran order) holds the lower Cholesky factor; the
    other triangle is not referenced.
    """
    n_row, n = q.shape[0], plan.n_ant
    q = np.ascontiguousarray(q, dtype=float)
    mh_amp, mh_ph = np.empty((2, plan.n_dense, n))  # (B D^-1/2)^T of the dense groups, a row per group
    bad: dict[str, list[int]] = {"lincal amplitude": [], "lincal phase": []}
    for c in range(n_row):
        _kernels.schur_terms(
            q[c],
            plan.gstart,
            plan.a,
            plan.b,
            plan.dense_col,
            plan.row_start,
            plan.pair_order,
            out_amp[c],
            out_ph[c],
            mh_amp,
            mh_ph,
        )
        for out, mh, basis, what in (
            (out_amp[c], mh_amp, bases[0], "lincal amplitude"),
            (out_ph[c], mh_ph, bases[1], "lincal phase"),
        ):
            if not _subtract_and_factor(out, mh, basis):
                bad[what].append(c)
    for what, rows in bad.items():
        if rows:
            raise ValueError(
                f"the {what} normal matrix is singular beyond the redundant-calibration "
                f"degeneracies in {len(rows)} channel(s) of this chunk (local indices {rows[:10]}): "
                "too few baselines (cutoff below the minimum?) or an antenna on no weighted baseline"
            )


#: Smallest accepted squared Cholesky pivot, relative to the mean diagonal of ``S``.
PIVOT_TOL = 1.0e-12


def _subtract_and_factor(s: np.ndarray, mh: np.ndarray, basis: np.ndarray) -> bool:
    """``s -= mh^T mh``, add ``mean diag(s) U U^T``, factor in place; False if not positive definite."""
    sf = s.T  # Fortran view of the same memory; its lower triangle is the upper one of s
    if mh.shape[0]:  # mh.T: the (n_ant, n_dense) B D^-1/2 in Fortran order
        scipy.linalg.blas.dsyrk(-1.0, mh.T, beta=1.0, c=sf, trans=0, lower=1, overwrite_c=1)
    scale = np.trace(s) / s.shape[0]
    scipy.linalg.blas.dsyrk(scale, basis.T, beta=1.0, c=sf, trans=1, lower=1, overwrite_c=1)
    _, info = scipy.linalg.lapack.dpotrf(sf, lower=1, clean=0, overwrite_a=1)
    # A null direction beyond the degeneracies may survive the factorisation
    # as a rounding-level pivot instead of a failure: treat it as singular.
    return info == 0 and float(np.min(np.diagonal(s))) ** 2 > PIVOT_TOL * scale


def solve_normal(low: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve with the factors of :func:`factor_normal`: ``low`` (n, m, m), ``rhs`` (n, m)."""
    out = np.empty_like(rhs)
    for c in range(rhs.shape[0]):
        x, _ = scipy.linalg.lapack.dpotrs(low[c].T, rhs[c], lower=1)
        out[c] = x
    return out


def factor_projected(s: np.ndarray, basis: np.ndarray, *, what: str) -> np.ndarray:
    """Cholesky factors of ``S + c U U^T`` (batched), ``c`` the mean diagonal of ``S``.

    ``U`` (orthonormal columns) spans the known null space of every ``S``.
    For a right-hand side in the range of ``S``, solving with these factors
    (:func:`solve_factored`) gives the minimum-norm solution ``pinv(S) rhs``.

    Raises
    ------
    ValueError
        If some ``S`` has null directions beyond ``U``.
    """
    scale = np.einsum("cii->c", s) / s.shape[-1]
    reg = s + scale[:, None, None] * (basis @ basis.T)[None]
    try:
        return np.linalg.cholesky(reg)
    except np.linalg.LinAlgError:
        bad = [c for c in range(reg.shape[0]) if not _is_positive_definite(reg[c])]
        raise ValueError(
            f"the {what} normal matrix is singular beyond the redundant-calibration "
            f"degeneracies in {len(bad)} channel(s) of this chunk (local indices {bad[:10]}): "
            "too few baselines (cutoff below the minimum?) or an antenna on no weighted baseline"
        ) from None


def _is_positive_definite(mat: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(mat)
    except np.linalg.LinAlgError:
        return False
    return True


def solve_factored(low: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve ``L L^T x = rhs`` for stacks ``low`` (n, m, m) and ``rhs`` (n, m)."""
    y = scipy.linalg.solve_triangular(low, rhs[..., None], lower=True)
    return scipy.linalg.solve_triangular(low, y, lower=True, trans="T")[..., 0]


def solve_projected(s: np.ndarray, rhs: np.ndarray, basis: np.ndarray | None, *, what: str) -> np.ndarray:
    """Minimum-norm solution of the singular systems ``S x = rhs`` (batched).

    With ``basis`` the projected Cholesky solve of :func:`factor_projected`;
    without it ``pinv(S)`` from an eigendecomposition, dropping eigenvalues
    below ``1e-10`` of the largest.
    """
    if basis is not None:
        return solve_factored(factor_projected(s, basis, what=what), rhs)
    lam, vec = np.linalg.eigh(s)
    keep = lam > 1.0e-10 * lam[:, -1:]
    inv = np.divide(1.0, lam, out=np.zeros_like(lam), where=keep)
    return np.einsum("cij,cj->ci", vec, inv * np.einsum("cji,cj->ci", vec, rhs))

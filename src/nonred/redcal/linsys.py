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
``P^T Q P`` by one sparse matrix-vector product, and the others through
one BLAS ``syrk`` of the dense ``B D^-1/2`` restricted to them
(:func:`factor_normal`). The factors stay in place, in LAPACK's layout,
for the later chord steps (:func:`solve_normal`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.linalg.blas
import scipy.linalg.lapack
import scipy.sparse

from nonred.redcal._arrays import bincount_rows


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
SPARSE_COST = 50.0


@dataclass(frozen=True)
class BaselinePlan:
    """Index structures of a set of ``s = +1`` baselines, built once per layout and weight pattern.

    Every scatter-add of lincal is a product of per-baseline values ``X``
    (one row per channel) with one of these sparse matrices, computed as
    ``(M @ X^T)^T`` (:func:`spsum`).

    The Schur complements are assembled in their upper triangle (C order;
    the lower one of the Fortran view that BLAS and LAPACK get). The groups
    are split in two: for a group with few baselines the outer products
    ``q_b q_b' / D_g`` of its baseline pairs ``(b, b')`` are scattered
    directly (``pair_i``, ``pair_j``), together with the pair and degree
    terms (``to_upper_plus``, ``to_upper_minus`` act on
    ``[q, q_b q_b' / D_g]``); the other ("dense") groups form the dense
    ``n_ant x n_dense`` matrix ``B D^-1/2`` (``to_b_plus``, ``to_b_minus``)
    whose Gram product is one BLAS call.

    Attributes
    ----------
    a, b, grp : ndarray of int, shape (n_bl,)
    n_ant, n_grp, n_dense : int
    to_ant : scipy.sparse.csr_matrix, shape (2 n_ant, n_bl), complex
        Rows ``i`` sum over baselines with ``a = i``, rows ``n_ant + i`` over ``b = i``.
    to_grp, to_grp_c : scipy.sparse.csr_matrix, shape (n_grp, n_bl)
        Group sums, real and complex (a complex product needs complex matrix data).
    pair_i, pair_j : ndarray of int, shape (n_pair,)
        Ordered baseline pairs of the sparse groups.
    to_upper_plus, to_upper_minus : scipy.sparse.csr_matrix, shape (n_ant**2, n_bl + n_pair)
    to_b_plus, to_b_minus : scipy.sparse.csr_matrix, shape (n_ant n_dense, n_bl)
    """

    a: np.ndarray
    b: np.ndarray
    grp: np.ndarray
    n_ant: int
    n_grp: int
    n_dense: int
    to_ant: scipy.sparse.csr_matrix
    to_grp: scipy.sparse.csr_matrix
    to_grp_c: scipy.sparse.csr_matrix
    pair_i: np.ndarray
    pair_j: np.ndarray
    to_upper_plus: scipy.sparse.csr_matrix
    to_upper_minus: scipy.sparse.csr_matrix
    to_b_plus: scipy.sparse.csr_matrix
    to_b_minus: scipy.sparse.csr_matrix

    @classmethod
    def build(cls, a: np.ndarray, b: np.ndarray, grp: np.ndarray, n_ant: int, n_grp: int) -> BaselinePlan:
        """Precompute the sparse matrices for baselines ``(a, b, grp)``."""
        ones = np.ones(a.size)
        size = np.bincount(grp, minlength=n_grp)
        dense = 4.0 * size.astype(float) ** 2 * SPARSE_COST >= n_ant**2
        col = np.cumsum(dense) - 1
        pair_i, pair_j = _group_pairs(grp, ~dense)
        upper = [_upper_matrix(a, b, pair_i, pair_j, n_ant, sign) for sign in (1.0, -1.0)]
        on = dense[grp]
        ag, bg = a[on] * dense.sum() + col[grp[on]], b[on] * dense.sum() + col[grp[on]]
        cols = np.flatnonzero(on)
        n_b_rows = n_ant * int(dense.sum())
        return cls(
            a=a,
            b=b,
            grp=grp,
            n_ant=n_ant,
            n_grp=n_grp,
            n_dense=int(dense.sum()),
            to_ant=_scatter_matrix([a, n_ant + b], [ones, ones], 2 * n_ant).astype(np.complex128),
            to_grp=_scatter_matrix([grp], [ones], n_grp),
            to_grp_c=_scatter_matrix([grp], [ones], n_grp).astype(np.complex128),
            pair_i=pair_i,
            pair_j=pair_j,
            to_upper_plus=upper[0],
            to_upper_minus=upper[1],
            to_b_plus=_csr(np.r_[ag, bg], np.r_[cols, cols], np.ones(2 * cols.size), (n_b_rows, a.size)),
            to_b_minus=_csr(np.r_[ag, bg], np.r_[cols, cols], np.r_[ones[on], -ones[on]], (n_b_rows, a.size)),
        )


def _group_pairs(grp: np.ndarray, sparse: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All ordered pairs ``(b, b')`` of baselines in the same group, for the groups flagged ``sparse``."""
    members = [np.flatnonzero(grp == g) for g in np.flatnonzero(sparse)]
    if not members:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    i = np.concatenate([np.repeat(m, m.size) for m in members])
    j = np.concatenate([np.tile(m, m.size) for m in members])
    return i, j


def _upper_matrix(a, b, pair_i, pair_j, n_ant: int, sign: float) -> scipy.sparse.csr_matrix:
    """Map ``[q, q_b q_b' / D_g]`` to the upper triangle of ``sign P^T Q P + diag(deg) - (sparse Gram)``.

    Entry ``(r, c)`` goes to ``min * n + max``; for the Gram part, which
    is symmetric and summed over ordered pairs, only entries with ``r <= c``
    are kept (each appears once).
    """
    n_bl = a.size
    bl = np.arange(n_bl)
    rows = [np.minimum(a, b) * n_ant + np.maximum(a, b), a * (n_ant + 1), b * (n_ant + 1)]
    cols = [bl, bl, bl]
    vals = [np.full(n_bl, sign), np.ones(n_bl), np.ones(n_bl)]
    pcol = n_bl + np.arange(pair_i.size)
    for r_ant, c_ant, coef in ((a, a, 1.0), (a, b, sign), (b, a, sign), (b, b, 1.0)):
        r, c = r_ant[pair_i], c_ant[pair_j]
        keep = r <= c
        rows.append(r[keep] * n_ant + c[keep])
        cols.append(pcol[keep])
        vals.append(np.full(int(keep.sum()), -coef))
    shape = (n_ant * n_ant, n_bl + pair_i.size)
    return _csr(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), shape)


def _csr(rows, cols, vals, shape) -> scipy.sparse.csr_matrix:
    mat = scipy.sparse.csr_matrix((vals, (rows, cols)), shape=shape)
    mat.sum_duplicates()
    return mat


def _scatter_matrix(rows: list[np.ndarray], values: list[np.ndarray], n_rows: int) -> scipy.sparse.csr_matrix:
    """CSR matrix (n_rows, n_bl) with ``values[k][b]`` at ``(rows[k][b], b)`` (duplicates summed)."""
    n_bl = rows[0].size
    cols = np.tile(np.arange(n_bl), len(rows))
    mat = scipy.sparse.csr_matrix((np.concatenate(values), (np.concatenate(rows), cols)), shape=(n_rows, n_bl))
    mat.sum_duplicates()
    return mat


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
    place in the upper triangle of ``out_amp[c]`` / ``out_ph[c]`` (see
    :class:`BaselinePlan`): one sparse product gives the pair, degree and
    sparse-group terms, one BLAS call subtracts the Gram product of the
    dense groups. Then the multiple of the null-space projector is added
    and LAPACK ``potrf`` factors it in place: ``out[c].T`` (Fortran order)
    holds the lower Cholesky factor; the other triangle is not referenced.
    """
    n_row, n = q.shape[0], plan.n_ant
    d = spsum(q, plan.to_grp)
    inv_sqrt = np.divide(1.0, np.sqrt(d), out=np.zeros_like(d), where=d > 0)
    qs = q * np.take(inv_sqrt, plan.grp, axis=1)
    values = _pair_values(q, qs, plan)
    for to_upper, to_b, out, basis, what in (
        (plan.to_upper_plus, plan.to_b_plus, out_amp, bases[0], "lincal amplitude"),
        (plan.to_upper_minus, plan.to_b_minus, out_ph, bases[1], "lincal phase"),
    ):
        for c in range(n_row):
            out[c] = (to_upper @ values[c]).reshape(n, n)
        mh = spsum(qs, to_b).reshape(n_row, n, plan.n_dense)
        bad = [c for c in range(n_row) if not _subtract_and_factor(out[c], mh[c], basis)]
        if bad:
            raise ValueError(
                f"the {what} normal matrix is singular beyond the redundant-calibration "
                f"degeneracies in {len(bad)} channel(s) of this chunk (local indices {bad[:10]}): "
                "too few baselines (cutoff below the minimum?) or an antenna on no weighted baseline"
            )


#: Smallest accepted squared Cholesky pivot, relative to the mean diagonal of ``S``.
PIVOT_TOL = 1.0e-12


def _pair_values(q: np.ndarray, qs: np.ndarray, plan: BaselinePlan) -> np.ndarray:
    """``[q, qs_b qs_b']`` per row: the input of the ``to_upper`` matrices."""
    n_bl, n_pair = q.shape[1], plan.pair_i.size
    values = np.empty((q.shape[0], n_bl + n_pair))
    values[:, :n_bl] = q
    if n_pair:
        left = np.empty(n_pair)
        for c in range(q.shape[0]):
            np.take(qs[c], plan.pair_i, out=left)
            np.multiply(left, np.take(qs[c], plan.pair_j), out=values[c, n_bl:])
    return values


def _subtract_and_factor(s: np.ndarray, mh: np.ndarray, basis: np.ndarray) -> bool:
    """``s -= mh mh^T``, add ``mean diag(s) U U^T``, factor in place; False if not positive definite."""
    sf = s.T  # Fortran view of the same memory; its lower triangle is the upper one of s
    if mh.shape[1]:
        scipy.linalg.blas.dsyrk(-1.0, mh.T, beta=1.0, c=sf, trans=1, lower=1, overwrite_c=1)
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

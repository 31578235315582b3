"""The pieces of one lincal iteration: normal matrices, step, line search, convergence.

Notation (per channel, ``s = +1`` baselines ``b = (i, j, g)``): ``c_b = g_i
conj(g_j)``, model ``m_b = c_b V_g``, residual ``r_b = d_b - m_b``, weights
``w_b``. The step is ``dg_i = g_i eps_i``, ``eps = alpha + i beta``, and
``dV_g``; see the docstring of :mod:`nonred.calibrate.redcal.lincal` for the derivation.

All arrays have one row per channel still iterating; the rows of a
:class:`ChunkState` are dropped as channels stop (:meth:`ChunkState.keep`).
The passes over the baselines are compiled (:mod:`nonred.calibrate.redcal._kernels`);
this module holds the control flow and the small per-channel algebra.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from nonred.calibrate.redcal import _kernels
from nonred.calibrate.redcal.linsys import BaselinePlan, factor_normal, solve_normal

#: Largest number of step halvings of the lincal line search.
MAX_HALVINGS = 30
#: The normal matrices are rebuilt once the relative updates since they were
#: last built add up to more than this, or when two steps together reduced
#: the update by less than :data:`REFRESH_RATIO`; otherwise the previous
#: factorisation is reused.
REFRESH_ABOVE = 1.0e-1
REFRESH_RATIO = 0.25


@dataclass
class ChunkState:
    """Per-channel arrays of the channels of a chunk that are still iterating.

    Only the data and weights are per-baseline arrays: the compiled passes
    (:mod:`nonred.calibrate.redcal._kernels`) form ``c = g_a conj(g_b)``, the model
    and the residual per baseline from ``g`` and ``v``.

    Attributes
    ----------
    chan : ndarray of int
        Index of each row within the chunk.
    d, w : ndarray, shape (n, n_bl)
        Oriented data (complex) and weights (real).
    g, v : ndarray, shape (n, n_ant) and (n, n_grp)
        Current gains and group visibilities.
    chi, floor : ndarray, shape (n,)
        ``chi^2`` and its convergence floor ``tol sum_b w_b |d_b|^2``.
    last_updates : ndarray, shape (n, 2)
        Largest relative updates of the last two accepted steps (older first; inf at the start).
    moved : ndarray, shape (n,)
        Sum of the updates since the normal matrices were last built.
    n_factor : ndarray of int, shape (n,)
        Number of times they were built.
    refresh : ndarray of bool, shape (n,)
        The normal matrices must be rebuilt before the next step.
    low_amp, low_ph : ndarray, shape (n, n_ant, n_ant)
        Cholesky factors of the regularised amplitude and phase Schur complements.
    big, rho, rhs : ndarray, shape (n, n_grp), (n, n_grp), (n, n_ant)
        The gradient terms of :func:`nonred.calibrate.redcal._kernels.gradient` at ``(g, v)``
        where ``grad_ok``: the pass of the previous step computed them at the
        point it stepped to (:func:`nonred.calibrate.redcal._kernels.full_step`).
    grad_ok : ndarray of bool, shape (n,)
    """

    chan: np.ndarray
    d: np.ndarray
    w: np.ndarray
    g: np.ndarray
    v: np.ndarray
    chi: np.ndarray
    floor: np.ndarray
    last_updates: np.ndarray
    moved: np.ndarray
    n_factor: np.ndarray
    refresh: np.ndarray
    low_amp: np.ndarray
    low_ph: np.ndarray
    big: np.ndarray
    rho: np.ndarray
    rhs: np.ndarray
    grad_ok: np.ndarray

    @classmethod
    def start(cls, d: np.ndarray, w: np.ndarray, g: np.ndarray, v: np.ndarray, plan: BaselinePlan, tol: float):
        """State at the starting point ``(g, v)`` for data ``d`` and weights ``w`` (n, n_bl)."""
        n, n_ant = g.shape
        d = np.ascontiguousarray(d, dtype=np.complex128)
        w = np.ascontiguousarray(w, dtype=float)
        g = np.ascontiguousarray(g, dtype=np.complex128)
        v = np.ascontiguousarray(v, dtype=np.complex128)
        rows = np.arange(n)
        chi = np.empty(n)
        _kernels.residual_power(d, w, g, v, rows, plan.gstart, plan.a, plan.b, chi)
        floor = np.sum(w * (d.real**2 + d.imag**2), axis=1)  # sum_b w |d|^2
        return cls(
            chan=rows,
            d=d,
            w=w,
            g=g,
            v=v,
            chi=chi,
            floor=tol * floor,
            last_updates=np.full((n, 2), np.inf),
            moved=np.zeros(n),
            n_factor=np.zeros(n, dtype=np.int64),
            refresh=np.ones(n, dtype=bool),
            low_amp=np.empty((n, n_ant, n_ant)),
            low_ph=np.empty((n, n_ant, n_ant)),
            big=np.empty((n, plan.n_grp)),
            rho=np.empty((n, plan.n_grp), dtype=np.complex128),
            rhs=np.empty((n, n_ant), dtype=np.complex128),
            grad_ok=np.zeros(n, dtype=bool),
        )

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the channels ``rows`` (indices into the current rows)."""
        for f in fields(self):
            setattr(self, f.name, getattr(self, f.name)[rows])


def refresh_factors(st: ChunkState, plan: BaselinePlan, bases: tuple[np.ndarray, np.ndarray]) -> None:
    """Rebuild and factor the two Schur complements of the rows flagged ``refresh``.

    The weights of the normal matrices are ``q_b = w_b |m_b|^2``.
    """
    rows = np.flatnonzero(st.refresh)
    if rows.size == 0:
        return
    st.n_factor[rows] += 1
    q = np.empty((rows.size, plan.a.size))
    _kernels.model_weights(st.w, st.g, st.v, rows, plan.gstart, plan.a, plan.b, q)
    if rows.size == st.chan.size:
        factor_normal(q, plan, bases, st.low_amp, st.low_ph)
    else:
        low_amp, low_ph = np.empty((2, rows.size) + st.low_amp.shape[1:])
        factor_normal(q, plan, bases, low_amp, low_ph)
        st.low_amp[rows], st.low_ph[rows] = low_amp, low_ph
    st.refresh[rows] = False


@dataclass
class Step:
    """A Gauss-Newton (or chord) direction, with its full step evaluated."""

    eps: np.ndarray  # (n, n_ant) complex relative gain step
    dv: np.ndarray  # (n, n_grp) visibility step
    size: np.ndarray  # (n,) largest relative update max(|eps_i|, |dV_g| / |V_g|)
    dchi: np.ndarray  # (n,) chi^2 change of the full step (t = 1)
    chi_new: np.ndarray  # (n,) chi^2 after the full step
    big: np.ndarray  # (n, n_grp) gradient terms at the full step (for the next iteration)
    rho: np.ndarray  # (n, n_grp)
    rhs: np.ndarray  # (n, n_ant)


def update_gradient(st: ChunkState, plan: BaselinePlan) -> None:
    """Compute the gradient terms of the rows whose stored ones are not valid (``~grad_ok``)."""
    rows = np.flatnonzero(~st.grad_ok)
    if rows.size == 0:
        return
    if rows.size == st.chan.size:
        _kernels.gradient(st.d, st.w, st.g, st.v, plan.gstart, plan.a, plan.b, st.big, st.rho, st.rhs)
    else:
        big, rho, rhs = st.big[rows], st.rho[rows], st.rhs[rows]
        _kernels.gradient(st.d[rows], st.w[rows], st.g[rows], st.v[rows], plan.gstart, plan.a, plan.b, big, rho, rhs)
        st.big[rows], st.rho[rows], st.rhs[rows] = big, rho, rhs
    st.grad_ok[rows] = True


def direction(st: ChunkState, plan: BaselinePlan, bases: tuple[np.ndarray, np.ndarray]) -> Step:
    """Solve the linearised problem for the step, with the current factorisations, and evaluate the full step.

    With ``omega_b = w_b |c_b|^2``, ``Omega_g = sum_g omega_b`` and
    ``rho_g = sum_g w_b r_b conj(c_b) / Omega_g`` (the best ``dV_g`` at fixed
    gains), the right-hand side of the antenna systems is the antenna sum of
    ``e_b = conj(V_g) (w_b r_b conj(c_b) - omega_b rho_g)`` (real part on both
    antennas for ``alpha``, imaginary part with signs ``+, -`` for ``beta``),
    and ``dV_g = rho_g - V_g sum_g omega_b (eps_i + conj(eps_j)) / Omega_g``
    (:func:`nonred.calibrate.redcal._kernels.gradient`, :func:`~nonred.calibrate.redcal._kernels.visibility_step`).
    The pass that forms ``dV`` also evaluates the full step (``t = 1``) and
    the gradient terms at it (:func:`nonred.calibrate.redcal._kernels.full_step`).
    """
    update_gradient(st, plan)
    n = st.chan.size
    alpha = _minimum_norm(solve_normal(st.low_amp, np.ascontiguousarray(st.rhs.real)), bases[0])
    beta = _minimum_norm(solve_normal(st.low_ph, np.ascontiguousarray(st.rhs.imag)), bases[1])
    eps = np.ascontiguousarray(alpha + 1j * beta)
    dv = np.empty_like(st.rho)
    dchi, chi_new = np.empty(n), np.empty(n)
    big, rho, rhs = np.empty_like(st.big), np.empty_like(st.rho), np.empty_like(st.rhs)
    _kernels.full_step(
        st.d, st.w, st.g, st.v, st.big, st.rho, eps, plan.gstart, plan.a, plan.b, dv, dchi, chi_new, big, rho, rhs
    )
    rel_dv = np.abs(dv) / np.maximum(np.abs(st.v), np.finfo(float).tiny)
    size = np.maximum(np.max(np.abs(eps), axis=1), np.max(rel_dv, axis=1, initial=0.0))
    return Step(eps=eps, dv=dv, size=size, dchi=dchi, chi_new=chi_new, big=big, rho=rho, rhs=rhs)


def _minimum_norm(x: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """Remove the (rounding-level) components of ``x`` along the degeneracies."""
    return x - (x @ basis) @ basis.T


def trial(st: ChunkState, step: Step, plan: BaselinePlan, rows: np.ndarray, t: np.ndarray):
    """Evaluate the step scaled by ``t`` on ``rows`` (indices into the rows of ``st``).

    With ``f = t (eps_i + conj(eps_j)) + t^2 eps_i conj(eps_j)`` the new
    ``c`` is ``c (1 + f)`` and the model change is
    ``dm = m f + c (1 + f) t dV_g``, exactly; the ``chi^2`` change
    ``sum_b w_b (|dm_b|^2 - 2 Re(conj(r_b) dm_b))`` is then free of the
    cancellation of a difference of two large sums
    (:func:`nonred.calibrate.redcal._kernels.trial`).

    Returns
    -------
    dchi, chi_new : ndarray, shape (rows.size,)
        The change of ``chi^2`` and the new ``chi^2``.
    """
    dchi, chi_new = np.empty(rows.size), np.empty(rows.size)
    t = np.ascontiguousarray(t, dtype=float)
    _kernels.trial(st.d, st.w, st.g, st.v, step.dv, step.eps, rows, t, plan.gstart, plan.a, plan.b, dchi, chi_new)
    return dchi, chi_new


def line_search(st: ChunkState, step: Step, plan: BaselinePlan):
    """Halve the step until ``chi^2`` does not increase (at most :data:`MAX_HALVINGS` times).

    Returns
    -------
    t : ndarray, shape (n,)
        Accepted step fraction per row.
    ok : ndarray of bool, shape (n,)
        Rows whose search succeeded.
    dchi, chi_new : ndarray, shape (n,)
        The ``chi^2`` change and new ``chi^2`` of the accepted trials (meaningless where not ``ok``).
    """
    n = st.chan.size
    t = np.ones(n)
    ok = step.dchi <= 0  # the full step, evaluated with the direction
    dchi, chi_new = np.where(ok, step.dchi, 0.0), np.where(ok, step.chi_new, 0.0)
    t[~ok] = 0.5
    for _ in range(MAX_HALVINGS):
        todo = np.flatnonzero(~ok)
        if todo.size == 0:
            break
        dc, cn = trial(st, step, plan, todo, t[todo])
        good = dc <= 0
        dchi[todo[good]], chi_new[todo[good]] = dc[good], cn[good]
        ok[todo[good]] = True
        t[todo[~good]] *= 0.5
    return t, ok, dchi, chi_new


def accept(st: ChunkState, step: Step, rows: np.ndarray, t: np.ndarray, chi_new: np.ndarray) -> np.ndarray:
    """Apply the accepted steps to ``rows``: ``g *= 1 + t eps``, ``V += t dV``; return their previous ``chi^2``."""
    tk = t[rows][:, None]
    st.g[rows] = st.g[rows] * (1.0 + tk * step.eps[rows])
    st.v[rows] = st.v[rows] + tk * step.dv[rows]
    chi_old = st.chi[rows]
    st.chi[rows] = chi_new[rows]
    full = rows[t[rows] == 1.0]  # the gradient at the full step is already known
    st.big[full], st.rho[full], st.rhs[full] = step.big[full], step.rho[full], step.rhs[full]
    st.grad_ok[rows] = t[rows] == 1.0
    return chi_old


def converged(dchi: np.ndarray, chi_old: np.ndarray, floor: np.ndarray, update: np.ndarray, tol: float) -> np.ndarray:
    """Convergence test of an accepted step (see :mod:`nonred.calibrate.redcal.lincal`)."""
    denom = np.maximum(chi_old, floor)
    rel = np.divide(np.abs(dchi), denom, out=np.zeros(dchi.size), where=denom > 0)
    return (rel < tol) & (update < tol)


def plan_refresh(st: ChunkState, rows: np.ndarray, update: np.ndarray, t: np.ndarray, tol: float) -> None:
    """Flag the rows whose normal matrices must be rebuilt before their next step.

    A rebuild is due once the steps since the last one add up to more than
    :data:`REFRESH_ABOVE` (relative), after a halved step, or when the
    update shrank by less than :data:`REFRESH_RATIO` over the last two
    steps while still above ``tol`` (a step below ``tol`` only confirms
    convergence). Two steps, because Gauss-Newton itself may alternate
    between a large and a small update.
    """
    st.moved[rows] += update
    slow = (update > REFRESH_RATIO * st.last_updates[rows, 0]) & (update >= tol)
    st.refresh[rows] = (st.moved[rows] > REFRESH_ABOVE) | slow | (t[rows] < 1.0)
    st.moved[rows[st.refresh[rows]]] = 0.0
    st.last_updates[rows] = np.column_stack([st.last_updates[rows, 1], update])

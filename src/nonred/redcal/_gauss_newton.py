"""The pieces of one lincal iteration: normal matrices, step, line search, convergence.

Notation (per channel, ``s = +1`` baselines ``b = (i, j, g)``): ``c_b = g_i
conj(g_j)``, model ``m_b = c_b V_g``, residual ``r_b = d_b - m_b``, weights
``w_b``. The step is ``dg_i = g_i eps_i``, ``eps = alpha + i beta``, and
``dV_g``; see the docstring of :mod:`nonred.redcal._lincal` for the derivation.

All arrays have one row per channel still iterating; the rows of a
:class:`ChunkState` are dropped as channels stop (:meth:`ChunkState.keep`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from nonred.redcal.linsys import BaselinePlan, factor_normal, solve_normal, spsum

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

    Attributes
    ----------
    chan : ndarray of int
        Index of each row within the chunk.
    d, wc : ndarray, shape (n, n_bl), complex
        Oriented data and the weights (as complex numbers, for fast products).
    g, v : ndarray, shape (n, n_ant) and (n, n_grp)
        Current gains and group visibilities.
    c, m, r, wr : ndarray, shape (n, n_bl)
        ``g_i conj(g_j)``, the model, the residual and ``w r``.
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
    """

    chan: np.ndarray
    d: np.ndarray
    wc: np.ndarray
    g: np.ndarray
    v: np.ndarray
    c: np.ndarray
    m: np.ndarray
    r: np.ndarray
    wr: np.ndarray
    chi: np.ndarray
    floor: np.ndarray
    last_updates: np.ndarray
    moved: np.ndarray
    n_factor: np.ndarray
    refresh: np.ndarray
    low_amp: np.ndarray
    low_ph: np.ndarray

    @classmethod
    def start(cls, d: np.ndarray, w: np.ndarray, g: np.ndarray, v: np.ndarray, plan: BaselinePlan, tol: float):
        """State at the starting point ``(g, v)`` for data ``d`` and weights ``w`` (n, n_bl)."""
        n, n_ant = g.shape
        wc = w.astype(np.complex128)
        c = np.take(g, plan.a, axis=1) * np.take(np.conj(g), plan.b, axis=1)
        m = c * np.take(v, plan.grp, axis=1)
        r = d - m
        wr = wc * r
        return cls(
            chan=np.arange(n),
            d=d,
            wc=wc,
            g=g,
            v=v,
            c=c,
            m=m,
            r=r,
            wr=wr,
            chi=_rowdot(r, wr),
            floor=tol * _rowdot(d, wc * d),
            last_updates=np.full((n, 2), np.inf),
            moved=np.zeros(n),
            n_factor=np.zeros(n, dtype=np.int64),
            refresh=np.ones(n, dtype=bool),
            low_amp=np.empty((n, n_ant, n_ant)),
            low_ph=np.empty((n, n_ant, n_ant)),
        )

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the channels ``rows`` (indices into the current rows)."""
        for f in fields(self):
            setattr(self, f.name, getattr(self, f.name)[rows])


def _rowdot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``Re sum_b conj(x_cb) y_cb`` per row (one BLAS dot each, no temporaries)."""
    return np.array([np.vdot(xr, yr).real for xr, yr in zip(x, y)])


def refresh_factors(st: ChunkState, plan: BaselinePlan, bases: tuple[np.ndarray, np.ndarray]) -> None:
    """Rebuild and factor the two Schur complements of the rows flagged ``refresh``.

    The weights of the normal matrices are ``q_b = w_b |m_b|^2``.
    """
    rows = np.flatnonzero(st.refresh)
    if rows.size == 0:
        return
    st.n_factor[rows] += 1
    m = st.m[rows]
    q = (st.wc[rows] * m * np.conj(m)).real
    if rows.size == st.chan.size:
        factor_normal(q, plan, bases, st.low_amp, st.low_ph)
    else:
        low_amp, low_ph = np.empty((2, rows.size) + st.low_amp.shape[1:])
        factor_normal(q, plan, bases, low_amp, low_ph)
        st.low_amp[rows], st.low_ph[rows] = low_amp, low_ph
    st.refresh[rows] = False


@dataclass
class Step:
    """A Gauss-Newton (or chord) direction and the per-baseline pieces the line search needs."""

    eps: np.ndarray  # (n, n_ant) complex relative gain step
    dv: np.ndarray  # (n, n_grp) visibility step
    ea: np.ndarray  # eps_i per baseline
    ebc: np.ndarray  # conj(eps_j) per baseline
    z: np.ndarray  # ea + ebc
    size: np.ndarray  # (n,) largest relative update max(|eps_i|, |dV_g| / |V_g|)


def direction(st: ChunkState, plan: BaselinePlan, bases: tuple[np.ndarray, np.ndarray]) -> Step:
    """Solve the linearised problem for the step, with the current factorisations.

    With ``omega_b = w_b |c_b|^2``, ``Omega_g = sum_g omega_b`` and
    ``rho_g = sum_g w_b r_b conj(c_b) / Omega_g`` (the best ``dV_g`` at fixed
    gains), the right-hand side of the antenna systems is the antenna sum of
    ``e_b = conj(V_g) (w_b r_b conj(c_b) - omega_b rho_g)`` (real part on both
    antennas for ``alpha``, imaginary part with signs ``+, -`` for ``beta``),
    and ``dV_g = rho_g - V_g sum_g omega_b (eps_i + conj(eps_j)) / Omega_g``.
    """
    omega = np.conj(st.c)
    u = st.wr * omega
    omega *= st.c
    omega *= st.wc  # w |c|^2 (as complex numbers: complex x complex products are the fast ones)
    big = spsum(omega.real, plan.to_grp)
    inv = np.divide(1.0, big, out=np.zeros_like(big), where=big > 0)
    rho = spsum(u, plan.to_grp_c) * inv
    e = np.take(rho, plan.grp, axis=1)
    e *= omega
    np.subtract(u, e, out=e)
    e *= np.take(np.conj(st.v), plan.grp, axis=1)
    sums = spsum(e, plan.to_ant)
    n = plan.n_ant
    rhs = sums[:, :n] + np.conj(sums[:, n:])  # rhs_amp + i rhs_ph
    alpha = _minimum_norm(solve_normal(st.low_amp, np.ascontiguousarray(rhs.real)), bases[0])
    beta = _minimum_norm(solve_normal(st.low_ph, np.ascontiguousarray(rhs.imag)), bases[1])
    eps = alpha + 1j * beta
    ea = np.take(eps, plan.a, axis=1)
    ebc = np.take(np.conj(eps), plan.b, axis=1)
    z = ea + ebc
    omega *= z
    zbar = spsum(omega, plan.to_grp_c) * inv
    dv = np.where(big > 0, rho - st.v * zbar, 0.0)
    rel_dv = np.abs(dv) / np.maximum(np.abs(st.v), np.finfo(float).tiny)
    size = np.maximum(np.max(np.abs(eps), axis=1), np.max(rel_dv, axis=1, initial=0.0))
    return Step(eps=eps, dv=dv, ea=ea, ebc=ebc, z=z, size=size)


def _minimum_norm(x: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """Remove the (rounding-level) components of ``x`` along the degeneracies."""
    return x - (x @ basis) @ basis.T


@dataclass
class Trial:
    """The model change of a step scaled by ``t``: exact ``chi^2`` change and the new ``c``."""

    dchi: np.ndarray  # (n,)
    dm: np.ndarray  # (n, n_bl)
    c_new: np.ndarray  # (n, n_bl)


def trial(st: ChunkState, step: Step, plan: BaselinePlan, rows, t: np.ndarray) -> Trial:
    """Evaluate the step scaled by ``t`` on ``rows`` (a slice or indices).

    With ``f = t (eps_i + conj(eps_j)) + t^2 eps_i conj(eps_j)`` the new
    ``c`` is ``c (1 + f)`` and the model change is
    ``dm = m f + c (1 + f) t dV_g``, exactly; the ``chi^2`` change
    ``sum_b w_b (|dm_b|^2 - 2 Re(conj(r_b) dm_b))`` is then free of the
    cancellation of a difference of two large sums.
    """
    ea, ebc, c = step.ea[rows], step.ebc[rows], st.c[rows]
    if np.all(t == 1.0):
        f = ea * ebc
        f += step.z[rows]
        dvg = np.take(step.dv[rows], plan.grp, axis=1)
    else:
        tt = t[:, None]
        f = tt * step.z[rows] + tt**2 * (ea * ebc)
        dvg = np.take(tt * step.dv[rows], plan.grp, axis=1)
    c_new = c * f
    c_new += c
    dm = st.m[rows] * f
    dvg *= c_new
    dm += dvg
    dvg = np.multiply(st.wc[rows], dm, out=dvg)
    dchi = _rowdot(dm, dvg) - 2.0 * _rowdot(st.wr[rows], dm)
    return Trial(dchi=dchi, dm=dm, c_new=c_new)


def line_search(st: ChunkState, step: Step, plan: BaselinePlan):
    """Halve the step until ``chi^2`` does not increase (at most :data:`MAX_HALVINGS` times).

    Returns
    -------
    t : ndarray, shape (n,)
        Accepted step fraction per row.
    ok : ndarray of bool, shape (n,)
        Rows whose search succeeded.
    accepted : Trial
        The trial of the accepted rows (``ok``), in row order.
    """
    n = st.chan.size
    t = np.ones(n)
    ok = np.zeros(n, dtype=bool)
    parts: dict[int, tuple[Trial, int]] = {}
    for _ in range(MAX_HALVINGS + 1):
        todo = np.flatnonzero(~ok)
        if todo.size == 0:
            break
        rows = slice(None) if todo.size == n else todo
        tr = trial(st, step, plan, rows, t[todo])
        good = tr.dchi <= 0
        for k in np.flatnonzero(good):
            parts[int(todo[k])] = (tr, int(k))
        ok[todo[good]] = True
        t[todo[~good]] *= 0.5
    return t, ok, _gather_trials(parts, np.flatnonzero(ok))


def _gather_trials(parts: dict[int, tuple[Trial, int]], rows: np.ndarray) -> Trial:
    """Stack the accepted trial rows (a view when one trial holds them all in order)."""
    sources = {id(parts[int(r)][0]) for r in rows}
    if len(sources) == 1 and rows.size:
        tr, _ = parts[int(rows[0])]
        local = np.array([parts[int(r)][1] for r in rows])
        if local.size == tr.dchi.size and np.all(local == np.arange(local.size)):
            return tr
    picks = [parts[int(r)] for r in rows]
    return Trial(
        dchi=np.array([tr.dchi[k] for tr, k in picks]),
        dm=np.array([tr.dm[k] for tr, k in picks]).reshape(rows.size, -1),
        c_new=np.array([tr.c_new[k] for tr, k in picks]).reshape(rows.size, -1),
    )


def accept(st: ChunkState, step: Step, rows: np.ndarray, t: np.ndarray, tr: Trial) -> np.ndarray:
    """Apply the accepted steps to ``rows``; return their previous ``chi^2``.

    The model and residual are updated by the exact model change ``dm``
    (in place when every row is accepted, the common case).
    """
    tk = t[rows][:, None]
    st.g[rows] = st.g[rows] * (1.0 + tk * step.eps[rows])
    st.v[rows] = st.v[rows] + tk * step.dv[rows]
    chi_old = st.chi[rows]
    if rows.size == st.chan.size:
        st.c = tr.c_new
        st.m += tr.dm
        st.r -= tr.dm
        np.multiply(st.wc, st.r, out=st.wr)
        st.chi = _rowdot(st.r, st.wr)
        return chi_old
    st.c[rows] = tr.c_new
    st.m[rows] += tr.dm
    st.r[rows] -= tr.dm
    st.wr[rows] = st.wc[rows] * st.r[rows]
    st.chi[rows] = _rowdot(st.r[rows], st.wr[rows])
    return chi_old


def converged(dchi: np.ndarray, chi_old: np.ndarray, floor: np.ndarray, update: np.ndarray, tol: float) -> np.ndarray:
    """Convergence test of an accepted step (see :mod:`nonred.redcal._lincal`)."""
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

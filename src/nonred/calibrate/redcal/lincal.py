"""lincal: weighted Gauss-Newton redundant calibration.

Formulation. Each step solves the linearised problem of Eq. 9-13. The
gain increments are written ``dg_i = g_i (alpha_i + i beta_i)``, an
invertible real-linear change of the unknowns ``(Re dg_i, Im dg_i)``,
so the step is the same Gauss-Newton step. With ``c_b = g_i conj(g_j)``,
``m_b = c_b V_g``, residual ``r_b``, the linear model is
``r_b = m_b (alpha_i + alpha_j + i (beta_i - beta_j)) + c_b dV_g``.
Minimising over ``dV_g`` first (the visibility block of the normal
matrix is diagonal per group) leaves, per group, a weighted fit of the
group-centred ``r_b / m_b`` whose real part involves only ``alpha`` and
whose imaginary part only ``beta`` (baseline weights ``w_b |m_b|^2``).
The ``2 n_ant x 2 n_ant`` Schur complement is therefore block-diagonal,
with two ``n_ant x n_ant`` blocks (the weighted logcal amplitude and
phase Schur complements evaluated at the current model), assembled from
sparse per-baseline products (:mod:`nonred.calibrate.redcal.linsys`) and solved by
batched Cholesky. ``dV_g`` then follows in closed form. The update is
additive: ``g += dg``, ``V += dV``.

Reusing the factorisation. Near the minimum the normal matrix hardly
changes from one step to the next, so a channel keeps its factorisation
(a chord step: exact gradient, slightly stale matrix, the same fixed
point and the same convergence test) until the relative updates since it
was built add up to more than ``REFRESH_ABOVE``, the update shrank by
less than a factor ``REFRESH_RATIO`` over two steps, or a step needed a
halving (:func:`nonred.calibrate.redcal._gauss_newton.plan_refresh`); the matrices
are always built for the first step. From the true start this builds them
two or three times per channel instead of at every one of the 7-13
steps, with the same iteration counts as plain Gauss-Newton.

Degeneracies. The amplitude block is singular along ``alpha = const``
and the phase block along ``beta = phi0 + k . x_i`` (nominal
positions). A multiple of the projector onto these known null vectors
is added to each block, and the solution is projected orthogonally to
them, so the step is the minimum-norm one and does not move along the
degeneracies (to first order).

Plans. Everything that depends only on the baselines, the positions and
the support of the weights (the kept baselines, their orientation and
order, the index structures of the assembly, the degeneracy bases) is a
:class:`nonred.calibrate.redcal.plan.RedcalPlan`, built per call or once for a track and
passed as ``plan`` (:mod:`nonred.calibrate.redcal.plan`).

Step control and convergence. A step is accepted only if it does not
increase ``chi^2``; otherwise it is halved (up to ``MAX_HALVINGS``
times). The change of ``chi^2`` is evaluated from the exact expansion
of the model change rather than as a difference of two large sums, so
it stays accurate near the minimum. A channel has converged when, for
an accepted step, both ``|d chi^2| / max(chi^2, tol sum_b w_b |V_obs_b|^2)``
(the floor lets exactly redundant, zero-residual problems converge) and
the largest relative update ``max(|dg_i|/|g_i|, |dV_g|/|V_g|)`` are below
``tol``; it is then no longer updated. A channel whose line search fails
stops too, and counts as converged only if its full step already met the
update criterion (the minimum is then resolved to rounding).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nonred.calibrate.redcal import _gauss_newton as gn
from nonred.calibrate.redcal._arrays import as_vis, as_weights, baseline_arrays, chunks, rows_of
from nonred.calibrate.redcal.linsys import BaselinePlan
from nonred.calibrate.redcal.plan import RedcalPlan, _check_coverage

#: Bytes of working set (data, weights and the two Cholesky factors per
#: channel) handled at once when ``chunk`` is None: a few channels, so that
#: a chunk stays in the CPU cache (measured best on the HERA core: 1-2
#: channels without a cutoff, ~4 at the 6x and minimum cutoffs).
CHUNK_CACHE_BYTES = 8 * 2**20


@dataclass
class LincalResult:
    """Outcome of :func:`lincal`.

    Attributes
    ----------
    gain : ndarray, shape (n_freq, n_ant), complex
    vis : ndarray, shape (n_freq, n_group), complex
        Groups with zero total weight keep their starting value.
    chisq : ndarray, shape (n_freq,)
        Final ``sum_b w_b |V_obs_b - model_b|^2``.
    n_iter : ndarray of int, shape (n_freq,)
        Accepted Gauss-Newton steps.
    converged : ndarray of bool, shape (n_freq,)
    chisq_history : ndarray, shape (max_iter + 1, n_freq)
        ``chi^2`` at the start and after each accepted step (NaN once a
        channel has stopped).
    group_used : ndarray of bool, shape (n_freq, n_group)
        Groups with non-zero total weight, i.e. solved for.
    n_factor : ndarray of int, shape (n_freq,)
        Times the normal matrices were built and factored.
    """

    gain: np.ndarray
    vis: np.ndarray
    chisq: np.ndarray
    n_iter: np.ndarray
    converged: np.ndarray
    chisq_history: np.ndarray
    group_used: np.ndarray
    n_factor: np.ndarray


@dataclass
class _Problem:
    """The weighted part of a lincal problem, oriented and restricted to used baselines and groups."""

    d: np.ndarray  # (n_freq, n_b) oriented data of the kept baselines
    w: np.ndarray  # (1 | n_freq, n_b) their weights
    used_groups: np.ndarray  # (n_g,) original index of each kept group
    plan: BaselinePlan
    bases: tuple[np.ndarray, np.ndarray]


def lincal(
    vis_obs,
    *,
    ant1,
    ant2,
    bl_group,
    bl_sign=None,
    antpos,
    gain0,
    vis0,
    weights=None,
    tol: float = 1.0e-10,
    max_iter: int = 100,
    chunk: int | None = None,
    plan: RedcalPlan | None = None,
) -> LincalResult:
    """Weighted Gauss-Newton redundant calibration (lincal).

    Minimises, per channel, ``chi^2 = sum_b w_b |V_obs_b - g_i conj(g_j) V_g|^2``
    (Orosz et al. 2019, Eq. 7 with per-baseline weights) over the complex
    gains and the unique visibilities of the groups with non-zero weight.

    The formulation (Eq. 9-13 in the ``(alpha, beta)`` parametrisation), the
    reuse of the factorisations, the treatment of the degeneracies, the step
    control and the convergence test are described in the docstring of
    :mod:`nonred.calibrate.redcal.lincal`; in short, a channel has converged when an
    accepted step changed ``chi^2`` (relative) and the solution (largest
    relative update) by less than ``tol``.

    Parameters
    ----------
    vis_obs : array_like, shape (n_freq, n_bl), complex
    ant1, ant2, bl_group, bl_sign : array_like of int, shape (n_bl,)
    antpos : array_like, shape (n_ant, 3)
        Nominal positions (m), naming the phase-gradient degeneracies;
        ``n_ant`` is taken from it.
    gain0 : array_like, shape (n_freq, n_ant), complex
        Starting gains (non-zero).
    vis0 : array_like, shape (n_freq, n_group), complex
        Starting unique visibilities; ``n_group`` is taken from it.
    weights : array_like, shape (n_bl,) or (n_freq, n_bl), optional
        Non-negative weights ``w_b`` (default 1). Zero-weight baselines are
        exactly equivalent to absent ones; groups whose total weight is
        zero are not solved for and keep ``vis0``.
    tol : float
        Convergence tolerance (see above).
    max_iter : int
        Largest number of accepted steps per channel.
    chunk : int, optional
        Channels solved together (default: as many as fit in
        ``CHUNK_CACHE_BYTES``, at least one).
    plan : RedcalPlan, optional
        What depends only on the baselines, ``antpos`` and the support of
        ``weights`` (:class:`nonred.calibrate.redcal.plan.RedcalPlan`), built once for a
        track of calls with the same layout and weighting; the result is
        identical to that of a call without it. Its baselines must be those
        of the call and its support that of ``weights``.

    Returns
    -------
    LincalResult

    Raises
    ------
    ValueError
        On inconsistent shapes, negative weights, zero gains, an antenna on
        no weighted baseline, or a normal matrix with more null directions
        than the degeneracies.
    """
    g0, v0, pos = _start_arrays(gain0, vis0, antpos)
    if plan is None:
        a1, a2, grp, sgn, n_ant, n_group = baseline_arrays(ant1, ant2, bl_group, bl_sign, pos.shape[0], v0.shape[1])
    else:
        n_ant, n_group = pos.shape[0], v0.shape[1]
        plan.check_baselines(ant1, ant2, bl_group, bl_sign, n_ant, n_group)
        if not np.array_equal(pos, plan.antpos):
            raise ValueError("the plan was built for other antenna positions")
    n_bl = a1.size if plan is None else plan.n_bl
    v = as_vis(vis_obs, n_bl)
    _check_start(g0, v0, v.shape[0], n_ant, tol, max_iter)
    w_all = as_weights(weights, v.shape[0], n_bl)
    if plan is None:
        plan = RedcalPlan.build(ant1=a1, ant2=a2, bl_group=grp, bl_sign=sgn, antpos=pos, n_group=n_group, weights=w_all)
    else:
        plan.check_weights(w_all)
    prob = _prepare(v, w_all, plan)
    res = _empty_result(g0, v0, max_iter)
    per_channel = 24 * prob.plan.a.size + 16 * n_ant**2
    for sl in chunks(v.shape[0], chunk if chunk is not None else max(1, CHUNK_CACHE_BYTES // per_channel), 1.0):
        _solve_chunk(prob, res, sl, tol, max_iter)
    return res


def _start_arrays(gain0, vis0, antpos):
    g0 = np.atleast_2d(np.asarray(gain0, dtype=np.complex128))
    v0 = np.atleast_2d(np.asarray(vis0, dtype=np.complex128))
    pos = np.asarray(antpos, dtype=float)
    if pos.ndim != 2 or pos.shape[1] not in (2, 3):
        raise ValueError(f"antpos must have shape (n_ant, 3), got {pos.shape}")
    return g0, v0, pos


def _check_start(g0: np.ndarray, v0: np.ndarray, n_freq: int, n_ant: int, tol: float, max_iter: int) -> None:
    """Shapes and values of the starting point and the iteration controls."""
    if g0.shape != (n_freq, n_ant):
        raise ValueError(f"gain0 must have shape (n_freq={n_freq}, n_ant={n_ant}), got {g0.shape}")
    if v0.shape[0] != n_freq:
        raise ValueError(f"vis0 must have shape (n_freq={n_freq}, n_group), got {v0.shape}")
    if not (np.all(np.isfinite(g0)) and np.all(np.isfinite(v0))):
        raise ValueError("gain0 and vis0 must be finite")
    if np.any(g0 == 0):
        raise ValueError("gain0 contains zero gains")
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol}")
    if max_iter < 0:
        raise ValueError(f"max_iter must be non-negative, got {max_iter}")


def _prepare(v: np.ndarray, w_all: np.ndarray, plan: RedcalPlan) -> _Problem:
    """The kept baselines' data (oriented) and weights, with the plan's index structures."""
    d = v[:, plan.keep]
    if plan.flip.any():
        d[:, plan.flip] = np.conj(d[:, plan.flip])
    w = w_all[:, plan.keep]
    if w.shape[0] > 1:  # per-channel weights: the plan checked only their union
        _check_coverage(plan.baselines.a, plan.baselines.b, w, plan.n_ant)
    return _Problem(d=d, w=w, used_groups=plan.used_groups, plan=plan.baselines, bases=plan.bases)


def _empty_result(g0: np.ndarray, v0: np.ndarray, max_iter: int) -> LincalResult:
    n_freq = g0.shape[0]
    return LincalResult(
        gain=g0.copy(),
        vis=v0.copy(),
        chisq=np.zeros(n_freq),
        n_iter=np.zeros(n_freq, dtype=np.int64),
        converged=np.zeros(n_freq, dtype=bool),
        chisq_history=np.full((max_iter + 1, n_freq), np.nan),
        group_used=np.zeros(v0.shape, dtype=bool),
        n_factor=np.zeros(n_freq, dtype=np.int64),
    )


def _solve_chunk(prob: _Problem, res: LincalResult, sl: slice, tol: float, max_iter: int) -> None:
    """Iterate the channels ``sl`` to convergence and store them in ``res``."""
    d = prob.d[sl]
    w = rows_of(prob.w, sl, d.shape)
    groups = prob.used_groups
    st = gn.ChunkState.start(d, w, res.gain[sl].copy(), res.vis[sl][:, groups].copy(), prob.plan, tol)
    has_weight = prob.plan.group_sums(w) > 0
    res.group_used[sl, groups] = has_weight
    chan = np.arange(sl.start, sl.stop)
    res.chisq_history[0, sl] = st.chi
    res.chisq[sl] = st.chi
    for it in range(max_iter):
        if st.chan.size == 0:
            break
        stopped = _iterate(st, prob, res, chan, it, tol)
        if stopped.any():
            _store(st, res, chan, has_weight, groups, stopped)
            st.keep(np.flatnonzero(~stopped))
    _store(st, res, chan, has_weight, groups, np.ones(st.chan.size, dtype=bool))


def _iterate(st: gn.ChunkState, prob: _Problem, res: LincalResult, chan: np.ndarray, it: int, tol: float):
    """One step for every row of ``st``; returns the rows that stop (converged or failed)."""
    gn.refresh_factors(st, prob.plan, prob.bases)
    step = gn.direction(st, prob.plan, prob.bases)
    t, ok, dchi, chi_new = gn.line_search(st, step, prob.plan)
    stopped = ~ok
    res.converged[chan[st.chan[~ok]]] = step.size[~ok] < tol  # failed: converged only if resolved
    acc = np.flatnonzero(ok)
    if acc.size:
        chi_old = gn.accept(st, step, acc, t, chi_new)
        update = t[acc] * step.size[acc]
        done = gn.converged(dchi[acc], chi_old, st.floor[acc], update, tol)
        gn.plan_refresh(st, acc, update, t, tol)
        ch = chan[st.chan[acc]]
        res.n_iter[ch] += 1
        res.chisq_history[it + 1, ch] = st.chi[acc]
        res.converged[ch[done]] = True
        stopped[acc[done]] = True
    return stopped


def _store(st: gn.ChunkState, res: LincalResult, chan: np.ndarray, has_weight, groups, rows: np.ndarray) -> None:
    """Copy the solution of the rows ``rows`` (boolean) of ``st`` into ``res``."""
    if not rows.any():
        return
    local = st.chan[rows]
    ch = chan[local]
    res.gain[ch] = st.g[rows]
    vis = res.vis[ch]
    vis[:, groups] = np.where(has_weight[local], st.v[rows], vis[:, groups])
    res.vis[ch] = vis
    res.chisq[ch] = st.chi[rows]
    res.n_factor[ch] = st.n_factor[rows]

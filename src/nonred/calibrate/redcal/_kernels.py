"""Compiled loops of lincal: the per-baseline passes of one iteration and the Schur-complement assembly.

Every lincal iteration needs a handful of sums over the ~10^4-10^5
baselines of a channel (group sums, antenna sums, the exact change of
``chi^2``). Written with numpy, each sum and each product is its own pass
over per-baseline arrays (about 45 per iteration). Here each kernel makes
one pass over the data and weights only: ``c = g_a conj(g_b)``, the model
``c V_g`` and the residual are formed per baseline from the gains and
group visibilities (which stay in the cache), so no per-baseline state is
stored or updated. An iteration whose full step is accepted (the usual
case) makes a single pass: :func:`full_step` forms the visibility step,
evaluates the full step and the gradient at the point it steps to, group by
group while the group's baselines are in the cache. The formulas are those of
:mod:`nonred.calibrate.redcal._gauss_newton`; the results agree with the former
numpy passes to rounding.

Conventions. All baselines are ``s = +1`` ones ordered by group: the
baselines of group ``g`` are ``gstart[g]:gstart[g + 1]``, which makes every
group sum a short, cache-resident loop. ``a``, ``b`` are the antennas of each
baseline; 2-D arrays have one row per channel; ``rows`` selects the rows a
kernel works on (the channels still iterating, or those being halved).
The kernels are compiled with ``fastmath`` (reassociation lets the compiler
vectorise the sums, contraction uses FMA), which changes results only at
the rounding level. The rounding then depends on the CPU the kernels are
compiled for (its SIMD width, whether it has FMA), not on the run: on one
machine with one build the kernels are deterministic, call after call and
process after process (``tests/test_docs.py``), which is the
reproducibility the project promises (``docs/design.md``, "Reproducibility").
Across CPUs the results differ in the last bits anyway, through OpenBLAS's
per-CPU kernels, so dropping reassociation would not buy bit-identical
results there.

The per-baseline pieces that several kernels share (``c = g_a conj(g_b)`` with
the model ``c V_g``, the terms of the group elimination, the exact change of
the model under a step, the visibility-step sum, the scatter of the gradient
to the antennas) are written once, as small functions that numba inlines into
each kernel (``inline="always"``: no call in the loops, the same speed).

The kernels are compiled by numba on first use and cached on disk
(``cache=True``, one build per CPU model), so later processes only load them.
"""

from __future__ import annotations

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
#: The per-baseline pieces shared by the kernels, inlined into them by numba (no call in the loops).
_inline = numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy", inline="always")


@_inline
def _abs2(z):  # pragma: no cover - compiled
    """``|z|^2`` without the square root."""
    return z.real * z.real + z.imag * z.imag


@_inline
def _largest_group(gstart):  # pragma: no cover - compiled
    """The most baselines in one group (the size of the per-group scratch arrays)."""
    size = 0
    for gg in range(gstart.size - 1):
        size = max(size, gstart[gg + 1] - gstart[gg])
    return size


@_inline
def _model(gi, gj, vg):  # pragma: no cover - compiled
    """``c = g_i conj(g_j)`` of a baseline and its model ``c V_g``."""
    c = gi * gj.conjugate()
    return c, c * vg


@_inline
def _gradient_terms(wk, dk, ck, mk):  # pragma: no cover - compiled
    """A baseline's ``w r conj(c)`` and ``w |c|^2`` (``r = d - m``), the terms of the group elimination."""
    return (wk * (dk - mk)) * ck.conjugate(), wk * _abs2(ck)


@_inline
def _scatter_gradient(rhs, r, lo, hi, a, b, u_b, om_b, rh, vc):  # pragma: no cover - compiled
    """Scatter the group's gradient terms to its antennas.

    For each baseline ``e = conj(V_g) (w r conj(c) - w |c|^2 rho_g)`` (``vc = conj(V_g)``, ``rh = rho_g``)
    is added to ``rhs[r, a]`` and ``conj(e)`` to ``rhs[r, b]``.
    """
    for k in range(lo, hi):
        e = (u_b[k - lo] - om_b[k - lo] * rh) * vc
        rhs[r, a[k]] += e
        rhs[r, b[k]] += e.conjugate()


@_inline
def _visibility_sum(w, g2, eps, r, lo, hi, a, b):  # pragma: no cover - compiled
    """``sum_g w |c|^2 (eps_a + conj(eps_b))`` over the group's baselines (``g2 = |g|^2`` of row ``r``)."""
    s = 0.0j
    for k in range(lo, hi):
        s += (w[r, k] * (g2[a[k]] * g2[b[k]])) * (eps[r, a[k]] + eps[r, b[k]].conjugate())
    return s


@_inline
def _step_terms(wk, res, ck, mk, f, dvg):  # pragma: no cover - compiled
    """A baseline's exact model change ``dm = m f + c (1 + f) dV`` and its terms of ``dchi`` and ``chi_new``.

    Returns ``w |dm|^2``, ``w Re(conj(r) dm)`` and ``w |r - dm|^2``.
    """
    dm = mk * f + dvg * (ck * f + ck)
    return wk * _abs2(dm), wk * (res.real * dm.real + res.imag * dm.imag), wk * _abs2(res - dm)


@_jit
def gradient(d, w, g, v, gstart, a, b, big, rho, rhs):  # pragma: no cover - compiled
    """Group elimination and antenna right-hand sides of the Gauss-Newton step.

    Per row and group, with ``c = g_a conj(g_b)`` and ``r = d - c V_g``:
    ``Omega_g = sum w |c|^2``, ``rho_g = sum w r conj(c) / Omega_g`` (0 for
    an unweighted group); then for every baseline
    ``e = conj(V_g) (w r conj(c) - w |c|^2 rho_g)`` is added to ``rhs[a]``
    and its conjugate to ``rhs[b]``. Writes ``big`` (``Omega``), ``rho`` and
    ``rhs`` (amplitude part real, phase part imaginary).
    """
    n_row, n_grp = big.shape
    size = _largest_group(gstart)
    u_b = np.empty(size, dtype=np.complex128)  # w r conj(c) of the group's baselines
    om_b = np.empty(size)  # w |c|^2
    for r in range(n_row):
        rhs[r, :] = 0.0
        for gg in range(n_grp):
            lo, hi = gstart[gg], gstart[gg + 1]
            vg = v[r, gg]
            om = 0.0
            u = 0.0j
            for k in range(lo, hi):
                ck, mk = _model(g[r, a[k]], g[r, b[k]], vg)
                uk, ok = _gradient_terms(w[r, k], d[r, k], ck, mk)
                u_b[k - lo] = uk
                om_b[k - lo] = ok
                om += ok
                u += uk
            rh = u / om if om > 0.0 else 0.0j
            big[r, gg] = om
            rho[r, gg] = rh
            _scatter_gradient(rhs, r, lo, hi, a, b, u_b, om_b, rh, vg.conjugate())


@_jit
def visibility_step(w, g, v, big, rho, eps, gstart, a, b, dv):  # pragma: no cover - compiled
    """``dV_g = rho_g - V_g sum_g w |c|^2 (eps_a + conj(eps_b)) / Omega_g`` (0 for unweighted groups)."""
    n_row, n_grp = big.shape
    g2 = np.empty(g.shape[1])
    for r in range(n_row):
        for i in range(g.shape[1]):
            g2[i] = _abs2(g[r, i])
        for gg in range(n_grp):
            if not big[r, gg] > 0.0:
                dv[r, gg] = 0.0
                continue
            s = _visibility_sum(w, g2, eps, r, gstart[gg], gstart[gg + 1], a, b)
            dv[r, gg] = rho[r, gg] - v[r, gg] * (s / big[r, gg])


@_jit
def trial(d, w, g, v, dv, eps, rows, t, gstart, a, b, dchi, chi_new):  # pragma: no cover - compiled
    """The step scaled by ``t[k]`` on row ``rows[k]``: the exact change of ``chi^2`` and the new ``chi^2``.

    With ``c = g_a conj(g_b)``, ``m = c V_g``, ``r = d - m`` and
    ``f = t (eps_a + conj(eps_b)) + t^2 eps_a conj(eps_b)``, the step
    changes ``c`` to ``c (1 + f)`` and the model by
    ``dm = m f + c (1 + f) t dV_g``, exactly; ``dchi = sum w (|dm|^2 - 2
    Re(conj(r) dm))`` is then free of the cancellation of a difference of
    two large sums, and ``chi_new = sum w |r - dm|^2``.
    """
    n_grp = dv.shape[1]
    for k_row in range(rows.size):
        r = rows[k_row]
        tt = t[k_row]
        unit = tt == 1.0
        acc_dm = 0.0
        acc_cross = 0.0
        acc_new = 0.0
        for gg in range(n_grp):
            vg = v[r, gg]
            dvg = tt * dv[r, gg]
            for k in range(gstart[gg], gstart[gg + 1]):
                ea = eps[r, a[k]]
                ebc = eps[r, b[k]].conjugate()
                if unit:
                    f = ea * ebc + (ea + ebc)
                else:
                    f = tt * (ea + ebc) + (tt * tt) * (ea * ebc)
                ck, mk = _model(g[r, a[k]], g[r, b[k]], vg)
                t_dm, t_cross, t_new = _step_terms(w[r, k], d[r, k] - mk, ck, mk, f, dvg)
                acc_dm += t_dm
                acc_cross += t_cross
                acc_new += t_new
        dchi[k_row] = acc_dm - 2.0 * acc_cross
        chi_new[k_row] = acc_new


@_jit
def residual_power(d, w, g, v, rows, gstart, a, b, out):  # pragma: no cover - compiled
    """``out[k] = sum_b w |d - g_a conj(g_b) V_g|^2`` on row ``rows[k]`` (``chi^2``)."""
    for k_row in range(rows.size):
        r = rows[k_row]
        acc = 0.0
        for gg in range(gstart.size - 1):
            vg = v[r, gg]
            for k in range(gstart[gg], gstart[gg + 1]):
                _, mk = _model(g[r, a[k]], g[r, b[k]], vg)
                acc += w[r, k] * _abs2(d[r, k] - mk)
        out[k_row] = acc


@_jit
def model_weights(w, g, v, rows, gstart, a, b, out):  # pragma: no cover - compiled
    """``out[k, b] = w |g_a g_b V_g|^2`` on row ``rows[k]``: the baseline weights of the normal matrices."""
    for k_row in range(rows.size):
        r = rows[k_row]
        for gg in range(gstart.size - 1):
            vg = v[r, gg]
            v2 = _abs2(vg)
            for k in range(gstart[gg], gstart[gg + 1]):
                out[k_row, k] = w[r, k] * ((_abs2(g[r, a[k]]) * _abs2(g[r, b[k]])) * v2)


@_jit
def schur_terms(q, gstart, a, b, dense_col, row_start, pair_order, s_amp, s_ph, mh_amp, mh_ph):  # pragma: no cover
    """Assemble one channel's Schur complements, all but the Gram product of the dense groups.

    For baseline weights ``q`` (one channel) writes, in the upper triangle
    (``s[x, y]``, ``x <= y``) of ``s_amp`` / ``s_ph``, the pair terms
    ``+-q`` and the degrees of ``P^T Q P`` minus the Gram terms
    ``q_b q_b' / D_g`` of the groups with ``dense_col[g] < 0`` (every
    ordered baseline pair of the group, entries below the diagonal
    dropped), and for the other groups row ``dense_col[g]`` of
    ``(B D^-1/2)^T`` (``mh_amp``: ``+`` on both antennas, ``mh_ph``: ``+``
    on ``a``, ``-`` on ``b``; one contiguous row per group). The pair terms
    are written row by row as the upper triangle is cleared
    (``pair_order[row_start[x]:row_start[x + 1]]`` are the baselines whose
    smaller antenna is ``x``), so that pass streams through the matrices.
    The upper triangles and ``mh`` are overwritten; the lower triangles are
    not referenced.
    """
    n_ant = s_amp.shape[0]
    for x in range(n_ant):
        for y in range(x, n_ant):
            s_amp[x, y] = 0.0
            s_ph[x, y] = 0.0
        for p in range(row_start[x], row_start[x + 1]):
            k = pair_order[p]
            y = max(a[k], b[k])
            s_amp[x, y] += q[k]
            s_ph[x, y] -= q[k]
    deg = np.zeros(n_ant)
    for g in range(gstart.size - 1):
        lo, hi = gstart[g], gstart[g + 1]
        col = dense_col[g]
        if col >= 0:
            mh_amp[col, :] = 0.0
            mh_ph[col, :] = 0.0
        tot = 0.0
        for k in range(lo, hi):
            qk = q[k]
            tot += qk
            deg[a[k]] += qk
            deg[b[k]] += qk
        if not tot > 0.0:
            continue
        inv_sqrt = 1.0 / np.sqrt(tot)
        if col >= 0:
            for k in range(lo, hi):
                qs = q[k] * inv_sqrt
                mh_amp[col, a[k]] += qs
                mh_amp[col, b[k]] += qs
                mh_ph[col, a[k]] += qs
                mh_ph[col, b[k]] -= qs
            continue
        for k1 in range(lo, hi):
            q1 = q[k1] * inv_sqrt
            a1, b1 = a[k1], b[k1]
            for k2 in range(lo, hi):
                p = q1 * (q[k2] * inv_sqrt)
                a2, b2 = a[k2], b[k2]
                if a1 <= a2:
                    s_amp[a1, a2] -= p
                    s_ph[a1, a2] -= p
                if a1 <= b2:
                    s_amp[a1, b2] -= p
                    s_ph[a1, b2] += p
                if b1 <= a2:
                    s_amp[b1, a2] -= p
                    s_ph[b1, a2] += p
                if b1 <= b2:
                    s_amp[b1, b2] -= p
                    s_ph[b1, b2] -= p
    for i in range(n_ant):
        s_amp[i, i] += deg[i]
        s_ph[i, i] += deg[i]


@_jit
def full_step(d, w, g, v, big, rho, eps, gstart, a, b, dv, dchi, chi_new, big_new, rho_new, rhs_new):  # noqa: E501  # pragma: no cover
    """The visibility step, the full step's ``chi^2`` and the gradient at the full step, in one pass.

    Per row and group: ``dV_g`` as :func:`visibility_step` computes it; then,
    for the step at ``t = 1``, the exact ``dchi`` and ``chi_new`` of
    :func:`trial`; then the group elimination and antenna right-hand sides
    of :func:`gradient` at the stepped point ``g (1 + eps)``, ``V + dV``,
    written to ``big_new``, ``rho_new``, ``rhs_new`` (valid for the next
    iteration if the full step is accepted). The three use the same
    baselines of a group one after the other while they are in the cache,
    so one iteration reads the data and weights once instead of three
    times; the formulas and their order of operations are those of the
    three separate kernels (the same inlined pieces).
    """
    n_row, n_grp = big.shape
    n_ant = g.shape[1]
    size = _largest_group(gstart)
    u_b = np.empty(size, dtype=np.complex128)
    om_b = np.empty(size)
    g2 = np.empty(n_ant)
    gn = np.empty(n_ant, dtype=np.complex128)
    for r in range(n_row):
        for i in range(n_ant):
            g2[i] = _abs2(g[r, i])
            gn[i] = g[r, i] * (1.0 + eps[r, i])
        rhs_new[r, :] = 0.0
        acc_dm = 0.0
        acc_cross = 0.0
        acc_new = 0.0
        for gg in range(n_grp):
            lo, hi = gstart[gg], gstart[gg + 1]
            vg = v[r, gg]
            if big[r, gg] > 0.0:
                dvg = rho[r, gg] - vg * (_visibility_sum(w, g2, eps, r, lo, hi, a, b) / big[r, gg])
            else:
                dvg = 0.0j
            dv[r, gg] = dvg
            vn = vg + dvg
            om = 0.0
            u = 0.0j
            for k in range(lo, hi):
                ea = eps[r, a[k]]
                ebc = eps[r, b[k]].conjugate()
                f = ea * ebc + (ea + ebc)
                ck, mk = _model(g[r, a[k]], g[r, b[k]], vg)
                wk, dk = w[r, k], d[r, k]
                t_dm, t_cross, t_new = _step_terms(wk, dk - mk, ck, mk, f, dvg)
                acc_dm += t_dm
                acc_cross += t_cross
                acc_new += t_new
                cn, mn = _model(gn[a[k]], gn[b[k]], vn)
                uk, ok = _gradient_terms(wk, dk, cn, mn)
                u_b[k - lo] = uk
                om_b[k - lo] = ok
                om += ok
                u += uk
            rh = u / om if om > 0.0 else 0.0j
            big_new[r, gg] = om
            rho_new[r, gg] = rh
            _scatter_gradient(rhs_new, r, lo, hi, a, b, u_b, om_b, rh, vn.conjugate())
        dchi[r] = acc_dm - 2.0 * acc_cross
        chi_new[r] = acc_new

"""logcal: redundant calibration linear in log amplitude and phase."""

from __future__ import annotations

import numpy as np

from nonred.calibrate.redcal._arrays import as_vis, as_weights, baseline_arrays, bincount_rows, chunks, orient, rows_of
from nonred.calibrate.redcal.linsys import null_bases, schur_pair, solve_projected
from nonred.calibrate.redcal.plan import RedcalPlan


def logcal(
    vis_obs,
    *,
    ant1,
    ant2,
    bl_group,
    bl_sign=None,
    n_ant: int,
    n_group: int,
    weights=None,
    antpos=None,
    chunk: int | None = None,
    plan: RedcalPlan | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Logarithmic redundant calibration (linear in log amplitude and phase).

    Solves, per channel and by weighted least squares, the two linear
    systems (for an ``s = +1`` baseline; ``s = -1`` ones are reoriented)

        ``ln|V_b| = eta_i + eta_j + ln|V_g|``  and
        ``arg V_b = phi_i - phi_j + psi_g``,

    giving ``g_i = exp(eta_i + i phi_i)`` and ``V_g = |V_g| exp(i psi_g)``.
    The group unknowns are eliminated (their block of the normal matrix is
    diagonal) and the antenna Schur complement is solved for each channel.

    Degeneracies: the amplitude system is blind to a common ``eta`` and the
    phase system to a common phase and to phase gradients over the array;
    the solution returned is the minimum-norm one *in the antenna
    parameters*, i.e. ``sum_i eta_i = 0``, ``sum_i phi_i = 0`` and
    ``sum_i phi_i x_i = 0`` for each position coordinate. (With ``antpos``
    these constraints are imposed exactly through the known null vectors;
    without it the pseudo-inverse is formed from an eigendecomposition.)

    Phases are taken as they come (``numpy.angle``): the phase system is only
    valid when ``phi_i - phi_j + psi_g`` needs no 2 pi unwrapping, i.e. for
    data whose gain phases are already small (or for amplitudes only).

    Parameters
    ----------
    vis_obs : array_like, shape (n_freq, n_bl), complex
    ant1, ant2, bl_group, bl_sign : array_like of int, shape (n_bl,)
    n_ant, n_group : int
    weights : array_like, shape (n_bl,) or (n_freq, n_bl), optional
        Non-negative weights of each equation (the same for the amplitude
        and the phase equation). For data of equal S/N, uniform weights are
        optimal. Baselines of zero weight may have zero data.
    antpos : array_like, shape (n_ant, 3), optional
        Nominal positions, used to name the degenerate directions.
    chunk : int, optional
        Channels processed at once (default: from a memory budget).
    plan : RedcalPlan, optional
        A plan for these baselines (:class:`nonred.calibrate.redcal.plan.RedcalPlan`):
        its validated arrays and degeneracy bases are used (``antpos``
        defaults to the plan's), so a track need not rebuild them; the
        result is the same. Its support need not be that of ``weights``.

    Returns
    -------
    gain : ndarray, shape (n_freq, n_ant), complex
    vis : ndarray, shape (n_freq, n_group), complex
        Groups with zero total weight in a channel are NaN.
    """
    if plan is None:
        a1, a2, grp, sgn, n_ant, n_group = baseline_arrays(ant1, ant2, bl_group, bl_sign, n_ant, n_group)
    else:
        plan.check_baselines(ant1, ant2, bl_group, bl_sign, n_ant, n_group)
        a1, a2, grp, sgn = plan.ant1, plan.ant2, plan.bl_group, plan.bl_sign
        if antpos is not None and not np.array_equal(np.asarray(antpos, dtype=float), plan.antpos):
            raise ValueError("the plan was built for other antenna positions")
    v = as_vis(vis_obs, a1.size)
    n_freq = v.shape[0]
    w_all = as_weights(weights, n_freq, a1.size)
    d, a, b = orient(v, a1, a2, sgn)
    if np.any((np.broadcast_to(w_all, d.shape) > 0) & (d == 0)):
        raise ValueError("logcal: a baseline of non-zero weight has zero visibility (log undefined)")
    if plan is not None:
        bases = plan.bases
    else:
        bases = (None, None) if antpos is None else null_bases(antpos)
    if antpos is not None and bases[0].shape[0] != n_ant:
        raise ValueError(f"antpos has {bases[0].shape[0]} rows, expected n_ant = {n_ant}")
    gain = np.empty((n_freq, n_ant), dtype=np.complex128)
    vis = np.empty((n_freq, n_group), dtype=np.complex128)
    per_channel = 8.0 * (6 * n_ant * n_group + 6 * n_ant * n_ant + 12 * a1.size)
    for sl in chunks(n_freq, chunk, per_channel):
        gain[sl], vis[sl] = _logcal_chunk(d[sl], rows_of(w_all, sl, d[sl].shape), (a, b, grp), n_ant, n_group, bases)
    return gain, vis


def _logcal_chunk(d: np.ndarray, w: np.ndarray, baselines, n_ant: int, n_group: int, bases):
    """Gains and group visibilities of one chunk of channels (oriented data ``d``, weights ``w``)."""
    a, b, grp = baselines
    s_amp, s_ph, tot = schur_pair(w, a, b, grp, n_ant, n_group)
    inv_tot = np.divide(1.0, tot, out=np.zeros_like(tot), where=tot > 0)
    with np.errstate(divide="ignore"):
        y_amp = np.where(w > 0, np.log(np.abs(d)), 0.0)
    y_ph = np.where(w > 0, np.angle(d), 0.0)
    sol = []
    for y, s, sign, basis, what in (
        (y_amp, s_amp, 1.0, bases[0], "logcal amplitude"),
        (y_ph, s_ph, -1.0, bases[1], "logcal phase"),
    ):
        mean = bincount_rows(grp, w * y, n_group) * inv_tot
        wy = w * (y - mean[:, grp])
        rhs = bincount_rows(a, wy, n_ant) + sign * bincount_rows(b, wy, n_ant)
        x = solve_projected(s, rhs, basis, what=what)
        pred = x[:, a] + sign * x[:, b]
        sol.append((x, mean - bincount_rows(grp, w * pred, n_group) * inv_tot))
    (eta, lnamp), (phi, psi) = sol
    return np.exp(eta + 1j * phi), np.where(tot > 0, np.exp(lnamp + 1j * psi), np.nan)

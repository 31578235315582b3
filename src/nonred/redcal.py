"""Redundant-baseline calibration: logcal, lincal, degeneracies, cutoffs.

Data model
----------
``vis_obs`` has shape ``(n_freq, n_bl)``. Baseline ``b`` joins antennas
``i = ant1[b]`` and ``j = ant2[b]`` and belongs to redundant group
``g = bl_group[b]`` with orientation ``s = bl_sign[b]``; its model is

    ``g_i conj(g_j) V_g``          if ``s = +1``,
    ``g_i conj(g_j) conj(V_g)``    if ``s = -1``.

Internally a baseline with ``s = -1`` is turned into an ``s = +1`` one by
conjugating its data and swapping its two antennas (``conj(V_obs_ij)``
is the visibility of the pair ``(j, i)``, whose vector is the group's
canonical one). Gains have shape ``(n_freq, n_ant)`` and unique (group)
visibilities ``(n_freq, n_group)``; every channel is an independent
problem and all solvers are vectorised over channels, in chunks that
bound the memory.

The four degeneracies
---------------------
The model is unchanged by ``g_i -> g_i exp(eta + i (phi0 + k . x_i))``
together with ``V_g -> V_g exp(-2 eta + i k . b_g)``, where ``x_i`` are the
*nominal* antenna positions and ``b_g`` the group's canonical vector
(``x_j - x_i`` of an ``s = +1`` member). [Proof: the product
``g_i conj(g_j)`` picks up ``exp(2 eta + i k . (x_i - x_j)) =
exp(2 eta - i k . b_g)``, which the change of ``V_g`` cancels; for an
``s = -1`` member the conjugated factor cancels in the same way.] For a
planar array this is four real directions (amplitude, overall phase, two
phase gradients); for an array with height variation the gradient along
``up`` is a fifth one and is handled in the same way.

Noise convention (for the thermal-noise checks)
-----------------------------------------------
"Noise N" means the rms of *each real component* of the complex noise
(``n = N (a + i b)`` with ``a, b`` standard normal, so ``E|n|^2 = 2 N^2``).
With that convention ``ln|V_obs|`` has variance ``(N/S)^2`` to first order,
so the logcal amplitude covariance is ``(A^T A)^-1 (N/S)^2`` and
:func:`nonred.layout.thermal_gain_error` (the Table 2 numbers of Orosz et
al. 2019) is the expected scatter of ``ln|g_i|`` in units of ``N/S``.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np
import scipy.linalg
import scipy.signal
import xarray as xr

from nonred.layout import GROUP_TOL, Layout, cutoff_group_mask, minimum_cutoff

__all__ = [
    "LincalResult",
    "model_visibilities",
    "calibrated_visibilities",
    "logcal",
    "lincal",
    "fix_degeneracies",
    "calibrate",
    "relative_gain_error",
    "gain_error_delay_fraction",
    "northwest_antenna",
]

#: Memory budget (bytes) for the per-chunk work arrays when ``chunk`` is None.
CHUNK_BYTES = 256 * 2**20
#: Largest number of step halvings of the lincal line search.
MAX_HALVINGS = 30


# --------------------------------------------------------------------------
# input checking and small helpers
# --------------------------------------------------------------------------


def _baseline_arrays(ant1, ant2, bl_group, bl_sign, n_ant: int | None, n_group: int | None):
    """Validate the baseline description; return int arrays and sizes."""
    a1 = np.asarray(ant1)
    a2 = np.asarray(ant2)
    grp = np.asarray(bl_group)
    sgn = np.ones(a1.shape, dtype=np.int64) if bl_sign is None else np.asarray(bl_sign)
    for name, arr in (("ant1", a1), ("ant2", a2), ("bl_group", grp), ("bl_sign", sgn)):
        if arr.ndim != 1:
            raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
        if arr.size and not np.issubdtype(arr.dtype, np.integer):
            if not np.all(arr == np.round(arr)):
                raise ValueError(f"{name} must hold integers")
    if not (a1.size == a2.size == grp.size == sgn.size):
        raise ValueError(
            f"ant1, ant2, bl_group and bl_sign must have equal lengths, got "
            f"{a1.size}, {a2.size}, {grp.size}, {sgn.size}"
        )
    a1, a2, grp, sgn = (x.astype(np.int64) for x in (a1, a2, grp, sgn))
    if np.any((sgn != 1) & (sgn != -1)):
        raise ValueError("bl_sign must be +1 or -1")
    if np.any(a1 == a2):
        raise ValueError("a baseline joins an antenna to itself (ant1 == ant2)")
    if a1.size and min(a1.min(), a2.min(), grp.min()) < 0:
        raise ValueError("antenna and group indices must be non-negative")
    if n_ant is None:
        n_ant = int(max(a1.max(), a2.max())) + 1 if a1.size else 0
    if n_group is None:
        n_group = int(grp.max()) + 1 if grp.size else 0
    if a1.size and max(a1.max(), a2.max()) >= n_ant:
        raise ValueError(f"an antenna index exceeds n_ant - 1 = {n_ant - 1}")
    if grp.size and grp.max() >= n_group:
        raise ValueError(f"a group index exceeds n_group - 1 = {n_group - 1}")
    return a1, a2, grp, sgn, int(n_ant), int(n_group)


def _as_vis(vis_obs, n_bl: int) -> np.ndarray:
    v = np.asarray(vis_obs)
    if v.ndim == 1:
        v = v[None, :]
    if v.ndim != 2 or v.shape[1] != n_bl:
        raise ValueError(f"vis_obs must have shape (n_freq, n_bl={n_bl}), got {np.shape(vis_obs)}")
    if not np.all(np.isfinite(v)):
        raise ValueError("vis_obs contains non-finite values")
    return v.astype(np.complex128, copy=False)


def _as_weights(weights, n_freq: int, n_bl: int) -> np.ndarray:
    """Weights as an array broadcastable to (n_freq, n_bl): shape (1|n_freq, n_bl)."""
    if weights is None:
        return np.ones((1, n_bl))
    w = np.asarray(weights, dtype=float)
    if w.ndim == 1:
        w = w[None, :]
    if w.ndim != 2 or w.shape[1] != n_bl or w.shape[0] not in (1, n_freq):
        raise ValueError(
            f"weights must have shape (n_bl={n_bl},) or (n_freq={n_freq}, n_bl={n_bl}), got {np.shape(weights)}"
        )
    if not np.all(np.isfinite(w)):
        raise ValueError("weights must be finite")
    if np.any(w < 0):
        raise ValueError("weights must be non-negative")
    return w


def _orient(vis: np.ndarray, a1: np.ndarray, a2: np.ndarray, sgn: np.ndarray):
    """Turn every baseline into an ``s = +1`` one (conjugate data, swap antennas)."""
    flip = sgn < 0
    if not flip.any():
        return vis, a1, a2
    d = vis.copy()
    d[:, flip] = np.conj(d[:, flip])
    return d, np.where(flip, a2, a1), np.where(flip, a1, a2)


def _bincount_rows(idx: np.ndarray, weights: np.ndarray, size: int) -> np.ndarray:
    """Row-wise ``bincount``: ``out[c, k] = sum(weights[c, idx == k])``."""
    n_row = weights.shape[0]
    flat = (np.arange(n_row)[:, None] * size + idx[None, :]).ravel()
    return np.bincount(flat, weights=weights.ravel(), minlength=n_row * size).reshape(n_row, size)


def _chunks(n_freq: int, chunk: int | None, per_channel_bytes: float):
    if chunk is None:
        chunk = int(max(1, min(n_freq, CHUNK_BYTES // max(per_channel_bytes, 1))))
    if chunk < 1:
        raise ValueError(f"chunk must be a positive number of channels, got {chunk}")
    for start in range(0, n_freq, chunk):
        yield slice(start, min(start + chunk, n_freq))


def _null_bases(antpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal bases of the degenerate directions in antenna space.

    Returns ``(u_amp, u_phase)``: ``u_amp`` is the normalised all-ones
    vector (overall amplitude), ``u_phase`` spans the overall phase and the
    phase gradients ``k . x_i`` over the nominal positions (three columns
    for a planar array).
    """
    pos = np.asarray(antpos, dtype=float)
    if pos.ndim != 2 or pos.shape[1] not in (2, 3):
        raise ValueError(f"antpos must have shape (n_ant, 3), got {pos.shape}")
    n = pos.shape[0]
    x = np.column_stack([np.ones(n), pos - pos.mean(axis=0)])
    u, s, _ = np.linalg.svd(x, full_matrices=False)
    rank = int(np.count_nonzero(s > 1.0e-9 * s[0]))
    return np.full((n, 1), 1.0 / np.sqrt(n)), u[:, :rank]


def _schur_pair(q: np.ndarray, a: np.ndarray, b: np.ndarray, grp: np.ndarray, n_ant: int, n_grp: int):
    """Antenna-block Schur complements of the amplitude- and phase-type systems.

    For each row (channel) of the non-negative baseline weights ``q`` the
    design matrices are ``A_+ = [P_+ | G]`` (``+1`` on both antennas) and
    ``A_- = [P_- | G]`` (``+1`` on ``a``, ``-1`` on ``b``), with ``G`` the
    group indicator. ``G^T Q G = diag(D)`` is diagonal, so eliminating the
    group unknowns leaves ``S = P^T Q P - (P^T Q G) D^-1 (G^T Q P)``.
    ``P^T Q P`` is a sum over the (unique) antenna pairs, ``P^T Q G`` is
    built with scatter-adds and the last term is one matrix product per
    channel.

    Returns
    -------
    s_plus, s_minus : ndarray, shape (n_row, n_ant, n_ant)
    d : ndarray, shape (n_row, n_grp)
        Total weight of each group.
    """
    n_row = q.shape[0]
    deg = _bincount_rows(a, q, n_ant) + _bincount_rows(b, q, n_ant)
    pair = _bincount_rows(a * n_ant + b, q, n_ant * n_ant).reshape(n_row, n_ant, n_ant)
    pair += pair.transpose(0, 2, 1)
    d = _bincount_rows(grp, q, n_grp)
    inv_sqrt = np.divide(1.0, np.sqrt(d), out=np.zeros_like(d), where=d > 0)
    # (P^T Q G) D^-1/2, built directly by one scatter-add per sign.
    qs = q * inv_sqrt[:, grp]
    idx = np.concatenate([a * n_grp + grp, b * n_grp + grp])
    diag = np.arange(n_ant)
    out = []
    for sign in (1.0, -1.0):
        mh = _bincount_rows(idx, np.concatenate([qs, sign * qs], axis=1), n_ant * n_grp)
        mh = mh.reshape(n_row, n_ant, n_grp)
        s = sign * pair - mh @ mh.transpose(0, 2, 1)
        s[:, diag, diag] += deg
        out.append(s)
    return out[0], out[1], d


def _solve_projected(s: np.ndarray, rhs: np.ndarray, basis: np.ndarray | None, *, what: str) -> np.ndarray:
    """Minimum-norm solution of the singular systems ``S x = rhs`` (batched).

    With ``basis`` (orthonormal columns spanning the known null space of
    every ``S``) the system ``(S + c U U^T) x = rhs`` is solved by Cholesky;
    ``c`` is the mean diagonal of ``S``. Because ``rhs`` lies in the range of
    ``S``, the solution has no component along ``U`` and equals
    ``pinv(S) rhs``. Without a basis, ``pinv(S)`` is formed from an
    eigendecomposition, dropping eigenvalues below ``1e-10`` of the largest.
    """
    if basis is None:
        lam, vec = np.linalg.eigh(s)
        keep = lam > 1.0e-10 * lam[:, -1:]
        inv = np.divide(1.0, lam, out=np.zeros_like(lam), where=keep)
        return np.einsum("cij,cj->ci", vec, inv * np.einsum("cji,cj->ci", vec, rhs))
    scale = np.einsum("cii->c", s) / s.shape[-1]
    reg = s + scale[:, None, None] * (basis @ basis.T)[None]
    try:
        low = np.linalg.cholesky(reg)
    except np.linalg.LinAlgError:
        bad = []
        for c in range(reg.shape[0]):
            try:
                np.linalg.cholesky(reg[c])
            except np.linalg.LinAlgError:
                bad.append(c)
        raise ValueError(
            f"the {what} normal matrix is singular beyond the redundant-calibration "
            f"degeneracies in {len(bad)} channel(s) of this chunk (local indices {bad[:10]}): "
            "too few baselines (cutoff below the minimum?) or an antenna on no weighted baseline"
        ) from None
    y = scipy.linalg.solve_triangular(low, rhs[..., None], lower=True)
    return scipy.linalg.solve_triangular(low, y, lower=True, trans="T")[..., 0]


# --------------------------------------------------------------------------
# models and calibrated data
# --------------------------------------------------------------------------


def model_visibilities(gain, vis, *, ant1, ant2, bl_group, bl_sign=None) -> np.ndarray:
    """Model ``g_i conj(g_j) V_g`` (``conj(V_g)`` for ``bl_sign = -1``) per baseline.

    Parameters
    ----------
    gain : array_like, shape (n_freq, n_ant)
    vis : array_like, shape (n_freq, n_group)
    ant1, ant2, bl_group : array_like of int, shape (n_bl,)
    bl_sign : array_like of int, shape (n_bl,), optional
        Orientation of each baseline (default all +1).

    Returns
    -------
    ndarray, shape (n_freq, n_bl), complex
    """
    g = np.atleast_2d(np.asarray(gain, dtype=np.complex128))
    v = np.atleast_2d(np.asarray(vis, dtype=np.complex128))
    a1, a2, grp, sgn, _, _ = _baseline_arrays(ant1, ant2, bl_group, bl_sign, g.shape[1], v.shape[1])
    if g.shape[0] != v.shape[0]:
        raise ValueError(f"gain and vis have different numbers of channels: {g.shape[0]} and {v.shape[0]}")
    vg = v[:, grp]
    vg = np.where(sgn < 0, np.conj(vg), vg)
    return g[:, a1] * np.conj(g[:, a2]) * vg


def calibrated_visibilities(vis_obs, gain, ant1, ant2) -> np.ndarray:
    """Calibrate data with gains: ``V_obs / (g_i conj(g_j))``.

    Parameters
    ----------
    vis_obs : array_like, shape (n_freq, n_bl)
    gain : array_like, shape (n_freq, n_ant)
    ant1, ant2 : array_like of int, shape (n_bl,)

    Returns
    -------
    ndarray, shape (n_freq, n_bl), complex
    """
    v = np.atleast_2d(np.asarray(vis_obs, dtype=np.complex128))
    g = np.atleast_2d(np.asarray(gain, dtype=np.complex128))
    a1 = np.asarray(ant1, dtype=np.int64)
    a2 = np.asarray(ant2, dtype=np.int64)
    if v.shape[0] != g.shape[0] or v.shape[1] != a1.size or a1.shape != a2.shape:
        raise ValueError(
            f"inconsistent shapes: vis_obs {v.shape}, gain {g.shape}, ant1 {a1.shape}, ant2 {a2.shape}"
        )
    gg = g[:, a1] * np.conj(g[:, a2])
    if np.any(gg == 0):
        raise ValueError("a gain is zero; cannot calibrate")
    return v / gg


# --------------------------------------------------------------------------
# logcal
# --------------------------------------------------------------------------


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

    Returns
    -------
    gain : ndarray, shape (n_freq, n_ant), complex
    vis : ndarray, shape (n_freq, n_group), complex
        Groups with zero total weight in a channel are NaN.
    """
    a1, a2, grp, sgn, n_ant, n_group = _baseline_arrays(ant1, ant2, bl_group, bl_sign, n_ant, n_group)
    v = _as_vis(vis_obs, a1.size)
    n_freq = v.shape[0]
    w_all = _as_weights(weights, n_freq, a1.size)
    d, a, b = _orient(v, a1, a2, sgn)
    if np.any((np.broadcast_to(w_all, d.shape) > 0) & (d == 0)):
        raise ValueError("logcal: a baseline of non-zero weight has zero visibility (log undefined)")
    bases = (None, None) if antpos is None else _null_bases(antpos)
    if antpos is not None and bases[0].shape[0] != n_ant:
        raise ValueError(f"antpos has {bases[0].shape[0]} rows, expected n_ant = {n_ant}")
    gain = np.empty((n_freq, n_ant), dtype=np.complex128)
    vis = np.empty((n_freq, n_group), dtype=np.complex128)
    per_channel = 8.0 * (6 * n_ant * n_group + 6 * n_ant * n_ant + 12 * a1.size)
    for sl in _chunks(n_freq, chunk, per_channel):
        dc = d[sl]
        w = np.broadcast_to(w_all if w_all.shape[0] == 1 else w_all[sl], dc.shape)
        w = np.ascontiguousarray(w)
        s_amp, s_ph, tot = _schur_pair(w, a, b, grp, n_ant, n_group)
        inv_tot = np.divide(1.0, tot, out=np.zeros_like(tot), where=tot > 0)
        with np.errstate(divide="ignore"):
            y_amp = np.where(w > 0, np.log(np.abs(dc)), 0.0)
        y_ph = np.where(w > 0, np.angle(dc), 0.0)
        sol = []
        for y, s, sign, basis, what in (
            (y_amp, s_amp, 1.0, bases[0], "logcal amplitude"),
            (y_ph, s_ph, -1.0, bases[1], "logcal phase"),
        ):
            mean = _bincount_rows(grp, w * y, n_group) * inv_tot
            wy = w * (y - mean[:, grp])
            rhs = _bincount_rows(a, wy, n_ant) + sign * _bincount_rows(b, wy, n_ant)
            x = _solve_projected(s, rhs, basis, what=what)
            pred = x[:, a] + sign * x[:, b]
            grp_par = mean - _bincount_rows(grp, w * pred, n_group) * inv_tot
            sol.append((x, grp_par))
        (eta, lnamp), (phi, psi) = sol
        gain[sl] = np.exp(eta + 1j * phi)
        vis[sl] = np.where(tot > 0, np.exp(lnamp + 1j * psi), np.nan)
    return gain, vis


# --------------------------------------------------------------------------
# lincal
# --------------------------------------------------------------------------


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
    """

    gain: np.ndarray
    vis: np.ndarray
    chisq: np.ndarray
    n_iter: np.ndarray
    converged: np.ndarray
    chisq_history: np.ndarray
    group_used: np.ndarray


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
) -> LincalResult:
    """Weighted Gauss-Newton redundant calibration (lincal).

    Minimises, per channel, ``chi^2 = sum_b w_b |V_obs_b - g_i conj(g_j) V_g|^2``
    (Orosz et al. 2019, Eq. 7 with per-baseline weights) over the complex
    gains and the unique visibilities of the groups with non-zero weight.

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
    phase Schur complements evaluated at the current model), solved by
    batched Cholesky. ``dV_g`` then follows in closed form. The update is
    additive: ``g += dg``, ``V += dV``.

    Degeneracies. The amplitude block is singular along ``alpha = const``
    and the phase block along ``beta = phi0 + k . x_i`` (nominal
    positions). A multiple of the projector onto these known null vectors
    is added to each block; as the right-hand side is orthogonal to them,
    the step is the minimum-norm one and does not move along the
    degeneracies (to first order).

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
        Channels solved together (default: from a ~256 MB work budget).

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
    g0 = np.atleast_2d(np.asarray(gain0, dtype=np.complex128))
    v0 = np.atleast_2d(np.asarray(vis0, dtype=np.complex128))
    pos = np.asarray(antpos, dtype=float)
    if pos.ndim != 2 or pos.shape[1] not in (2, 3):
        raise ValueError(f"antpos must have shape (n_ant, 3), got {pos.shape}")
    a1, a2, grp_all, sgn, n_ant, n_group = _baseline_arrays(
        ant1, ant2, bl_group, bl_sign, pos.shape[0], v0.shape[1]
    )
    v = _as_vis(vis_obs, a1.size)
    n_freq = v.shape[0]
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
    w_all = _as_weights(weights, n_freq, a1.size)
    u_amp, u_phase = _null_bases(pos)

    # Keep only baselines with weight somewhere, and groups they touch.
    keep = np.flatnonzero(np.any(w_all > 0, axis=0))
    d_all, a_all, b_all = _orient(v, a1, a2, sgn)
    d_all = d_all[:, keep]
    a, b = a_all[keep], b_all[keep]
    used_groups, grp = np.unique(grp_all[keep], return_inverse=True)
    grp = grp.ravel()
    w_keep = w_all[:, keep]
    n_g, n_b = used_groups.size, keep.size

    # Every antenna must be on a weighted baseline in every channel.
    cover = _bincount_rows(a, np.broadcast_to(w_keep, (w_keep.shape[0], n_b)), n_ant)
    cover += _bincount_rows(b, np.broadcast_to(w_keep, (w_keep.shape[0], n_b)), n_ant)
    lonely = np.flatnonzero(np.any(cover <= 0, axis=0))
    if lonely.size:
        raise ValueError(
            f"antenna(s) {lonely[:10].tolist()} have no baseline of non-zero weight "
            "(in at least one channel); their gains cannot be solved"
        )

    gain = g0.copy()
    vis = v0.copy()
    chisq = np.zeros(n_freq)
    n_iter = np.zeros(n_freq, dtype=np.int64)
    converged = np.zeros(n_freq, dtype=bool)
    history = np.full((max_iter + 1, n_freq), np.nan)
    group_used = np.zeros((n_freq, n_group), dtype=bool)

    per_channel = 8.0 * (7 * n_ant * max(n_g, 1) + 8 * n_ant * n_ant + 30 * n_b)
    for sl in _chunks(n_freq, chunk, per_channel):
        chan = np.arange(n_freq)[sl]
        d = d_all[sl]
        w = np.ascontiguousarray(np.broadcast_to(w_keep if w_keep.shape[0] == 1 else w_keep[sl], d.shape))
        g = gain[sl].copy()
        vv = vis[sl][:, used_groups].copy()
        cc = g[:, a] * np.conj(g[:, b])
        m = cc * vv[:, grp]
        r = d - m
        chi = np.einsum("cb,cb->c", w, (r * np.conj(r)).real)
        floor = tol * np.einsum("cb,cb->c", w, (d * np.conj(d)).real)
        history[0, sl] = chi
        tot_w = _bincount_rows(grp, w, n_g)
        group_used[sl.start : sl.stop, used_groups] = tot_w > 0
        active = np.ones(chan.size, dtype=bool)
        done_conv = np.zeros(chan.size, dtype=bool)
        it_count = np.zeros(chan.size, dtype=np.int64)
        for it in range(max_iter):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            # (views while every channel is active, copies afterwards)
            sel = slice(None) if idx.size == chan.size else idx
            gi, vi, ri, wi, mi, c = g[sel], vv[sel], r[sel], w[sel], m[sel], cc[sel]
            omega = wi * (c * np.conj(c)).real
            big_omega = _bincount_rows(grp, omega, n_g)
            inv_big = np.divide(1.0, big_omega, out=np.zeros_like(big_omega), where=big_omega > 0)
            wrc = wi * ri * np.conj(c)
            rho_bar = (
                _bincount_rows(grp, wrc.real, n_g) + 1j * _bincount_rows(grp, wrc.imag, n_g)
            ) * inv_big
            vg = vi[:, grp]
            q = omega * (vg * np.conj(vg)).real
            e = wi * ri * np.conj(mi) - omega * np.conj(vg) * rho_bar[:, grp]
            s_amp, s_ph, _ = _schur_pair(q, a, b, grp, n_ant, n_g)
            rhs_amp = _bincount_rows(a, e.real, n_ant) + _bincount_rows(b, e.real, n_ant)
            rhs_ph = _bincount_rows(a, e.imag, n_ant) - _bincount_rows(b, e.imag, n_ant)
            alpha = _solve_projected(s_amp, rhs_amp, u_amp, what="lincal amplitude")
            beta = _solve_projected(s_ph, rhs_ph, u_phase, what="lincal phase")
            eps = alpha + 1j * beta
            z = eps[:, a] + np.conj(eps[:, b])
            oz = omega * z
            z_bar = (_bincount_rows(grp, oz.real, n_g) + 1j * _bincount_rows(grp, oz.imag, n_g)) * inv_big
            dv = np.where(big_omega > 0, rho_bar - vi * z_bar, 0.0)

            # Line search on the exactly expanded chi^2 change.
            t = np.ones(idx.size)
            ea, ebc = eps[:, a], np.conj(eps[:, b])
            dvg = dv[:, grp]
            ok = np.zeros(idx.size, dtype=bool)
            dchi = np.zeros(idx.size)
            for _ in range(MAX_HALVINGS + 1):
                todo = np.flatnonzero(~ok)
                if todo.size == 0:
                    break
                tsel = slice(None) if todo.size == idx.size else todo
                tt = t[tsel][:, None]
                ea_t, ebc_t = ea[tsel], ebc[tsel]
                f = tt * (ea_t + ebc_t) + tt**2 * ea_t * ebc_t
                dm = mi[tsel] * f + tt * c[tsel] * dvg[tsel] * (1.0 + f)
                dc = np.einsum(
                    "cb,cb->c", wi[tsel], (dm * np.conj(dm)).real - 2.0 * (np.conj(ri[tsel]) * dm).real
                )
                good = dc <= 0
                dchi[todo[good]] = dc[good]
                ok[todo[good]] = True
                t[todo[~good]] *= 0.5
            full_upd = np.maximum(
                np.max(np.abs(eps), axis=1),
                np.max(np.abs(dv) / np.maximum(np.abs(vi), np.finfo(float).tiny), axis=1, initial=0.0),
            )
            # Channels whose line search failed stop here, unchanged.
            failed = idx[~ok]
            active[failed] = False
            done_conv[failed] = full_upd[~ok] < tol
            acc = idx[ok]
            if acc.size:
                tk = t[ok][:, None]
                g[acc] = gi[ok] * (1.0 + tk * eps[ok])
                vv[acc] = vi[ok] + tk * dv[ok]
                c_new = g[acc][:, a] * np.conj(g[acc][:, b])
                m_new = c_new * vv[acc][:, grp]
                r_new = d[acc] - m_new
                cc[acc], m[acc], r[acc] = c_new, m_new, r_new
                chi_old = chi[acc]
                chi[acc] = np.einsum("cb,cb->c", w[acc], (r_new * np.conj(r_new)).real)
                it_count[acc] += 1
                history[it + 1, chan[acc]] = chi[acc]
                upd = tk[:, 0] * full_upd[ok]
                denom = np.maximum(chi_old, floor[acc])
                rel = np.divide(np.abs(dchi[ok]), denom, out=np.zeros(acc.size), where=denom > 0)
                conv = (rel < tol) & (upd < tol)
                done_conv[acc[conv]] = True
                active[acc[conv]] = False
        gain[sl] = g
        vsl = vis[sl]
        vsl[:, used_groups] = np.where(tot_w > 0, vv, vsl[:, used_groups])
        vis[sl] = vsl
        chisq[sl] = chi
        n_iter[sl] = it_count
        converged[sl] = done_conv
    return LincalResult(
        gain=gain,
        vis=vis,
        chisq=chisq,
        n_iter=n_iter,
        converged=converged,
        chisq_history=history,
        group_used=group_used,
    )


# --------------------------------------------------------------------------
# degeneracies
# --------------------------------------------------------------------------


def fix_degeneracies(gain, vis, *, gain_ref, antpos, group_vector) -> tuple[np.ndarray, np.ndarray]:
    """Move a solution along the degeneracies to match reference gains.

    Per channel, the degenerate transformation
    ``g_i -> g_i exp(eta + i (phi0 + k . x_i))``,
    ``V_g -> V_g exp(-2 eta + i k . b_g)`` (which leaves every model
    visibility unchanged, see the module docstring) is chosen by least
    squares on ``log(g_ref / g)`` over antennas: ``eta`` is the mean of
    ``ln|g_ref_i / g_i|`` and ``(phi0, k)`` the linear fit of
    ``arg(g_ref_i / g_i)`` on the nominal positions ``x_i`` (minimum-norm
    in ``k``, so a planar array gets no vertical gradient). The phase is
    first referred to its circular mean (so any overall phase offset is
    fine), then fitted twice on the wrapped residual; this assumes that the
    phase *gradient* part stays within about +-pi over the array, as for a
    solution started near the reference.

    Parameters
    ----------
    gain : array_like, shape (n_freq, n_ant), complex
    vis : array_like, shape (n_freq, n_group), complex
    gain_ref : array_like, shape (n_freq, n_ant), complex
        Reference gains (the true gains in the pipeline).
    antpos : array_like, shape (n_ant, 3)
        Nominal positions, m.
    group_vector : array_like, shape (n_group, 3)
        Canonical vector of each group (``x_j - x_i`` of its ``s = +1``
        members), m.

    Returns
    -------
    gain, vis : ndarray
        The transformed solution.
    """
    g = np.atleast_2d(np.asarray(gain, dtype=np.complex128))
    v = np.atleast_2d(np.asarray(vis, dtype=np.complex128))
    gr = np.atleast_2d(np.asarray(gain_ref, dtype=np.complex128))
    pos = np.asarray(antpos, dtype=float)
    bvec = np.asarray(group_vector, dtype=float)
    if g.shape != gr.shape:
        raise ValueError(f"gain {g.shape} and gain_ref {gr.shape} differ in shape")
    if pos.ndim != 2 or pos.shape[0] != g.shape[1]:
        raise ValueError(f"antpos must have shape (n_ant={g.shape[1]}, 3), got {pos.shape}")
    if bvec.ndim != 2 or bvec.shape[0] != v.shape[1] or bvec.shape[1] != pos.shape[1]:
        raise ValueError(f"group_vector must have shape (n_group={v.shape[1]}, {pos.shape[1]}), got {bvec.shape}")
    if v.shape[0] != g.shape[0]:
        raise ValueError(f"gain and vis have different numbers of channels: {g.shape[0]} and {v.shape[0]}")
    if np.any(g == 0) or np.any(gr == 0):
        raise ValueError("gains must be non-zero to fix the degeneracies")
    ratio = gr / g
    eta = np.mean(np.log(np.abs(ratio)), axis=1)
    design = np.column_stack([np.ones(pos.shape[0]), pos])
    coef = np.zeros((design.shape[1], g.shape[0]))
    # Start from the circular mean phase, so that a large overall phase
    # offset does not wrap, then fit (twice, on the wrapped residual).
    coef[0] = np.angle(np.sum(ratio / np.abs(ratio), axis=1))
    for _ in range(2):
        resid = np.angle(ratio * np.exp(-1j * (design @ coef).T))
        coef += np.linalg.lstsq(design, resid.T, rcond=None)[0]
    k = coef[1:].T  # (n_freq, 3)
    gain_new = g * np.exp(eta[:, None] + 1j * (design @ coef).T)
    vis_new = v * np.exp(-2.0 * eta[:, None] + 1j * (k @ bvec.T))
    return gain_new, vis_new


# --------------------------------------------------------------------------
# calibration with a baseline-length cutoff
# --------------------------------------------------------------------------


def _parse_cutoff(cutoff) -> float | None:
    if cutoff is None:
        return None
    if isinstance(cutoff, str):
        if cutoff.strip().lower() in ("none", "nocut"):
            return None
        try:
            cutoff = float(cutoff.strip().lower().removeprefix("cut"))
        except ValueError:
            raise ValueError(f"cutoff must be a number, None or 'none', got {cutoff!r}") from None
    cut = float(cutoff)
    if not np.isfinite(cut) or cut <= 0:
        raise ValueError(f"cutoff must be a positive multiple of the separation, got {cutoff!r}")
    return cut


def calibrate(
    vis_obs,
    layout: Layout,
    *,
    cutoff,
    gain0,
    vis0,
    gain_ref,
    weights=None,
    tol: float = 1.0e-10,
    max_iter: int = 100,
    freqs=None,
    chunk: int | None = None,
    vis_units: str = "Jy",
) -> xr.Dataset:
    """Redundantly calibrate with a baseline-length cutoff (Orosz et al. 2019, Sec. 3.1).

    1. Baselines whose group is no longer than ``cutoff * sep`` (inclusive)
       get their weight (default 1), all others weight 0, and
       :func:`lincal` is run from ``(gain0, vis0)``.
    2. The degeneracies are fixed to ``gain_ref`` (:func:`fix_degeneracies`).
    3. Every baseline is calibrated with the fixed gains, oriented to its
       group (conjugated for ``bl_sign = -1``) and averaged per group
       (weighted by ``weights`` if given and non-zero in the group,
       otherwise unweighted); this fills ``vis_sol`` for the groups that
       were not solved (outside the cutoff). Solved groups keep their
       lincal solution.

    Parameters
    ----------
    vis_obs : array_like or xarray.DataArray, shape (n_freq, n_bl), complex
        Observed visibilities (a DataArray's ``freq`` coordinate is used if
        ``freqs`` is not given).
    layout : Layout
    cutoff : float, str or None
        Cutoff in multiples of ``layout.sep``; ``None`` or ``"none"`` for no
        cutoff. Must not be below :func:`nonred.layout.minimum_cutoff`.
    gain0 : array_like, shape (n_freq, n_ant)
        Starting gains (the true gains in the pipeline).
    vis0 : array_like, shape (n_freq, n_group)
        Starting unique visibilities (the error-free ones in the pipeline).
    gain_ref : array_like, shape (n_freq, n_ant)
        Gains whose degenerate components are adopted.
    weights : array_like, shape (n_bl,) or (n_freq, n_bl), optional
        Extra non-negative weights, multiplied by the cutoff mask.
    tol, max_iter, chunk
        Passed to :func:`lincal`.
    freqs : array_like, shape (n_freq,), optional
        Frequencies, Hz (the ``freq`` coordinate).
    vis_units : str
        Units of ``vis_obs`` (``vis_sol`` gets them, ``chisq`` their square).

    Returns
    -------
    xarray.Dataset
        ``gain`` (freq, ant), ``vis_sol`` (freq, group), ``chisq``,
        ``n_iter``, ``converged`` (freq), ``bl_used`` (bl); attributes
        ``cutoff`` (float or ``"none"``), ``n_bl_used``, ``n_group_used``.

    Raises
    ------
    ValueError
        If the cutoff is below the minimum calibratable one.
    """
    if isinstance(vis_obs, xr.DataArray) and freqs is None and "freq" in vis_obs.coords:
        freqs = vis_obs["freq"].values
    v = _as_vis(vis_obs, layout.n_bl)
    n_freq = v.shape[0]
    cut = _parse_cutoff(cutoff)
    if cut is not None:
        minimum = minimum_cutoff(layout)
        if cut < minimum - GROUP_TOL:
            raise ValueError(
                f"cutoff {cut:g} x sep is below the minimum calibratable cutoff "
                f"{minimum:.6g} x sep = {minimum * layout.sep:.6g} m (more baselines are "
                "needed to leave only the four degeneracies)"
            )
    group_mask = cutoff_group_mask(layout, cut)
    w_user = _as_weights(weights, n_freq, layout.n_bl)
    w_solve = w_user * group_mask[layout.bl_group][None, :]
    bl_used = np.any(w_solve > 0, axis=0)
    res = lincal(
        v,
        ant1=layout.ant1,
        ant2=layout.ant2,
        bl_group=layout.bl_group,
        bl_sign=layout.bl_sign,
        antpos=layout.antpos,
        gain0=gain0,
        vis0=vis0,
        weights=w_solve,
        tol=tol,
        max_iter=max_iter,
        chunk=chunk,
    )
    gain, vis = fix_degeneracies(
        res.gain, res.vis, gain_ref=gain_ref, antpos=layout.antpos, group_vector=layout.group_vector
    )
    # Average the calibrated baselines of each group to fill the unsolved groups.
    cal = calibrated_visibilities(v, gain, layout.ant1, layout.ant2)
    cal = np.where(layout.bl_sign[None, :] < 0, np.conj(cal), cal)
    w_avg = np.broadcast_to(w_user, v.shape)
    w_tot = _bincount_rows(layout.bl_group, np.ascontiguousarray(w_avg), layout.n_group)
    use_w = w_tot > 0
    num_w = _bincount_rows(layout.bl_group, np.ascontiguousarray(w_avg * cal.real), layout.n_group) + 1j * (
        _bincount_rows(layout.bl_group, np.ascontiguousarray(w_avg * cal.imag), layout.n_group)
    )
    ones = np.ones_like(v.real)
    cnt = _bincount_rows(layout.bl_group, ones, layout.n_group)
    num_u = _bincount_rows(layout.bl_group, cal.real, layout.n_group) + 1j * _bincount_rows(
        layout.bl_group, cal.imag, layout.n_group
    )
    mean_w = np.divide(num_w, w_tot, out=np.zeros_like(num_w), where=use_w)
    mean_u = num_u / np.maximum(cnt, 1)
    averaged = np.where(use_w, mean_w, mean_u)
    vis_sol = np.where(res.group_used, vis, averaged)

    coords = {}
    if freqs is not None:
        f = np.asarray(freqs, dtype=float)
        if f.shape != (n_freq,):
            raise ValueError(f"freqs must have shape ({n_freq},), got {f.shape}")
        coords["freq"] = ("freq", f, {"units": "Hz"})
    ds = xr.Dataset(
        {
            "gain": (("freq", "ant"), gain, {"units": "1", "long_name": "gain solution, degeneracies fixed to gain_ref"}),
            "vis_sol": (("freq", "group"), vis_sol, {"units": vis_units, "long_name": "unique visibility solution"}),
            "chisq": ("freq", res.chisq, {"units": f"{vis_units}^2", "long_name": "weighted chi^2 of the solve"}),
            "n_iter": ("freq", res.n_iter, {"units": "1"}),
            "converged": ("freq", res.converged, {"units": "1"}),
            "bl_used": ("bl", bl_used, {"units": "1", "long_name": "baseline used in the gain solve"}),
            "group_solved": (
                ("freq", "group"),
                res.group_used,
                {"units": "1", "long_name": "group solved by lincal (else filled by averaging)"},
            ),
        },
        coords=coords,
        attrs={
            "cutoff": "none" if cut is None else cut,
            "n_bl_used": int(bl_used.sum()),
            "n_group_used": int(np.unique(layout.bl_group[bl_used]).size),
            "sep": layout.sep,
            "tol": float(tol),
            "max_iter": int(max_iter),
        },
    )
    return ds


# --------------------------------------------------------------------------
# diagnostics
# --------------------------------------------------------------------------


def relative_gain_error(gain, gain_true) -> np.ndarray:
    """Complex relative gain error ``gain / gain_true - 1``."""
    g = np.asarray(gain, dtype=np.complex128)
    gt = np.asarray(gain_true, dtype=np.complex128)
    if g.shape != gt.shape:
        raise ValueError(f"gain {g.shape} and gain_true {gt.shape} differ in shape")
    if np.any(gt == 0):
        raise ValueError("gain_true contains zeros")
    return g / gt - 1.0


def gain_error_delay_fraction(
    gain, gain_true, freqs, *, delay_min: float = 200e-9, taper: str | None = "blackmanharris"
) -> np.ndarray:
    """Fraction of the relative gain error's power at high delay, per antenna.

    The complex relative error ``gain / gain_true - 1`` of each antenna is
    multiplied by the taper (``scipy.signal.windows.get_window(taper, n,
    fftbins=False)``; ``None`` for none), Fourier transformed over frequency
    and the power ``|.|^2`` summed over delays ``|tau| > delay_min`` divided
    by the power at all delays. Nothing else is removed (no mean, no fit),
    so a constant error contributes at low delay only (through the taper's
    kernel).

    Parameters
    ----------
    gain, gain_true : array_like, shape (n_freq, n_ant)
    freqs : array_like, shape (n_freq,)
        Evenly spaced frequencies, Hz.
    delay_min : float
        Delay threshold, s.
    taper : str or None

    Returns
    -------
    ndarray, shape (n_ant,)
        NaN for an antenna whose error is exactly zero.
    """
    err = relative_gain_error(gain, gain_true)
    if err.ndim == 1:
        err = err[:, None]
    f = np.asarray(freqs, dtype=float)
    if f.ndim != 1 or f.size != err.shape[0] or f.size < 2:
        raise ValueError(f"freqs must have shape (n_freq={err.shape[0]},) with n_freq >= 2")
    df = np.diff(f)
    if not np.allclose(df, df[0], rtol=1e-6, atol=0.0) or df[0] == 0:
        raise ValueError("freqs must be evenly spaced")
    if taper is not None:
        err = err * scipy.signal.windows.get_window(taper, f.size, fftbins=False)[:, None]
    power = np.abs(np.fft.fft(err, axis=0)) ** 2
    delay = np.fft.fftfreq(f.size, d=abs(df[0]))
    high = power[np.abs(delay) > delay_min].sum(axis=0)
    total = power.sum(axis=0)
    return np.divide(high, total, out=np.full(total.shape, np.nan), where=total > 0)


def northwest_antenna(antpos) -> int:
    """Index of the antenna in the array's north-west corner.

    The antenna maximising ``north - east`` (the projection onto the NW
    direction); ties are broken by the lower index. For HERA's hexagon this
    is the west end of the northernmost row.
    """
    pos = np.asarray(antpos, dtype=float)
    if pos.ndim != 2 or pos.shape[1] < 2 or pos.shape[0] == 0:
        raise ValueError(f"antpos must have shape (n_ant, 2 or 3), got {pos.shape}")
    score = np.round(pos[:, 1] - pos[:, 0], 9)
    return int(np.argmax(score))

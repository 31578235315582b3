"""The calibration entry point: lincal with a baseline-length cutoff, degeneracies fixed (Sec. 2.2-3.1).

:func:`calibrate` is the one place the cutoff mask is applied: the
weights of :func:`nonred.calibrate.weighting.solve_weights` come without it.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from nonred.calibrate.redcal._arrays import as_vis, as_weights, chunks, orient, rows_of
from nonred.calibrate.redcal._lincal import LincalResult, lincal
from nonred.calibrate.redcal.degeneracies import fix_degeneracies
from nonred.calibrate.redcal.linsys import spsum
from nonred.calibrate.redcal.model import calibrated_visibilities
from nonred.calibrate.redcal.plan import CalibrationPlan, calibration_plan, layout_key
from nonred.instrument.layout import GROUP_TOL, Layout, cutoff_group_mask, degeneracy_rank_ok, minimum_cutoff
from nonred.names import as_cutoff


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
    plan: CalibrationPlan | None = None,
) -> xr.Dataset:
    """Redundantly calibrate with a baseline-length cutoff (Orosz et al. 2019, Sec. 3.1).

    1. Baselines whose group is no longer than ``cutoff * sep`` (inclusive)
       get their weight (default 1), all others weight 0, and
       :func:`lincal` is run from ``(gain0, vis0)``.
    2. The degeneracies are fixed to ``gain_ref`` (:func:`fix_degeneracies`).
    3. Every baseline is calibrated with the fixed gains, oriented to its
       group (conjugated for ``bl_sign = -1``) and averaged per group
       (weighted by the weights of the solve where they are non-zero in
       the group, otherwise unweighted); this fills ``vis_sol`` for the groups that
       were not solved (outside the cutoff). Solved groups keep their
       lincal solution.

    The weights of the solve, ``weights`` times the cutoff mask, are
    returned as ``bl_weight``; the cutoff is applied here and nowhere else.

    Parameters
    ----------
    vis_obs : array_like or xarray.DataArray, shape (n_freq, n_bl), complex
        Observed visibilities (a DataArray's ``freq`` coordinate is used if
        ``freqs`` is not given).
    layout : Layout
    cutoff : float, str or None
        Cutoff in multiples of ``layout.sep``; ``None``, ``"none"`` or
        ``"nocut"`` for no cutoff, ``"cut{X}"`` for X (read by
        :func:`nonred.names.as_cutoff`). Must not be below
        :func:`nonred.instrument.layout.minimum_cutoff`.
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
    plan : CalibrationPlan, optional
        :func:`nonred.calibrate.redcal.calibration_plan` of ``(layout, cutoff,
        weights)``: what depends only on the layout, the cutoff and the
        support of the weights, shared by the calls of a track (the result
        is identical without it). By default the plan is taken from the
        cache of :func:`calibration_plan` (built on the first call with this
        layout, cutoff and support).

    Returns
    -------
    xarray.Dataset
        ``gain`` (freq, ant), ``vis_sol`` (freq, group), ``chisq``,
        ``n_iter``, ``converged`` (freq), ``bl_used`` (bl), ``bl_weight``
        ((bl,) or (freq, bl), the weights of the solve); attributes
        ``cutoff`` (float or ``"none"``), ``n_bl_used``, ``n_group_used``.

    Raises
    ------
    ValueError
        If the cutoff is below the minimum calibratable one.
    """
    if isinstance(vis_obs, xr.DataArray) and freqs is None and "freq" in vis_obs.coords:
        freqs = vis_obs["freq"].values
    v = as_vis(vis_obs, layout.n_bl)
    cut = as_cutoff(cutoff)
    w_user = as_weights(weights, v.shape[0], layout.n_bl)
    if plan is None:
        plan = calibration_plan(layout, cut, w_user)
    elif plan.cutoff != cut or plan.layout_key != layout_key(layout):
        raise ValueError("the plan was built for another layout or cutoff")
    w_solve = w_user * plan.bl_mask[None, :]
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
        plan=plan.redcal,
    )
    gain, vis = fix_degeneracies(
        res.gain, res.vis, gain_ref=gain_ref, antpos=layout.antpos, group_vector=layout.group_vector
    )
    vis_sol = np.where(res.group_used, vis, _group_means(v, gain, layout, w_solve, plan))
    bl_used = np.any(w_solve > 0, axis=0)
    ds = _calibration_dataset(gain, vis_sol, res, bl_used, freqs, vis_units)
    ds["bl_weight"] = (
        ("bl",) if w_solve.shape[0] == 1 else ("freq", "bl"),
        w_solve[0] if w_solve.shape[0] == 1 else w_solve,
        {"units": "1", "long_name": "baseline weight of the gain solve"},
    )
    ds.attrs.update(
        cutoff="none" if cut is None else cut,
        n_bl_used=int(bl_used.sum()),
        n_group_used=int(np.unique(layout.bl_group[bl_used]).size),
        sep=layout.sep,
        tol=float(tol),
        max_iter=int(max_iter),
    )
    return ds


def _check_cutoff(layout: Layout, cut: float | None) -> None:
    """Refuse a cutoff below the minimum calibratable one.

    One rank test at the cutoff decides (a longer cutoff never adds a
    degeneracy); the minimum itself is searched only for the message.
    """
    if cut is None or degeneracy_rank_ok(layout, cutoff_group_mask(layout, cut)):
        return
    minimum = minimum_cutoff(layout)
    if cut < minimum - GROUP_TOL:
        raise ValueError(
            f"cutoff {cut:g} x sep is below the minimum calibratable cutoff "
            f"{minimum:.6g} x sep = {minimum * layout.sep:.6g} m (more baselines are "
            "needed to leave only the four degeneracies)"
        )


#: Channels x baselines calibrated at once when averaging the groups (bounds the temporaries).
MEAN_BLOCK = 2**18


def _group_means(v: np.ndarray, gain: np.ndarray, layout: Layout, weights: np.ndarray, plan) -> np.ndarray:
    """Mean calibrated visibility of each group, oriented to the group.

    Weighted by ``weights`` where the group has non-zero weight in a
    channel, unweighted otherwise. Computed in blocks of channels.
    """
    n_bl, n_freq = layout.n_bl, v.shape[0]
    to_grp, count = plan.to_group, plan.group_count
    out = np.empty((n_freq, layout.n_group), dtype=np.complex128)
    for sl in chunks(n_freq, max(1, MEAN_BLOCK // max(n_bl, 1)), 1.0):
        d, a, b = orient(v[sl], layout.ant1, layout.ant2, layout.bl_sign)  # conj of a calibrated flip
        cal = calibrated_visibilities(d, gain[sl], a, b)
        w = rows_of(weights, sl, cal.shape)
        w_tot = spsum(w.astype(np.complex128), to_grp).real
        mean_w = np.divide(spsum(w * cal, to_grp), w_tot, out=np.zeros(w_tot.shape, complex), where=w_tot > 0)
        out[sl] = np.where(w_tot > 0, mean_w, spsum(cal, to_grp) / count)
    return out


def _calibration_dataset(gain, vis_sol, res: LincalResult, bl_used, freqs, vis_units: str) -> xr.Dataset:
    """Build the variables and coordinates of :func:`calibrate`'s output."""
    n_freq = gain.shape[0]
    coords = {}
    if freqs is not None:
        f = np.asarray(freqs, dtype=float)
        if f.shape != (n_freq,):
            raise ValueError(f"freqs must have shape ({n_freq},), got {f.shape}")
        coords["freq"] = ("freq", f, {"units": "Hz"})
    long_gain = "gain solution, degeneracies fixed to gain_ref"
    return xr.Dataset(
        {
            "gain": (("freq", "ant"), gain, {"units": "1", "long_name": long_gain}),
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
    )

"""The calibration entry point: lincal with a baseline weighting, degeneracies fixed (Sec. 2.2-3.1).

:func:`calibrate` takes a :class:`nonred.calibrate.weighting.Weighting`, read
once from its name, and the weighting's finished per-baseline weights
(:meth:`~nonred.calibrate.weighting.Weighting.baseline_weights`, zero outside
a binary cutoff): it neither parses a name nor applies a cutoff itself.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from nonred.calibrate.redcal._arrays import as_vis, as_weights, chunks, orient, rows_of
from nonred.calibrate.redcal.degeneracies import fix_degeneracies
from nonred.calibrate.redcal.lincal import LincalResult, lincal
from nonred.calibrate.redcal.linsys import spsum
from nonred.calibrate.redcal.model import calibrated_visibilities
from nonred.calibrate.redcal.plan import CalibrationPlan, calibration_plan, layout_key
from nonred.calibrate.weighting import Weighting
from nonred.instrument.layout import Layout


def calibrate(
    vis_obs,
    layout: Layout,
    *,
    weighting: Weighting,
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
    """Redundantly calibrate with a baseline weighting (Orosz et al. 2019, Sec. 3.1).

    1. :func:`lincal` is run from ``(gain0, vis0)`` with the weighting's
       finished weights: for a binary cutoff, weight 1 (or the inverse noise
       variance) on the baselines whose group is no longer than
       ``cutoff * sep`` (inclusive) and 0 on all others.
    2. The degeneracies are fixed to ``gain_ref`` (:func:`fix_degeneracies`).
    3. Every baseline is calibrated with the fixed gains, oriented to its
       group (conjugated for ``bl_sign = -1``) and averaged per group
       (weighted by the weights of the solve where they are non-zero in
       the group, otherwise unweighted); this fills ``vis_sol`` for the groups that
       were not solved (outside the cutoff). Solved groups keep their
       lincal solution.

    The weights of the solve are returned as ``bl_weight``.

    Parameters
    ----------
    vis_obs : array_like or xarray.DataArray, shape (n_freq, n_bl), complex
        Observed visibilities (a DataArray's ``freq`` coordinate is used if
        ``freqs`` is not given).
    layout : Layout
    weighting : Weighting
        :meth:`Weighting.from_name` of ``nocut``, ``cut{X}`` or ``gauss{X}``,
        or :meth:`Weighting.binary` of a cutoff; its cutoff must not be below
        :func:`nonred.instrument.layout.minimum_cutoff`.
    gain0 : array_like, shape (n_freq, n_ant)
        Starting gains (the true gains in the pipeline).
    vis0 : array_like, shape (n_freq, n_group)
        Starting unique visibilities (the error-free ones in the pipeline).
    gain_ref : array_like, shape (n_freq, n_ant)
        Gains whose degenerate components are adopted.
    weights : array_like, shape (n_bl,) or (n_freq, n_bl), optional
        The finished non-negative weights of the solve, zero outside the
        weighting's cutoff (default: ``weighting.baseline_weights(layout)``;
        the pipeline passes them over the noise variance).
    tol, max_iter, chunk
        Passed to :func:`lincal`.
    freqs : array_like, shape (n_freq,), optional
        Frequencies, Hz (the ``freq`` coordinate).
    vis_units : str
        Units of ``vis_obs`` (``vis_sol`` gets them, ``chisq`` their square).
    plan : CalibrationPlan, optional
        :func:`nonred.calibrate.redcal.plan.calibration_plan` of ``(layout, weighting,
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
        If the cutoff is below the minimum calibratable one, or the weights
        are non-zero outside it.
    """
    if isinstance(vis_obs, xr.DataArray) and freqs is None and "freq" in vis_obs.coords:
        freqs = vis_obs["freq"].values
    v = as_vis(vis_obs, layout.n_bl)
    cut = weighting.cutoff
    w_given = weighting.baseline_weights(layout) if weights is None else weights
    w_solve = np.array(as_weights(w_given, v.shape[0], layout.n_bl))  # a copy: bl_weight is the output's own
    if plan is None:
        plan = calibration_plan(layout, weighting, w_solve)
    elif plan.cutoff != cut or plan.layout_key != layout_key(layout):
        raise ValueError("the plan was built for another layout or cutoff")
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

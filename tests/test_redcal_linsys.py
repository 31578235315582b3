"""Tests of lincal's linear algebra (nonred.calibrate.redcal.linsys) and of the factorisation reuse."""

from __future__ import annotations

import numpy as np
import pytest

from nonred.calibrate.redcal import _gauss_newton as gn
from nonred.calibrate.redcal import linsys
from nonred.calibrate.redcal.degeneracies import fix_degeneracies
from nonred.calibrate.redcal.lincal import lincal
from nonred.calibrate.redcal.model import model_visibilities
from nonred.instrument.layout import cutoff_group_mask


def _plan(layout, mask=None):
    keep = np.flatnonzero(np.ones(layout.n_bl, bool) if mask is None else mask)
    keep = keep[np.argsort(layout.bl_group[keep], kind="stable")]  # plans need group-ordered baselines
    used, grp = np.unique(layout.bl_group[keep], return_inverse=True)
    a, b = layout.ant1[keep], layout.ant2[keep]
    return linsys.BaselinePlan.build(a, b, grp.ravel(), layout.n_ant, used.size), used


@pytest.mark.parametrize("sparse_cost", [0.0, 25.0, 1.0e9])
def test_factor_normal_solves_the_dense_schur_complements(small_layout, monkeypatch, sparse_cost):
    """Sparse/blocked assembly + in-place LAPACK factors = pinv of the scatter-add Schur complements."""
    monkeypatch.setattr(linsys, "SPARSE_COST", sparse_cost)
    mask = cutoff_group_mask(small_layout, 3.0)[small_layout.bl_group]
    plan, _ = _plan(small_layout, mask)
    if sparse_cost == 0.0:  # every group scattered pair by pair
        assert plan.n_dense == 0 and plan.n_pairs > 0
    if sparse_cost == 1.0e9:  # every group in the BLAS Gram product
        assert plan.n_dense == plan.n_grp and plan.n_pairs == 0
    rng = np.random.default_rng(3)
    q = rng.uniform(0.1, 5.0, (3, plan.a.size))
    bases = linsys.null_bases(small_layout.antpos)
    s_plus, s_minus, _ = linsys.schur_pair(q, plan.a, plan.b, plan.grp, plan.n_ant, plan.n_grp)
    low_amp, low_ph = np.empty_like(s_plus), np.empty_like(s_minus)
    linsys.factor_normal(q, plan, bases, low_amp, low_ph)
    for s, low, basis in ((s_plus, low_amp, bases[0]), (s_minus, low_ph, bases[1])):
        rhs = np.einsum("cij,cj->ci", s, rng.normal(size=(3, plan.n_ant)))  # in the range of S
        x = linsys.solve_normal(low, rhs)
        x -= (x @ basis) @ basis.T
        for c in range(3):
            expected = np.linalg.pinv(s[c], rcond=1e-10) @ rhs[c]
            np.testing.assert_allclose(x[c], expected, rtol=0, atol=1e-10 * np.abs(expected).max())


def test_a_plan_needs_group_ordered_baselines(small_layout):
    keep = np.flatnonzero(cutoff_group_mask(small_layout, 3.0)[small_layout.bl_group])
    used, grp = np.unique(small_layout.bl_group[keep], return_inverse=True)
    order = np.argsort(grp, kind="stable")[::-1]
    with pytest.raises(ValueError, match="ordered by group"):
        linsys.BaselinePlan.build(
            small_layout.ant1[keep][order], small_layout.ant2[keep][order], grp[order], small_layout.n_ant, used.size
        )
    with pytest.raises(ValueError, match="needs a baseline"):
        linsys.BaselinePlan.build(
            small_layout.ant1[keep], small_layout.ant2[keep], np.sort(grp), small_layout.n_ant, used.size + 1
        )


def test_factor_normal_reports_extra_null_directions(small_layout):
    mask = small_layout.bl_group <= 2  # the shortest groups only: far more than the degeneracies
    plan, _ = _plan(small_layout, mask)
    q = np.ones((2, plan.a.size))
    out = np.empty((2, 2, plan.n_ant, plan.n_ant))
    with pytest.raises(ValueError, match="singular beyond"):
        linsys.factor_normal(q, plan, linsys.null_bases(small_layout.antpos), out[0], out[1])


def _problem(layout, seed):
    rng = np.random.default_rng(seed)
    freqs = np.linspace(140e6, 160e6, 3)
    gt = np.exp(
        rng.normal(0, 0.2, layout.n_ant)[None] + 2j * np.pi * rng.normal(0, 0.5e-9, layout.n_ant)[None] * freqs[:, None]
    )
    vt = rng.normal(size=(freqs.size, layout.n_group)) + 1j * rng.normal(size=(freqs.size, layout.n_group))
    bl = dict(ant1=layout.ant1, ant2=layout.ant2, bl_group=layout.bl_group, bl_sign=layout.bl_sign)
    vo = model_visibilities(gt, vt, **bl)
    vo = vo * (1 + 0.1 * (rng.normal(size=vo.shape) + 1j * rng.normal(size=vo.shape)))  # non-redundant
    return vo, gt, vt, bl


def test_reusing_the_factorisation_reaches_the_gauss_newton_minimum(small_layout, monkeypatch):
    """Chord steps (default) and a new factorisation at every step converge to the same minimum."""
    vo, gt, vt, bl = _problem(small_layout, 5)
    kw = dict(**bl, antpos=small_layout.antpos, gain0=gt, vis0=vt)
    chord = lincal(vo, **kw)
    monkeypatch.setattr(gn, "REFRESH_ABOVE", 0.0)
    newton = lincal(vo, **kw)
    assert chord.converged.all() and newton.converged.all()
    np.testing.assert_array_equal(newton.n_factor, newton.n_iter)  # rebuilt before every step
    assert np.all(chord.n_factor < chord.n_iter)
    fix = dict(gain_ref=gt, antpos=small_layout.antpos, group_vector=small_layout.group_vector)
    g1, v1 = fix_degeneracies(chord.gain, chord.vis, **fix)
    g2, v2 = fix_degeneracies(newton.gain, newton.vis, **fix)
    assert np.abs(g1 - g2).max() < 1e-10
    assert np.abs(v1 - v2).max() < 1e-10 * np.abs(vt).max()
    np.testing.assert_allclose(chord.chisq, newton.chisq, rtol=1e-12)


def test_a_stale_factorisation_still_converges(small_layout, monkeypatch):
    """With the matrices never rebuilt after the first step, lincal still converges (more slowly)."""
    vo, gt, vt, bl = _problem(small_layout, 6)
    kw = dict(**bl, antpos=small_layout.antpos, gain0=gt, vis0=vt)
    ref = lincal(vo, **kw)
    monkeypatch.setattr(gn, "REFRESH_ABOVE", np.inf)
    monkeypatch.setattr(gn, "REFRESH_RATIO", np.inf)
    stale = lincal(vo, **kw, max_iter=300)
    assert stale.converged.all()
    assert np.all(stale.n_factor == 1) and np.all(stale.n_iter >= ref.n_iter)
    fix = dict(gain_ref=gt, antpos=small_layout.antpos, group_vector=small_layout.group_vector)
    g1, _ = fix_degeneracies(stale.gain, stale.vis, **fix)
    g2, _ = fix_degeneracies(ref.gain, ref.vis, **fix)
    assert np.abs(g1 - g2).max() < 1e-9

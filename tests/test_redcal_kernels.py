"""The compiled passes of lincal (nonred.calibrate.redcal._kernels) against their numpy formulas."""

from __future__ import annotations

import numpy as np
import pytest

from nonred.calibrate.redcal import _kernels, linsys
from nonred.instrument.layout import build_layout, cutoff_group_mask


@pytest.fixture(scope="module")
def problem():
    """Group-ordered baselines of a 37-antenna hex with a 3x cutoff, 3 channels of random complex data."""
    lay = build_layout(4, 14.6)
    keep = np.flatnonzero(cutoff_group_mask(lay, 3.0)[lay.bl_group])
    keep = keep[np.argsort(lay.bl_group[keep], kind="stable")]
    used, grp = np.unique(lay.bl_group[keep], return_inverse=True)
    plan = linsys.BaselinePlan.build(lay.ant1[keep], lay.ant2[keep], grp, lay.n_ant, used.size)
    rng = np.random.default_rng(11)
    n = 3

    def cplx(*shape):
        return rng.normal(size=shape) + 1j * rng.normal(size=shape)

    return {
        "plan": plan,
        "d": cplx(n, plan.a.size),
        "w": rng.uniform(0.2, 3.0, (n, plan.a.size)),
        "g": np.exp(0.1 * cplx(n, plan.n_ant)),
        "v": cplx(n, plan.n_grp),
        "eps": 0.05 * cplx(n, plan.n_ant),
    }


def _model(p, g, v):
    plan = p["plan"]
    c = g[:, plan.a] * np.conj(g[:, plan.b])
    return c, c * v[:, plan.grp]


def _group_sum(x, plan):
    out = np.zeros((x.shape[0], plan.n_grp), dtype=x.dtype)
    for r in range(x.shape[0]):
        np.add.at(out[r], plan.grp, x[r])
    return out


def test_gradient_and_visibility_step_match_numpy(problem):
    p, plan = problem, problem["plan"]
    n = p["d"].shape[0]
    big, rho = np.empty((n, plan.n_grp)), np.empty((n, plan.n_grp), complex)
    rhs = np.empty((n, plan.n_ant), complex)
    _kernels.gradient(p["d"], p["w"], p["g"], p["v"], plan.gstart, plan.a, plan.b, big, rho, rhs)
    c, m = _model(p, p["g"], p["v"])
    omega = p["w"] * np.abs(c) ** 2
    u = p["w"] * (p["d"] - m) * np.conj(c)
    big_ref = _group_sum(omega, plan)
    rho_ref = _group_sum(u, plan) / big_ref
    e = (u - omega * rho_ref[:, plan.grp]) * np.conj(p["v"][:, plan.grp])
    rhs_ref = np.zeros_like(rhs)
    for r in range(n):
        np.add.at(rhs_ref[r], plan.a, e[r])
        np.add.at(rhs_ref[r], plan.b, np.conj(e[r]))
    np.testing.assert_allclose(big, big_ref, rtol=1e-12)
    np.testing.assert_allclose(rho, rho_ref, rtol=1e-12)
    np.testing.assert_allclose(rhs, rhs_ref, rtol=0, atol=1e-12 * np.abs(rhs_ref).max())

    dv = np.empty_like(rho)
    _kernels.visibility_step(p["w"], p["g"], p["v"], big, rho, p["eps"], plan.gstart, plan.a, plan.b, dv)
    z = p["eps"][:, plan.a] + np.conj(p["eps"][:, plan.b])
    dv_ref = rho_ref - p["v"] * _group_sum(omega * z, plan) / big_ref
    np.testing.assert_allclose(dv, dv_ref, rtol=0, atol=1e-12 * np.abs(dv_ref).max())


@pytest.mark.parametrize("t", [1.0, 0.5, 0.125])
def test_trial_gives_the_exact_change_of_chi2(problem, t):
    """``dchi`` and ``chi_new`` equal chi^2 recomputed at ``g (1 + t eps)``, ``V + t dV``."""
    p, plan = problem, problem["plan"]
    n = p["d"].shape[0]
    rng = np.random.default_rng(5)
    dv = 0.05 * (rng.normal(size=(n, plan.n_grp)) + 1j * rng.normal(size=(n, plan.n_grp)))
    rows = np.array([2, 0])
    dchi, chi_new = np.empty(2), np.empty(2)
    tt = np.full(2, t)
    _kernels.trial(p["d"], p["w"], p["g"], p["v"], dv, p["eps"], rows, tt, plan.gstart, plan.a, plan.b, dchi, chi_new)
    _, m0 = _model(p, p["g"], p["v"])
    _, m1 = _model(p, p["g"] * (1 + t * p["eps"]), p["v"] + t * dv)
    chi0 = np.sum(p["w"] * np.abs(p["d"] - m0) ** 2, axis=1)[rows]
    chi1 = np.sum(p["w"] * np.abs(p["d"] - m1) ** 2, axis=1)[rows]
    np.testing.assert_allclose(chi_new, chi1, rtol=1e-12)
    np.testing.assert_allclose(dchi, chi1 - chi0, rtol=1e-9)

    out = np.empty(2)
    _kernels.residual_power(p["d"], p["w"], p["g"], p["v"], rows, plan.gstart, plan.a, plan.b, out)
    np.testing.assert_allclose(out, chi0, rtol=1e-12)


def test_model_weights_and_group_sums(problem):
    p, plan = problem, problem["plan"]
    rows = np.array([1])
    q = np.empty((1, plan.a.size))
    _kernels.model_weights(p["w"], p["g"], p["v"], rows, plan.gstart, plan.a, plan.b, q)
    _, m = _model(p, p["g"], p["v"])
    np.testing.assert_allclose(q[0], p["w"][1] * np.abs(m[1]) ** 2, rtol=1e-12)
    np.testing.assert_allclose(plan.group_sums(p["w"]), _group_sum(p["w"], plan), rtol=1e-12)


def test_the_gradient_vanishes_on_exactly_redundant_data(problem):
    """Data equal to the model: no group or antenna residual, to rounding."""
    p, plan = problem, problem["plan"]
    _, m = _model(p, p["g"], p["v"])
    n = m.shape[0]
    big, rho = np.empty((n, plan.n_grp)), np.empty((n, plan.n_grp), complex)
    rhs = np.empty((n, plan.n_ant), complex)
    _kernels.gradient(m, p["w"], p["g"], p["v"], plan.gstart, plan.a, plan.b, big, rho, rhs)
    assert np.abs(rho).max() < 1e-14 * np.abs(p["v"]).max()
    assert np.abs(rhs).max() < 1e-13 * np.abs(m).max() ** 2 * p["w"].max() * plan.a.size

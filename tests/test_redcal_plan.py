"""Tests of the per-(layout, weighting) plans of nonred.calibrate.redcal (RedcalPlan, calibration_plan)."""

from __future__ import annotations

import numpy as np
import pytest

from nonred.calibrate.redcal import plan as plan_mod
from nonred.calibrate.redcal.calibration import calibrate
from nonred.calibrate.redcal.degeneracies import fix_degeneracies
from nonred.calibrate.redcal.lincal import lincal
from nonred.calibrate.redcal.logcal import logcal
from nonred.calibrate.redcal.model import model_visibilities
from nonred.calibrate.redcal.plan import RedcalPlan, calibration_plan
from nonred.calibrate.weighting import Weighting
from nonred.instrument.layout import cutoff_group_mask

# lincal before the plans, the fused step pass and the streamed Schur assembly
# (commit b356123, main), on the problem of _problem(): chi^2 and
# gain / true gain after fixing the degeneracies to the true gains.
_PREVIOUS_CHISQ = 3.321451894211815
_PREVIOUS_RE = [
    9.892675446336269e-01,
    1.017390572661281e00,
    1.002389583608851e00,
    9.972767069128977e-01,
    1.022123266223824e00,
    9.836406671966856e-01,
    9.985346375834345e-01,
    1.022388302926051e00,
    9.992649849043070e-01,
    9.998802832636309e-01,
    9.899434860155384e-01,
    1.002675866142062e00,
    1.007486301469174e00,
    9.996372989740931e-01,
    9.795805625102869e-01,
    1.004296573642055e00,
    9.987395624144105e-01,
    1.021612725154425e00,
    9.880818629628796e-01,
    9.987883205061336e-01,
    1.004250483006049e00,
    1.020930132054563e00,
    1.000941538912511e00,
    9.950147134920511e-01,
    9.937224775068583e-01,
    1.025664318905795e00,
    9.827382155156673e-01,
    1.006651983952312e00,
    1.019189381910958e00,
    9.802760493805821e-01,
    9.683411228091853e-01,
    1.007082823286511e00,
    9.699272323285804e-01,
]
_PREVIOUS_IM = [
    -9.247570656671851e-03,
    -6.236420132586238e-03,
    -2.104266395880073e-02,
    -2.446794968937136e-02,
    -4.090135137598080e-02,
    1.618676264019419e-02,
    -2.529934888503915e-03,
    1.896750055383609e-03,
    2.452502500963914e-02,
    2.381631192917619e-03,
    6.109718306053543e-03,
    2.820701116578661e-02,
    3.399515887978001e-02,
    3.248611990731079e-02,
    8.325384866684870e-03,
    1.116146621656891e-02,
    6.655605202752428e-03,
    -2.106377267627761e-03,
    1.183330301391940e-04,
    -2.235040452508017e-02,
    -2.483033118646297e-02,
    -1.289782344423872e-02,
    3.415620065286677e-02,
    2.653045009774121e-02,
    -1.181499610922587e-02,
    -1.930477898532512e-02,
    -1.306337086389271e-02,
    -2.565907311276736e-02,
    1.316791934648624e-02,
    5.458599811903640e-03,
    -6.482496033400341e-03,
    -2.498546426432767e-03,
    -7.196731404264589e-03,
]


def _bl(layout):
    return dict(ant1=layout.ant1, ant2=layout.ant2, bl_group=layout.bl_group, bl_sign=layout.bl_sign)


def _problem(layout, seed=2019, n_freq=1):
    rng = np.random.default_rng(seed)
    freqs = np.linspace(150e6, 151e6, n_freq)
    gt = np.exp(
        rng.normal(0, 0.2, layout.n_ant)[None] + 2j * np.pi * rng.normal(0, 0.5e-9, layout.n_ant)[None] * freqs[:, None]
    )
    vt = rng.normal(size=(n_freq, layout.n_group)) + 1j * rng.normal(size=(n_freq, layout.n_group))
    vo = model_visibilities(gt, vt, **_bl(layout))
    vo = vo * (1 + 0.05 * (rng.normal(size=vo.shape) + 1j * rng.normal(size=vo.shape)))  # non-redundant
    w = rng.uniform(0.5, 2.0, layout.n_bl)
    return vo, gt, vt, w


def test_lincal_matches_the_previous_implementation(small_layout):
    """The same minimum as lincal before this branch, to 1e-10 (gains and chi^2)."""
    vo, gt, vt, w = _problem(small_layout)
    res = lincal(vo, **_bl(small_layout), antpos=small_layout.antpos, gain0=gt, vis0=vt, weights=w)
    g, _ = fix_degeneracies(
        res.gain, res.vis, gain_ref=gt, antpos=small_layout.antpos, group_vector=small_layout.group_vector
    )
    previous = np.array(_PREVIOUS_RE) + 1j * np.array(_PREVIOUS_IM)
    assert res.converged.all()
    assert np.abs(g[0] / gt[0] - previous).max() < 1e-10
    np.testing.assert_allclose(res.chisq[0], _PREVIOUS_CHISQ, rtol=1e-10)


def test_a_plan_reused_across_data_sets_gives_the_fresh_answer(small_layout):
    """One plan, two data sets (and new weight values of the same support): bit-identical to no plan."""
    mask = cutoff_group_mask(small_layout, 3.0)[small_layout.bl_group]
    plan = RedcalPlan.build(**_bl(small_layout), antpos=small_layout.antpos, weights=mask)
    for seed in (1, 2):
        vo, gt, vt, w = _problem(small_layout, seed, n_freq=3)
        kw = dict(**_bl(small_layout), antpos=small_layout.antpos, gain0=gt, vis0=vt, weights=w * mask)
        fresh = lincal(vo, **kw)
        planned = lincal(vo, **kw, plan=plan)
        assert fresh.converged.all()
        for name in ("gain", "vis", "chisq", "n_iter", "n_factor", "group_used"):
            np.testing.assert_array_equal(getattr(planned, name), getattr(fresh, name))
        g_fresh = logcal(vo, **_bl(small_layout), n_ant=small_layout.n_ant, n_group=small_layout.n_group, weights=mask)
        g_plan = logcal(
            vo, **_bl(small_layout), n_ant=small_layout.n_ant, n_group=small_layout.n_group, weights=mask, plan=plan
        )
        # with the plan logcal uses its degeneracy bases (as with antpos)
        g_pos = logcal(
            vo,
            **_bl(small_layout),
            n_ant=small_layout.n_ant,
            n_group=small_layout.n_group,
            weights=mask,
            antpos=small_layout.antpos,
        )
        np.testing.assert_array_equal(g_plan[0], g_pos[0])
        assert np.abs(g_fresh[0] - g_plan[0]).max() < 1e-8


def test_a_plan_refuses_other_weights_or_baselines(small_layout):
    mask = cutoff_group_mask(small_layout, 3.0)[small_layout.bl_group]
    plan = RedcalPlan.build(**_bl(small_layout), antpos=small_layout.antpos, weights=mask)
    vo, gt, vt, w = _problem(small_layout)
    kw = dict(antpos=small_layout.antpos, gain0=gt, vis0=vt, plan=plan)
    with pytest.raises(ValueError, match="support differs"):
        lincal(vo, **_bl(small_layout), weights=w, **kw)
    other = dict(_bl(small_layout), ant1=small_layout.ant2, ant2=small_layout.ant1)
    with pytest.raises(ValueError, match="other baselines"):
        lincal(vo, **other, weights=w * mask, **kw)


def test_calibrate_with_a_plan_and_its_cache(small_layout, monkeypatch):
    """calibrate: an explicit plan, the cached one and a fresh build give the same dataset."""
    monkeypatch.setattr(plan_mod, "_CACHE", type(plan_mod._CACHE)())
    vo, gt, vt, w = _problem(small_layout, 4, n_freq=2)
    cut3 = Weighting.from_name("cut3")
    w = w * cut3.baseline_weights(small_layout)  # finished: zero outside the cutoff
    kw = dict(weighting=cut3, gain0=gt, vis0=vt, gain_ref=gt, weights=w)
    first = calibrate(vo, small_layout, **kw)
    assert len(plan_mod._CACHE) == 1
    np.testing.assert_array_equal(first["bl_weight"].values, w)
    cached = plan_mod.calibration_plan(small_layout, cut3, w)
    assert cached is next(iter(plan_mod._CACHE.values()))
    again = calibrate(vo, small_layout, **kw, plan=cached)
    fresh = calibrate(vo, small_layout, **kw, plan=calibration_plan(small_layout, cut3, w, cache=False))
    for ds in (again, fresh):
        for name in first.data_vars:
            np.testing.assert_array_equal(ds[name].values, first[name].values)
    with pytest.raises(ValueError, match="another layout or cutoff"):
        calibrate(vo, small_layout, **dict(kw, weighting=Weighting.from_name("cut4")), plan=cached)
    # the default weights are the weighting's own (ones inside the cutoff): the support of w, so the same plan
    plain = calibrate(vo, small_layout, weighting=cut3, gain0=gt, vis0=vt, gain_ref=gt)
    assert len(plan_mod._CACHE) == 1
    np.testing.assert_array_equal(plain["bl_weight"].values, cut3.baseline_weights(small_layout))

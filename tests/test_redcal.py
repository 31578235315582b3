"""Tests of nonred.calibrate.redcal (logcal, lincal, degeneracies, cutoffs) and Figs. 3, 10."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from nonred.calibrate.redcal import plan as redcal_plan
from nonred.calibrate.redcal.calibration import calibrate
from nonred.calibrate.redcal.degeneracies import fix_degeneracies
from nonred.calibrate.redcal.diagnostics import gain_error_delay_fraction, northwest_antenna, relative_gain_error
from nonred.calibrate.redcal.lincal import lincal
from nonred.calibrate.redcal.logcal import logcal
from nonred.calibrate.redcal.model import calibrated_visibilities, model_visibilities
from nonred.calibrate.weighting import Weighting
from nonred.instrument.layout import build_layout, cutoff_group_mask, minimum_cutoff, thermal_gain_error

FREQS = np.linspace(140e6, 160e6, 4)


def _bl(layout):
    return dict(ant1=layout.ant1, ant2=layout.ant2, bl_group=layout.bl_group, bl_sign=layout.bl_sign)


def _truth(layout, rng, freqs=FREQS, *, small_phase=False):
    """Random smooth gains and random group visibilities."""
    n_ant, n_grp, n_f = layout.n_ant, layout.n_group, freqs.size
    gamma = rng.normal(0.0, 0.2, n_ant)
    tau = rng.normal(0.0, 0.5e-9, n_ant)
    if small_phase:
        # no wrapping for logcal: gain phases ~0.1 rad, visibility phases < 1
        tau = rng.normal(0.0, 0.1, n_ant) / (2 * np.pi * freqs.mean())
        vis = np.exp(rng.normal(0.0, 0.5, (n_f, n_grp)) + 1j * rng.uniform(-1.0, 1.0, (n_f, n_grp)))
    else:
        vis = rng.normal(size=(n_f, n_grp)) + 1j * rng.normal(size=(n_f, n_grp))
    gain = np.exp(gamma[None, :] + 2j * np.pi * tau[None, :] * freqs[:, None])
    return gain, vis


def _perturb(x, rng, level):
    return x * (1.0 + level * (rng.normal(size=x.shape) + 1j * rng.normal(size=x.shape)) / np.sqrt(2))


def _fix(layout, gain, vis, ref):
    return fix_degeneracies(gain, vis, gain_ref=ref, antpos=layout.antpos, group_vector=layout.group_vector)


def _lincal(layout, vis_obs, g0, v0, **kw):
    return lincal(vis_obs, **_bl(layout), antpos=layout.antpos, gain0=g0, vis0=v0, **kw)


def _flip_some(layout, vis_obs, rng, frac=0.4):
    """Same data with a random subset of baselines written the other way round."""
    flip = rng.random(layout.n_bl) < frac
    lay = dataclasses.replace(
        layout,
        ant1=np.where(flip, layout.ant2, layout.ant1),
        ant2=np.where(flip, layout.ant1, layout.ant2),
        bl_sign=np.where(flip, -layout.bl_sign, layout.bl_sign),
    )
    data = np.where(flip[None, :], np.conj(vis_obs), vis_obs)
    return lay, data, flip


# ---------------------------------------------------------------- lincal


def test_lincal_recovers_redundant_gains_from_perturbed_start(small_layout):
    rng = np.random.default_rng(11)
    gt, vt = _truth(small_layout, rng)
    vo = model_visibilities(gt, vt, **_bl(small_layout))
    res = _lincal(small_layout, vo, _perturb(gt, rng, 0.1), _perturb(vt, rng, 0.1))
    assert res.converged.all()
    assert res.n_iter.max() < 20
    g, v = _fix(small_layout, res.gain, res.vis, gt)
    assert np.abs(g / gt - 1).max() < 1e-9
    assert np.abs(v / vt - 1).max() < 1e-9
    # exactly redundant data: chi^2 at rounding level
    assert np.all(res.chisq < 1e-20 * np.sum(np.abs(vo) ** 2, axis=1))


def test_lincal_chisq_never_increases(small_layout):
    rng = np.random.default_rng(12)
    gt, vt = _truth(small_layout, rng)
    vo = _perturb(model_visibilities(gt, vt, **_bl(small_layout)), rng, 0.2)  # non-redundant
    res = _lincal(small_layout, vo, _perturb(gt, rng, 0.3), _perturb(vt, rng, 0.3))
    assert res.converged.all()
    hist = res.chisq_history
    for c in range(FREQS.size):
        h = hist[: res.n_iter[c] + 1, c]
        assert np.all(np.isfinite(h)) and np.all(np.isnan(hist[res.n_iter[c] + 1 :, c]))
        # the guard uses the exact chi^2 change; direct sums may differ by rounding only
        assert np.all(np.diff(h) <= 1e-13 * h[:-1])
        assert h[-1] < 0.5 * h[0]
        assert h[-1] == pytest.approx(res.chisq[c], rel=0, abs=0)


def _dense_gauss_newton(layout, vis_obs, weights, g0, v0, n_iter=60):
    """Reference: dense real-valued Gauss-Newton (Eq. 10) with lstsq, one channel."""
    a1, a2, grp = layout.ant1, layout.ant2, layout.bl_group
    n_a, n_g, n_b = layout.n_ant, layout.n_group, layout.n_bl
    sw = np.sqrt(weights)
    g, v = g0.astype(complex).copy(), v0.astype(complex).copy()
    rows = np.arange(n_b)
    for _ in range(n_iter):
        m = g[a1] * np.conj(g[a2]) * v[grp]
        r = vis_obs - m
        # complex derivatives of m w.r.t. Re/Im of g_i, g_j and V_g
        jac = np.zeros((n_b, 2 * n_a + 2 * n_g), dtype=complex)
        di = np.conj(g[a2]) * v[grp]
        dj = g[a1] * v[grp]
        dv = g[a1] * np.conj(g[a2])
        jac[rows, a1] += di
        jac[rows, n_a + a1] += 1j * di
        jac[rows, a2] += dj
        jac[rows, n_a + a2] += -1j * dj
        jac[rows, 2 * n_a + grp] += dv
        jac[rows, 2 * n_a + n_g + grp] += 1j * dv
        big = np.vstack([(sw[:, None] * jac).real, (sw[:, None] * jac).imag])
        rhs = np.concatenate([(sw * r).real, (sw * r).imag])
        x = np.linalg.lstsq(big, rhs, rcond=None)[0]
        g = g + x[:n_a] + 1j * x[n_a : 2 * n_a]
        v = v + x[2 * n_a : 2 * n_a + n_g] + 1j * x[2 * n_a + n_g :]
    m = g[a1] * np.conj(g[a2]) * v[grp]
    return g, v, float(np.sum(weights * np.abs(vis_obs - m) ** 2))


def test_lincal_matches_dense_least_squares_with_general_weights(hex3_layout):
    rng = np.random.default_rng(13)
    freqs = FREQS[:2]
    gt, vt = _truth(hex3_layout, rng, freqs)
    vo = _perturb(model_visibilities(gt, vt, **_bl(hex3_layout)), rng, 0.15)
    w = rng.uniform(0.2, 3.0, (freqs.size, hex3_layout.n_bl))
    res = _lincal(hex3_layout, vo, gt, vt, weights=w)
    assert res.converged.all()
    g, v = _fix(hex3_layout, res.gain, res.vis, gt)
    for c in range(freqs.size):
        g_ref, v_ref, chi_ref = _dense_gauss_newton(hex3_layout, vo[c], w[c], gt[c], vt[c])
        g_ref, v_ref = _fix(hex3_layout, g_ref[None], v_ref[None], gt[c : c + 1])
        assert np.abs(g[c] - g_ref[0]).max() < 1e-10
        assert np.abs(v[c] - v_ref[0]).max() < 1e-10 * np.abs(vt[c]).max()
        assert res.chisq[c] == pytest.approx(chi_ref, rel=1e-10)
        # the minimum is non-trivial: far from the truth
        assert np.abs(g[c] / gt[c] - 1).max() > 1e-3


def test_zero_weight_is_the_same_as_dropping_the_baseline(small_layout):
    rng = np.random.default_rng(14)
    gt, vt = _truth(small_layout, rng)
    vo = _perturb(model_visibilities(gt, vt, **_bl(small_layout)), rng, 0.1)
    w = rng.uniform(0.5, 2.0, small_layout.n_bl)
    drop = rng.random(small_layout.n_bl) < 0.2
    w0 = np.where(drop, 0.0, w)
    g0, v0 = _perturb(gt, rng, 0.05), _perturb(vt, rng, 0.05)
    full = _lincal(small_layout, vo, g0, v0, weights=w0)
    keep = ~drop
    sub = lincal(
        vo[:, keep],
        ant1=small_layout.ant1[keep],
        ant2=small_layout.ant2[keep],
        bl_group=small_layout.bl_group[keep],
        bl_sign=small_layout.bl_sign[keep],
        antpos=small_layout.antpos,
        gain0=g0,
        vis0=v0,
        weights=w[keep],
    )
    np.testing.assert_allclose(full.gain, sub.gain, rtol=0, atol=1e-13)
    np.testing.assert_allclose(full.vis, sub.vis, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(full.n_iter, sub.n_iter)
    np.testing.assert_allclose(full.chisq, sub.chisq, rtol=1e-12)


def test_groups_of_zero_weight_keep_their_start(small_layout):
    rng = np.random.default_rng(15)
    gt, vt = _truth(small_layout, rng)
    vo = _perturb(model_visibilities(gt, vt, **_bl(small_layout)), rng, 0.1)
    mask = cutoff_group_mask(small_layout, 3.0)
    assert not mask.all()
    v0 = _perturb(vt, rng, 0.05)
    res = _lincal(small_layout, vo, gt, v0, weights=mask[small_layout.bl_group].astype(float))
    np.testing.assert_array_equal(res.vis[:, ~mask], v0[:, ~mask])
    assert np.all(res.vis[:, mask] != v0[:, mask])
    np.testing.assert_array_equal(res.group_used, np.broadcast_to(mask, res.group_used.shape))


def test_negative_sign_baselines_are_equivalent(small_layout):
    rng = np.random.default_rng(16)
    gt, vt = _truth(small_layout, rng)
    vo = _perturb(model_visibilities(gt, vt, **_bl(small_layout)), rng, 0.1)
    flipped, data, flip = _flip_some(small_layout, vo, rng)
    assert flip.any() and (flipped.bl_sign < 0).any()
    # the flipped description models the flipped data identically
    m1 = model_visibilities(gt, vt, **_bl(small_layout))
    m2 = model_visibilities(gt, vt, **_bl(flipped))
    np.testing.assert_allclose(np.where(flip, np.conj(m1), m1), m2, rtol=1e-14)
    a = _lincal(small_layout, vo, gt, vt)
    b = _lincal(flipped, data, gt, vt)
    np.testing.assert_allclose(a.gain, b.gain, atol=1e-12)
    np.testing.assert_allclose(a.vis, b.vis, atol=1e-12)


def test_chunking_does_not_change_the_result(small_layout):
    rng = np.random.default_rng(17)
    gt, vt = _truth(small_layout, rng)
    vo = _perturb(model_visibilities(gt, vt, **_bl(small_layout)), rng, 0.1)
    a = _lincal(small_layout, vo, gt, vt, chunk=1)
    b = _lincal(small_layout, vo, gt, vt)
    np.testing.assert_allclose(a.gain, b.gain, atol=1e-13)
    np.testing.assert_array_equal(a.n_iter, b.n_iter)


def test_max_iter_caps_and_reports(small_layout):
    rng = np.random.default_rng(18)
    gt, vt = _truth(small_layout, rng)
    vo = _perturb(model_visibilities(gt, vt, **_bl(small_layout)), rng, 0.2)
    res = _lincal(small_layout, vo, _perturb(gt, rng, 0.2), _perturb(vt, rng, 0.2), max_iter=2)
    assert np.all(res.n_iter == 2) and not res.converged.any()
    assert res.chisq_history.shape == (3, FREQS.size)


def test_lincal_bad_input(small_layout):
    rng = np.random.default_rng(19)
    gt, vt = _truth(small_layout, rng)
    vo = model_visibilities(gt, vt, **_bl(small_layout))
    with pytest.raises(ValueError, match="non-negative"):
        _lincal(small_layout, vo, gt, vt, weights=-np.ones(small_layout.n_bl))
    with pytest.raises(ValueError, match="weights must have shape"):
        _lincal(small_layout, vo, gt, vt, weights=np.ones(small_layout.n_bl - 1))
    with pytest.raises(ValueError, match="gain0 must have shape"):
        _lincal(small_layout, vo, gt[:, :-1], vt)
    with pytest.raises(ValueError, match="zero gains"):
        _lincal(small_layout, vo, np.zeros_like(gt), vt)
    lonely = (small_layout.ant1 == 0) | (small_layout.ant2 == 0)
    with pytest.raises(ValueError, match=r"antenna\(s\) \[0\]"):
        _lincal(small_layout, vo, gt, vt, weights=(~lonely).astype(float))
    # only the shortest group: far more than four degeneracies
    with pytest.raises(ValueError, match="singular beyond"):
        _lincal(small_layout, vo, gt, vt, weights=(small_layout.bl_group <= 2).astype(float))


# ---------------------------------------------------------------- logcal


def test_logcal_exact_on_redundant_data(small_layout):
    rng = np.random.default_rng(21)
    gt, vt = _truth(small_layout, rng, small_phase=True)
    vo = model_visibilities(gt, vt, **_bl(small_layout))
    flipped, data, _ = _flip_some(small_layout, vo, rng)
    kw = dict(n_ant=small_layout.n_ant, n_group=small_layout.n_group)
    gl, vl = logcal(vo, **_bl(small_layout), antpos=small_layout.antpos, **kw)
    ge, ve = logcal(data, **_bl(flipped), **kw)  # eigendecomposition path, with s = -1
    np.testing.assert_allclose(gl, ge, atol=1e-12)
    np.testing.assert_allclose(vl, ve, atol=1e-12)
    # minimum-norm constraint choice
    assert np.abs(np.log(np.abs(gl)).sum(axis=1)).max() < 1e-12
    phase = np.angle(gl)
    assert np.abs(phase.sum(axis=1)).max() < 1e-12
    assert np.abs(phase @ (small_layout.antpos[:, :2] - small_layout.antpos[:, :2].mean(0))).max() < 1e-10
    g, v = _fix(small_layout, gl, vl, gt)
    assert np.abs(g / gt - 1).max() < 1e-12
    assert np.abs(v / vt - 1).max() < 1e-12


def test_thermal_noise_monte_carlo_matches_table2_formula(small_layout):
    """Equal S/N = 100 on every visibility; noise N per real component.

    Then Var(ln|V_obs|) = (N/S)^2, and the std of ln|g_i| over realisations,
    median over antennas, should be thermal_gain_error * N/S.
    """
    rng = np.random.default_rng(22)
    n_real, snr = 60, 100.0
    freqs = np.linspace(140e6, 160e6, 4)
    gt, vt = _truth(small_layout, rng, freqs, small_phase=True)
    gt, vt = np.tile(gt, (n_real, 1)), np.tile(vt, (n_real, 1))  # realisations as channels
    model = model_visibilities(gt, vt, **_bl(small_layout))
    sigma = np.abs(model) / snr
    vo = model + sigma * (rng.normal(size=model.shape) + 1j * rng.normal(size=model.shape))
    expected = thermal_gain_error(small_layout, np.ones(small_layout.n_group, bool)) / snr
    kw = dict(n_ant=small_layout.n_ant, n_group=small_layout.n_group, antpos=small_layout.antpos)
    gl, vl = logcal(vo, **_bl(small_layout), **kw)
    g_log, _ = _fix(small_layout, gl, vl, gt)
    res = _lincal(small_layout, vo, gt, vt, weights=1.0 / sigma**2)
    assert res.converged.all()
    g_lin, _ = _fix(small_layout, res.gain, res.vis, gt)
    for g in (g_log, g_lin):
        scatter = np.std(np.log(np.abs(g / gt)), axis=0)
        assert np.median(scatter) == pytest.approx(expected, rel=0.15)
    # with a cutoff (fewer baselines: larger errors), lincal with binary x noise weights
    cut = minimum_cutoff(small_layout)
    mask = cutoff_group_mask(small_layout, cut)
    expected_cut = thermal_gain_error(small_layout, mask) / snr
    assert expected_cut > 1.2 * expected
    res = _lincal(small_layout, vo, gt, vt, weights=mask[small_layout.bl_group] / sigma**2)
    g_cut, _ = _fix(small_layout, res.gain, res.vis, gt)
    scatter = np.std(np.log(np.abs(g_cut / gt)), axis=0)
    assert np.median(scatter) == pytest.approx(expected_cut, rel=0.15)


# ---------------------------------------------------------------- degeneracies


def _random_degeneracy(layout, rng, n_f):
    eta = rng.normal(0.0, 0.3, n_f)
    phi0 = rng.uniform(-np.pi, np.pi, n_f)
    k = rng.normal(0.0, 0.02, (n_f, 3))
    k[:, 2] = 0.0
    return eta, phi0, k


def test_fix_degeneracies_removes_a_degenerate_transformation(small_layout):
    rng = np.random.default_rng(31)
    gt, vt = _truth(small_layout, rng)
    eta, phi0, k = _random_degeneracy(small_layout, rng, FREQS.size)
    assert np.ptp(small_layout.antpos[:, :2] @ k[:, :2].T, axis=0).max() > 1.0  # gradients of > 1 rad
    g = gt * np.exp(eta[:, None] + 1j * (phi0[:, None] + k @ small_layout.antpos.T))
    v = vt * np.exp(-2 * eta[:, None] + 1j * (k @ small_layout.group_vector.T))
    # the transformed pair is an equally good solution
    np.testing.assert_allclose(
        model_visibilities(g, v, **_bl(small_layout)), model_visibilities(gt, vt, **_bl(small_layout)), rtol=1e-12
    )
    gf, vf = _fix(small_layout, g, v, gt)
    assert np.abs(gf / gt - 1).max() < 1e-12
    assert np.abs(vf / vt - 1).max() < 1e-12


def test_fix_degeneracies_keeps_model_visibilities(small_layout):
    rng = np.random.default_rng(32)
    gt, vt = _truth(small_layout, rng)
    g = _perturb(gt, rng, 0.3)
    v = _perturb(vt, rng, 0.3)
    flipped, _, _ = _flip_some(small_layout, np.zeros((1, small_layout.n_bl)), rng)
    gf, vf = _fix(small_layout, g, v, gt)
    for lay in (small_layout, flipped):
        before = model_visibilities(g, v, **_bl(lay))
        after = model_visibilities(gf, vf, **_bl(lay))
        np.testing.assert_allclose(after, before, rtol=1e-12)
    # the fixed gains have no degenerate component left relative to gt
    ratio = np.log(gf / gt)
    assert np.abs(ratio.real.mean(axis=1)).max() < 1e-12
    design = np.column_stack([np.ones(small_layout.n_ant), small_layout.antpos[:, :2]])
    assert np.abs(design.T @ ratio.imag.T).max() < 1e-10


# ---------------------------------------------------------------- calibrate


def test_calibrate_cutoff_below_minimum_raises(small_layout):
    rng = np.random.default_rng(41)
    gt, vt = _truth(small_layout, rng)
    vo = model_visibilities(gt, vt, **_bl(small_layout))
    minimum = minimum_cutoff(small_layout)
    with pytest.raises(ValueError, match=rf"minimum calibratable cutoff {minimum:.6g} x sep = .* m"):
        calibrate(vo, small_layout, weighting=Weighting.binary(minimum * 0.9), gain0=gt, vis0=vt, gain_ref=gt)
    with pytest.raises(ValueError, match="cutoff must be"):
        Weighting.binary("seven")


def test_calibrate_refuses_weights_outside_the_cutoff(small_layout):
    """The weights of calibrate are the weighting's finished ones: non-zero outside its cutoff is an error."""
    rng = np.random.default_rng(40)
    gt, vt = _truth(small_layout, rng)
    vo = model_visibilities(gt, vt, **_bl(small_layout))
    cut3 = Weighting.from_name("cut3")
    outside = int(np.count_nonzero(cut3.baseline_weights(small_layout) == 0))
    assert outside > 0
    ones = np.ones(small_layout.n_bl)
    message = rf"non-zero on {outside} baseline\(s\) outside the cutoff of weighting 'cut3'"
    with pytest.raises(ValueError, match=message):
        calibrate(vo, small_layout, weighting=cut3, weights=ones, gain0=gt, vis0=vt, gain_ref=gt)


def test_calibrate_fills_excluded_groups(small_layout, monkeypatch):
    rng = np.random.default_rng(42)
    gt, vt = _truth(small_layout, rng)
    flipped, _, flip = _flip_some(small_layout, np.zeros((1, small_layout.n_bl)), rng)
    # nonred.instrument.layout's rank test assumes bl_sign = +1; the flipped description
    # is the same array, so take its minimum cutoff from the original.
    monkeypatch.setattr(redcal_plan, "minimum_cutoff", lambda layout: minimum_cutoff(small_layout))
    m = model_visibilities(gt, vt, **_bl(flipped))
    cut = 3.0
    mask = cutoff_group_mask(flipped, cut)
    assert 0 < mask.sum() < mask.size
    # redundant data, perturbed start: everything recovered, including unsolved groups
    ds = calibrate(
        m,
        flipped,
        weighting=Weighting.binary(cut),
        gain0=_perturb(gt, rng, 0.05),
        vis0=_perturb(vt, rng, 0.05),
        gain_ref=gt,
        freqs=FREQS,
    )
    assert np.abs(ds["gain"].values / gt - 1).max() < 1e-9
    assert np.abs(ds["vis_sol"].values / vt - 1).max() < 1e-9
    np.testing.assert_array_equal(ds["bl_used"].values, mask[flipped.bl_group])
    assert ds.attrs["cutoff"] == cut
    assert ds.attrs["n_bl_used"] == int(mask[flipped.bl_group].sum())
    assert ds.attrs["n_group_used"] == int(mask.sum())
    assert ds["converged"].values.all()
    for name in ("gain", "vis_sol", "chisq", "n_iter", "converged", "bl_used"):
        assert "units" in ds[name].attrs
    np.testing.assert_array_equal(ds["freq"].values, FREQS)
    # non-redundant data: excluded groups hold the mean calibrated visibility
    vo = _perturb(m, rng, 0.1)
    ds = calibrate(vo, flipped, weighting=Weighting.binary(cut), gain0=gt, vis0=vt, gain_ref=gt)
    cal = vo / (ds["gain"].values[:, flipped.ant1] * np.conj(ds["gain"].values[:, flipped.ant2]))
    cal = np.where(flip, np.conj(cal), cal)
    for grp in np.flatnonzero(~mask)[:5]:
        members = flipped.bl_group == grp
        np.testing.assert_allclose(ds["vis_sol"].values[:, grp], cal[:, members].mean(axis=1), rtol=1e-12)
    # with no cutoff every group is solved and attrs say so
    ds = calibrate(vo, flipped, weighting=Weighting.from_name("nocut"), gain0=gt, vis0=vt, gain_ref=gt)
    assert ds.attrs["cutoff"] == "none" and ds.attrs["n_group_used"] == flipped.n_group


def test_calibrated_visibilities(small_layout):
    rng = np.random.default_rng(43)
    gt, vt = _truth(small_layout, rng)
    vo = model_visibilities(gt, vt, **_bl(small_layout))
    cal = calibrated_visibilities(vo, gt, small_layout.ant1, small_layout.ant2)
    np.testing.assert_allclose(cal, vt[:, small_layout.bl_group], rtol=1e-13)


# ---------------------------------------------------------------- diagnostics


def test_relative_gain_error():
    g = np.array([[2.0 + 0j, 1j]])
    np.testing.assert_allclose(relative_gain_error(g, np.array([[1.0, 1.0]])), [[1.0, -1 + 1j]])
    with pytest.raises(ValueError, match="shape"):
        relative_gain_error(g, np.ones((2, 2)))


def test_gain_error_delay_fraction_known_answers():
    n = 100
    freqs = np.linspace(140e6, 160e6, n)
    df = freqs[1] - freqs[0]
    tau = 10 / (n * df)  # an exact DFT bin, ~495 ns
    g_true = np.exp(0.1 + 2j * np.pi * 1e-9 * freqs)[:, None] * np.ones((1, 3))
    err = np.column_stack(
        [
            np.full(n, 1e-3),  # constant
            1e-3 * np.exp(2j * np.pi * tau * (freqs - freqs[0])),  # pure high delay
            1e-3 + 2e-3 * np.exp(2j * np.pi * tau * (freqs - freqs[0])),  # mix, power 1:4
        ]
    )
    g = g_true * (1 + err)
    frac = gain_error_delay_fraction(g, g_true, freqs, taper=None)
    np.testing.assert_allclose(frac, [0.0, 1.0, 0.8], atol=1e-12)
    frac = gain_error_delay_fraction(g, g_true, freqs)  # Blackman-Harris: leakage < 1e-6
    np.testing.assert_allclose(frac, [0.0, 1.0, 0.8], atol=1e-6)
    ones = np.ones((n, 2), complex)
    assert np.isnan(gain_error_delay_fraction(ones, ones, freqs)).all()  # exactly zero error
    with pytest.raises(ValueError, match="evenly spaced"):
        gain_error_delay_fraction(g, g_true, freqs**1.01)


def test_northwest_antenna(hex3_layout):
    i = northwest_antenna(hex3_layout.antpos)
    np.testing.assert_allclose(hex3_layout.antpos[i, :2], [-14.6, np.sqrt(3) * 14.6])
    hera = build_layout(11, 14.6).antpos
    j = northwest_antenna(hera)
    top = hera[:, 1] >= hera[:, 1].max() - 1e-6
    assert top[j] and hera[j, 0] == hera[top, 0].min()


# ---------------------------------------------------------------- figures


def test_gain_figures(hex3_layout):
    import xarray as xr

    from nonred.report.plots.gains import fig03_gain_errors_by_array, fig10_gain_errors_by_cutoff

    rng = np.random.default_rng(51)
    gt, _ = _truth(hex3_layout, rng)
    truth = xr.Dataset({"gain_true": (("freq", "ant"), gt)}, coords={"freq": FREQS})
    cals = {}
    for k, name in enumerate(("half", "hera", "double")):
        g = gt * (1 + 1e-3 * (k + 1) * np.exp(2j * np.pi * FREQS / 7e6))[:, None]
        cals[name] = xr.Dataset({"gain": (("freq", "ant"), g)}, attrs={"sep": 7.3 * 2**k, "cutoff": "none"})
    ant = northwest_antenna(hex3_layout.antpos)
    fig = fig03_gain_errors_by_array(cals, {n: truth for n in cals}, antenna={n: ant for n in cals}, freqs=FREQS)
    top, bottom = fig.axes[:2]
    assert len(top.get_lines()) == 3 + 1  # three arrays and the zero line
    line = top.get_lines()[1]
    np.testing.assert_allclose(line.get_xdata(), FREQS / 1e6)
    np.testing.assert_allclose(line.get_ydata(), (cals["hera"]["gain"].values[:, ant] / gt[:, ant] - 1).real)
    assert "hera (14.6 m)" in [t.get_text() for t in top.get_legend().get_texts()]
    cuts = {f"cut{c}": cals["hera"].assign_attrs(cutoff=float(c)) for c in (3, 6)}
    cuts["nocut"] = cals["hera"]
    fig = fig10_gain_errors_by_cutoff(cuts, truth, antenna=ant)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["3$\\times$", "6$\\times$", "no cutoff"]
    with pytest.raises(ValueError, match="out of range"):
        fig10_gain_errors_by_cutoff(cuts, truth, antenna=99)

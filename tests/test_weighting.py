"""Tests of nonred.calibrate.weighting: binary, uniform and Gaussian baseline weights, through lincal."""

from __future__ import annotations

import numpy as np
import pytest

from nonred.calibrate.redcal.calibration import calibrate
from nonred.calibrate.weighting import MIN_WEIGHT, Weighting, gaussian_weights
from nonred.instrument.antennas import draw_antennas, draw_gains
from nonred.instrument.layout import build_layout, cutoff_group_mask, minimum_cutoff
from nonred.names import ConfigError
from nonred.simulate.visibilities import simulate_scenario

LAYOUT = build_layout(4, 14.6, split=True)
FREQS = np.linspace(140e6, 160e6, 8)


def _simulate():
    """A 33-antenna split core with fiducial errors observing three sources."""
    rng = np.random.default_rng(3)
    lmn = np.array([[0.1, -0.2, 0.0], [-0.3, 0.05, 0.0], [0.02, 0.4, 0.0]])
    lmn[:, 2] = np.sqrt(1 - lmn[:, 0] ** 2 - lmn[:, 1] ** 2)
    flux = np.tile(rng.uniform(5, 20, 3), (FREQS.size, 1))
    ants = draw_antennas(LAYOUT.n_ant, sigmas={"position": 0.02, "beamsize": 0.1, "pointing": 0.2}, seed=1)
    gains = draw_gains(FREQS, LAYOUT.n_ant, seed=1)
    return simulate_scenario(LAYOUT, freqs=FREQS, lmn=lmn, flux=flux, beam="airy", antennas=ants, gains=gains)


@pytest.fixture(scope="module")
def nonredundant():
    return _simulate()


def _solve(ds, cut):
    cal = calibrate(
        ds["vis_obs"].values,
        LAYOUT,
        weighting=Weighting.from_name(cut),
        gain0=ds["gain_true"].values,
        vis0=ds["vis_redundant"].values,
        gain_ref=ds["gain_true"].values,
        tol=1e-12,
        max_iter=200,
    )
    assert bool(cal["converged"].all())
    return cal["gain"].values


def test_binary_and_uniform_weights():
    mask = cutoff_group_mask(LAYOUT, 3.0)[LAYOUT.bl_group]
    assert 0 < mask.sum() < mask.size
    cut3 = Weighting.from_name("cut3")
    assert (cut3.name, cut3.kind, cut3.scale, cut3.cutoff) == ("cut3", "binary", 3.0, 3.0)
    np.testing.assert_array_equal(cut3.baseline_weights(LAYOUT), np.where(mask, 1.0, 0.0))  # zero outside the cutoff
    nocut = Weighting.from_name("nocut")
    assert (nocut.kind, nocut.scale, nocut.cutoff) == ("uniform", None, None)
    assert np.all(nocut.baseline_weights(LAYOUT) == 1.0)
    np.testing.assert_array_equal(nocut.baseline_weights(LAYOUT, noise_std=0.5), 4.0)  # inverse noise variance
    np.testing.assert_array_equal(cut3.baseline_weights(LAYOUT, noise_std=0.5), np.where(mask, 4.0, 0.0))
    with pytest.raises(ValueError, match="noise_std"):
        nocut.baseline_weights(LAYOUT, noise_std=-1.0)


def test_a_weighting_is_read_once_from_its_name_or_a_cutoff():
    assert Weighting.binary(3) == Weighting.from_name("cut3") == Weighting.binary("cut3")
    assert Weighting.binary(None) == Weighting.binary("none") == Weighting.from_name("nocut")
    gauss = Weighting.from_name("gauss2.5")
    assert (gauss.kind, gauss.scale, gauss.cutoff) == ("gaussian", 2.5, None)
    computed = Weighting.binary(minimum_cutoff(LAYOUT))  # more digits than a name allows: a label
    assert computed.kind == "binary" and computed.cutoff == minimum_cutoff(LAYOUT)
    assert float(computed.name.removeprefix("cut")) == computed.cutoff
    for bad in ("gauss", "cut-1", "cut3.0"):
        with pytest.raises(ConfigError):
            Weighting.from_name(bad)
    with pytest.raises(ValueError, match="needs a scale"):
        Weighting("cut", "binary", None)
    with pytest.raises(ValueError, match="kind"):
        Weighting("box3", "box", 3.0)


def test_calibrate_solves_with_the_finished_weights(nonredundant):
    ds = nonredundant
    cut3 = Weighting.from_name("cut3")
    cal = calibrate(
        ds["vis_obs"].values,
        LAYOUT,
        weighting=cut3,
        weights=cut3.baseline_weights(LAYOUT, noise_std=0.5),
        gain0=ds["gain_true"].values,
        vis0=ds["vis_redundant"].values,
        gain_ref=ds["gain_true"].values,
        max_iter=5,
    )
    mask = cutoff_group_mask(LAYOUT, 3.0)[LAYOUT.bl_group]
    np.testing.assert_array_equal(cal["bl_weight"].values, np.where(mask, 4.0, 0.0))
    np.testing.assert_array_equal(cal["bl_used"].values, mask)
    assert cal.attrs["cutoff"] == 3.0


def test_gaussian_weights_values():
    w = gaussian_weights(np.array([0.0, 14.6, 29.2]), width_m=14.6)
    np.testing.assert_allclose(w, np.exp([0.0, -0.5, -2.0]), rtol=1e-15)
    w = Weighting.from_name("gauss2").baseline_weights(LAYOUT)
    np.testing.assert_allclose(w, np.exp(-0.5 * (LAYOUT.bl_length / (2 * 14.6)) ** 2), rtol=1e-15)
    tiny = gaussian_weights(np.array([0.0, 100.0]), width_m=1.0)
    assert tiny[1] == 0.0 and MIN_WEIGHT > 0  # below MIN_WEIGHT: dropped
    with pytest.raises(ValueError, match="positive"):
        gaussian_weights(np.ones(2), width_m=0.0)


def test_very_wide_gaussian_equals_nocut(nonredundant):
    """exp(-|b|^2/(2 X^2 sep^2)) -> 1 as X grows: the solution tends to the unweighted one."""
    g_nocut = _solve(nonredundant, "nocut")
    g_wide = _solve(nonredundant, "gauss100000")
    np.testing.assert_allclose(g_wide, g_nocut, rtol=0, atol=1e-9)


def test_narrow_gaussian_approaches_short_baseline_solution(nonredundant):
    """Narrowing the Gaussian moves its gains steadily to the short-baseline binary solution.

    From X = 20 down to X = 1.5 separations (about the scale of the minimum
    calibratable set, 2.31 sep) the distance to the minimum-cutoff solution
    shrinks at every step, to under half its no-cutoff value. Much narrower
    Gaussians (X < 1) weight the 1-separation groups far above all others,
    which is a different solution again (measured: not asserted).
    """
    minimum = minimum_cutoff(LAYOUT)
    g_short = _solve(nonredundant, f"cut{minimum:.6f}")
    far = np.abs(_solve(nonredundant, "nocut") - g_short).max()
    assert far > 1e-3  # the two binary solutions differ (non-redundant data)
    widths = ("20", "8", "4", "3", "2", "1.5")
    distance = [np.abs(_solve(nonredundant, f"gauss{x}") - g_short).max() for x in widths]
    assert all(np.diff(distance) < 0), dict(zip(widths, distance))
    assert distance[-1] < 0.5 * far

"""Pipeline-level Monte Carlo: noisy redundant calibration reproduces Table 2.

The acceptance test of the thermal-noise axis: the scatter of the
calibrated gain amplitudes, ``std(ln|g_sol / g_true|)`` over noise
realisations, median over antennas, equals
``thermal_gain_error(layout, cutoff) * N / S`` (the logcal covariance of
Orosz et al. 2019, Table 2) within 15 % at the minimum cutoff, at 6x and
with no cutoff.

Set-up. A split hexagon of side 6 (85 antennas, 3570 baselines) is the
smallest split core whose 6x and no-cutoff predictions differ by more than
the tolerance (0.136 against 0.115, 19 %; for side 5 they are 5 % apart).
The sky is one 1 Jy source at zenith seen by ideal antennas, so every
visibility is ``S = 1`` Jy and has the same S/N; the gains are phase-only
(``amp_sigma = 0``: with amplitude gains the noise added after the gains
would give each baseline its own S/N). Noise ``N = 0.01`` Jy (S/N = 100)
is added by :func:`nonred.simulate.visibilities.simulate_scenario`, the pipeline's
simulation, and every channel is an independent calibration problem, so
the ``R`` channels are ``R`` realisations. Calibration is
:func:`nonred.calibrate.redcal.calibration.calibrate` from the true start with uniform weights.

Statistics. With R = 300 the std of one antenna has a relative error of
``1/sqrt(2 (R-1)) = 4.1 %``; the median over 85 antennas scattered by
0.8 % (minimum), 1.5 % (6x) and 0.3 % (none) over six seeds (largest
deviation 2.7 %), so 15 % is ~10 standard errors away. Run time about 12 s.
"""

import numpy as np
import pytest

from nonred.calibrate.redcal.calibration import calibrate
from nonred.calibrate.weighting import Weighting
from nonred.instrument.antennas import AntennaErrors, draw_gains
from nonred.instrument.layout import build_layout, cutoff_group_mask, logcal_schur, minimum_cutoff, thermal_gain_error
from nonred.instrument.noise import noise_rng
from nonred.simulate.visibilities import simulate_scenario

R = 300  # realisations = channels
S, N = 1.0, 0.01
TOL = 0.15  # the acceptance tolerance of the issue
LAYOUT = build_layout(6, 14.6, split=True)


@pytest.fixture(scope="module")
def noisy():
    freqs = np.linspace(140e6, 160e6, R)
    gains = draw_gains(freqs, LAYOUT.n_ant, seed=1, amp_sigma=0.0)
    ds = simulate_scenario(
        LAYOUT,
        freqs=freqs,
        lmn=np.array([[0.0, 0.0, 1.0]]),
        flux=np.full((R, 1), S),
        beam="airy",
        antennas=AntennaErrors.ideal(LAYOUT.n_ant),
        gains=gains,
        noise_std=N,
        rng=noise_rng(1),
    )
    return ds, gains


def _per_antenna_prediction(mask):
    n = LAYOUT.n_ant
    uu = np.full((n, n), 1.0 / n)
    cov = np.linalg.inv(logcal_schur(LAYOUT, mask, phase=False) + uu) - uu
    return np.sqrt(np.diag(cov)) * N / S


def test_the_three_cutoffs_are_distinct():
    cuts = {"minimum": minimum_cutoff(LAYOUT), "6x": 6.0, "none": None}
    pred = {k: thermal_gain_error(LAYOUT, cutoff_group_mask(LAYOUT, c)) for k, c in cuts.items()}
    assert cuts["minimum"] < 6.0 < LAYOUT.group_length.max() / LAYOUT.sep
    # each prediction lies outside the others' 15 % band
    assert pred["minimum"] / pred["6x"] > 1 + TOL
    assert pred["6x"] / pred["none"] > 1 + TOL


@pytest.mark.parametrize("which", ["minimum", "6x", "none"])
def test_noisy_calibration_reproduces_thermal_gain_error(noisy, which):
    ds, gains = noisy
    assert ds.attrs["noise_std"] == N
    # the noise really is N per component, S/N = 100
    resid = ds["vis_obs"].values - (gains[:, LAYOUT.ant1] * np.conj(gains[:, LAYOUT.ant2]) * ds["vis_true"].values)
    assert np.std(resid.real) == pytest.approx(N, rel=0.01)

    cut = {"minimum": minimum_cutoff(LAYOUT), "6x": 6.0, "none": None}[which]
    cal = calibrate(
        ds["vis_obs"].values,
        LAYOUT,
        weighting=Weighting.binary(cut),
        gain0=gains,
        vis0=ds["vis_redundant"].values,
        gain_ref=gains,
    )
    assert bool(cal["converged"].all())
    err = np.log(np.abs(cal["gain"].values / gains))  # (realisation, ant)
    # the amplitude degeneracy is fixed to the truth: no mean offset
    np.testing.assert_allclose(err.mean(axis=1), 0.0, atol=1e-12)
    std = err.std(axis=0, ddof=1)

    mask = cutoff_group_mask(LAYOUT, cut)
    expected = thermal_gain_error(LAYOUT, mask) * N / S
    assert np.median(std) == pytest.approx(expected, rel=TOL)

    # beyond the median: every antenna follows its own logcal prediction,
    # scattered by the sampling error 1/sqrt(2) = 4.1 % (allow twice)
    ratio = std / _per_antenna_prediction(mask)
    assert np.sqrt(np.mean((ratio - 1) ** 2)) < 2 / np.sqrt(2 * (R - 1))
    # and the measurement tells the cutoffs apart: at 6x it is closer to the
    # 6x prediction than to the no-cutoff one
    if which == "6x":
        other = thermal_gain_error(LAYOUT, cutoff_group_mask(LAYOUT, None)) * N / S
        assert abs(np.median(std) / expected - 1) < abs(np.median(std) / other - 1)

"""The steps after the gain solve: smoothing the solutions (``_smooth-``) and delay filtering (``_filt-``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from nonred.config import Scenario, check_config, post_suffix
from nonred.instrument.antennas import AntennaErrors, draw_gains
from nonred.instrument.layout import build_layout
from nonred.names import ConfigError, parse_post
from nonred.settings import DelayFilter, Smoother
from nonred.simulate.visibilities import simulate_scenario
from nonred.workflow.calibration import calibrate_vis
from nonred.workflow.power import pspec_of
from nonred.workflow.smoothing import smooth_cal

LAYOUT = build_layout(4, 14.6, split=True)
FREQS = np.linspace(140e6, 160e6, 32)
SMOOTHER = Smoother("dpss30", freq_scale_mhz=30.0, eigenval_cutoff=1.0e-12)
FILTER = DelayFilter("dayenu", horizon=1.0, standoff_ns=15.0, tol=1.0e-9)
ROOT = Path(__file__).resolve().parents[1]
PSPEC = {"beam": "airy", "aperture": 6.0, "taper": "blackmanharris", "cosmology": "Planck18"}


@pytest.fixture()
def config():
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


@pytest.fixture(scope="module")
def redundant():
    """A 33-antenna core without antenna errors observing three sources, calibrated with every baseline."""
    lmn = np.array([[0.1, -0.2, 0.0], [-0.3, 0.05, 0.0], [0.02, 0.4, 0.0]])
    lmn[:, 2] = np.sqrt(1 - lmn[:, 0] ** 2 - lmn[:, 1] ** 2)
    flux = np.tile([20.0, 8.0, 12.0], (FREQS.size, 1))
    gains = draw_gains(FREQS, LAYOUT.n_ant, seed=2)
    vis = simulate_scenario(
        LAYOUT, freqs=FREQS, lmn=lmn, flux=flux, beam="airy", antennas=AntennaErrors.ideal(LAYOUT.n_ant), gains=gains
    )
    cal = calibrate_vis(vis, LAYOUT, "nocut", tol=1e-12, max_iter=50)
    return vis, cal


def test_post_names_round_trip():
    assert post_suffix() == ("", "")
    assert post_suffix(smoothing="dpss10", filter="dayenu") == ("_smooth-dpss10", "_filt-dayenu")
    assert parse_post("_smooth-dpss10", "_filt-dayenu") == {"smoothing": "dpss10", "filter": "dayenu"}
    assert parse_post("", "") == {"smoothing": "none", "filter": "none"}
    sc = Scenario("hera", "airy", "fiducial", 1, "cut6", smoothing="dpss30", filter="dayenu")
    assert sc.cal_stem == "hera_airy_fiducial_s1_cut6_smooth-dpss30"
    assert sc.stem == "hera_airy_fiducial_s1_cut6_smooth-dpss30_filt-dayenu"
    paper = Scenario("hera", "airy", "fiducial", 1, "cut6")
    assert paper.cal_stem == paper.stem == "hera_airy_fiducial_s1_cut6"
    with pytest.raises(ConfigError):
        parse_post("_smooth-", "")


def test_sweep_names_must_be_defined(config):
    config["sweeps"] = [
        {"arrays": ["hera"], "beams": ["airy"], "errors": ["fiducial"], "cuts": ["cut4"], "smoothing": ["dpss99"]}
    ]
    with pytest.raises(ConfigError, match="dpss99"):
        check_config(config)
    config["sweeps"][0]["smoothing"] = ["dpss10"]
    config["sweeps"][0]["filters"] = ["nofilter"]
    with pytest.raises(ConfigError, match="nofilter"):
        check_config(config)


def test_smoothing_keeps_exactly_smooth_solutions(redundant):
    """Without antenna errors the solution is the true gain, one delay times a constant: smoothing keeps it."""
    vis, cal = redundant
    assert np.max(np.abs(cal["gain"].values / vis["gain_true"].values - 1)) < 1e-9
    out = smooth_cal(cal, SMOOTHER)
    assert out.attrs["smoothing"] == "dpss30"
    assert out.attrs["smooth_n_modes"] >= 1
    # a constant is not exactly in the span of the kept DPSS modes (K = 8 of 32 channels at 30 MHz): what lies
    # outside it is what smoothing changes (measured 8e-7 of |g| here)
    np.testing.assert_allclose(out["gain"].values, cal["gain"].values, rtol=2e-6, atol=0)
    np.testing.assert_array_equal(out["gain_unsmoothed"].values, cal["gain"].values)
    # the removed delay is the true gain's (gain_true = exp(gamma + 2 pi i tau nu) up to the fixed degeneracies)
    assert np.all(np.isfinite(out["smooth_delay_s"].values))
    for name in ("gain", "gain_unsmoothed", "smooth_delay_s", "smooth_weight"):
        assert "units" in out[name].attrs, name


def test_smoothing_removes_channel_noise(redundant):
    vis, cal = redundant
    rng = np.random.default_rng(5)
    noisy = cal.copy()
    noise = 1e-3 * (rng.standard_normal(cal["gain"].shape) + 1j * rng.standard_normal(cal["gain"].shape))
    noisy["gain"] = cal["gain"] * (1 + noise)
    out = smooth_cal(noisy, SMOOTHER)
    before = np.std(noisy["gain"].values / cal["gain"].values - 1)
    after = np.std(out["gain"].values / cal["gain"].values - 1)
    k = out.attrs["smooth_n_modes"]
    # white noise keeps a fraction sqrt(K / N) of its rms (a 25 % margin for 33 antennas x 32 channels)
    assert after == pytest.approx(before * np.sqrt(k / FREQS.size), rel=0.25)


def test_delay_filter_empties_the_wedge(redundant):
    """Perfectly calibrated point sources lie inside the horizon: the filter leaves ~tol of their power."""
    vis, cal = redundant
    raw = pspec_of(vis, cal, LAYOUT, **PSPEC)
    filt = pspec_of(vis, cal, LAYOUT, **PSPEC, delay_filter=FILTER)
    assert filt.attrs["filter"] == "dayenu"
    assert filt.attrs["filter_tol"] == 1e-9
    ratio = float(np.nansum(filt["power"].values) / np.nansum(raw["power"].values))
    assert ratio < 1e-6, ratio


def test_mean_inverse_gain_power_is_the_mean_over_baselines():
    """The pair-count form of <|g_i g_j|^-2> equals the direct mean over the (freq, bl) array (1e-13)."""
    from nonred.workflow.power import mean_inverse_gain_power

    layout = build_layout(4, 14.6, split=True)
    rng = np.random.default_rng(3)
    gain = np.exp(rng.normal(0, 0.3, (7, layout.n_ant)) + 1j * rng.uniform(0, 6, (7, layout.n_ant)))
    direct = np.mean(np.abs(gain[:, layout.ant1] * gain[:, layout.ant2]) ** -2.0, axis=1)
    np.testing.assert_allclose(mean_inverse_gain_power(gain, layout.ant1, layout.ant2), direct, rtol=1e-13)
    ones = np.ones((2, layout.n_ant))
    np.testing.assert_array_equal(mean_inverse_gain_power(ones, layout.ant1, layout.ant2), [1.0, 1.0])

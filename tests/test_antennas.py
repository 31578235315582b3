"""Tests of nonred.antennas: error scenarios, antenna errors and gains."""

import numpy as np
import pytest

from nonred.antennas import (
    DEFAULT_LEVELS,
    ERROR_TYPES,
    LEVELS,
    AntennaErrors,
    draw_antennas,
    draw_gains,
    parse_errors,
    standard_deviates,
)
from nonred.beams import C_LIGHT, fwhm_deg, half_power_argument

FREQS = np.linspace(140e6, 160e6, 100)


def test_default_levels_are_table_1():
    assert ERROR_TYPES == ("position", "beamsize", "pointing")
    assert LEVELS == ("low", "fiducial", "high")
    assert DEFAULT_LEVELS["position"] == {"low": 0.004, "fiducial": 0.02, "high": 0.1}
    assert DEFAULT_LEVELS["beamsize"] == {"low": 0.02, "fiducial": 0.1, "high": 0.5}
    assert DEFAULT_LEVELS["pointing"] == {"low": 0.04, "fiducial": 0.2, "high": 1.0}


def test_parse_errors_forms():
    assert parse_errors("none", DEFAULT_LEVELS) == {"position": 0.0, "beamsize": 0.0, "pointing": 0.0}
    assert parse_errors("fiducial", DEFAULT_LEVELS) == {"position": 0.02, "beamsize": 0.1, "pointing": 0.2}
    assert parse_errors("beamsize-high", DEFAULT_LEVELS) == {"position": 0.0, "beamsize": 0.5, "pointing": 0.0}
    assert parse_errors("pointing-low", DEFAULT_LEVELS) == {"position": 0.0, "beamsize": 0.0, "pointing": 0.04}
    custom = {t: {lv: 1.0 + i for i, lv in enumerate(LEVELS)} for t in ERROR_TYPES}
    assert parse_errors("position-high", custom)["position"] == 3.0


@pytest.mark.parametrize(
    "bad", ["", "None", "medium", "position", "position-medium", "beam-low", "fiducial-position", "position-low-x"]
)
def test_parse_errors_rejects_bad_names(bad):
    with pytest.raises(ValueError, match=f"unknown errors value {bad!r}.*'none', 'fiducial'.*position-low"):
        parse_errors(bad, DEFAULT_LEVELS)


def test_parse_errors_rejects_bad_levels():
    levels = {t: dict(v) for t, v in DEFAULT_LEVELS.items()}
    del levels["pointing"]["high"]
    with pytest.raises(ValueError, match="'pointing' lack the level 'high'"):
        parse_errors("fiducial", levels)
    with pytest.raises(ValueError, match="lack the type 'beamsize'"):
        parse_errors("none", {"position": DEFAULT_LEVELS["position"]})
    levels = {t: dict(v) for t, v in DEFAULT_LEVELS.items()}
    levels["position"]["low"] = -0.1
    with pytest.raises(ValueError, match="non-negative"):
        parse_errors("position-low", levels)


def test_no_errors_gives_ideal_antennas_exactly():
    ants = draw_antennas(19, sigmas=parse_errors("none", DEFAULT_LEVELS), seed=5)
    ideal = AntennaErrors.ideal(19)
    for name in ("dpos", "aperture_x", "aperture_y", "pointing_l", "pointing_m"):
        np.testing.assert_array_equal(getattr(ants, name), getattr(ideal, name))
    assert ants.n_ant == 19


def test_same_seed_same_antennas_and_streams_are_separate():
    s = parse_errors("fiducial", DEFAULT_LEVELS)
    a = draw_antennas(50, sigmas=s, seed=7)
    b = draw_antennas(50, sigmas=s, seed=7)
    c = draw_antennas(50, sigmas=s, seed=8)
    np.testing.assert_array_equal(a.dpos, b.dpos)
    np.testing.assert_array_equal(a.aperture_y, b.aperture_y)
    assert not np.allclose(a.dpos, c.dpos)
    # the four streams are different sequences
    draws = [standard_deviates(7, name, (50, 2)) for name in ("position", "beamsize", "pointing", "gain")]
    for i in range(4):
        for j in range(i + 1, 4):
            assert not np.allclose(draws[i], draws[j])


def test_levels_scale_the_same_deviates():
    low = draw_antennas(40, sigmas=parse_errors("position-low", DEFAULT_LEVELS), seed=3)
    fid = draw_antennas(40, sigmas=parse_errors("position-fiducial", DEFAULT_LEVELS), seed=3)
    high = draw_antennas(40, sigmas=parse_errors("position-high", DEFAULT_LEVELS), seed=3)
    np.testing.assert_allclose(fid.dpos, low.dpos * (0.02 / 0.004), rtol=1e-14, atol=0)
    np.testing.assert_allclose(high.dpos, low.dpos * (0.1 / 0.004), rtol=1e-14, atol=0)
    # pointing offsets in angle scale too
    p_low = draw_antennas(40, sigmas=parse_errors("pointing-low", DEFAULT_LEVELS), seed=3)
    p_high = draw_antennas(40, sigmas=parse_errors("pointing-high", DEFAULT_LEVELS), seed=3)
    np.testing.assert_allclose(np.arcsin(p_high.pointing_l), np.arcsin(p_low.pointing_l) * 25.0, rtol=1e-12)


def test_fiducial_is_the_three_fiducial_types_combined():
    fid = draw_antennas(60, sigmas=parse_errors("fiducial", DEFAULT_LEVELS), seed=11)
    pos = draw_antennas(60, sigmas=parse_errors("position-fiducial", DEFAULT_LEVELS), seed=11)
    bsz = draw_antennas(60, sigmas=parse_errors("beamsize-fiducial", DEFAULT_LEVELS), seed=11)
    pnt = draw_antennas(60, sigmas=parse_errors("pointing-fiducial", DEFAULT_LEVELS), seed=11)
    np.testing.assert_array_equal(fid.dpos, pos.dpos)
    np.testing.assert_array_equal(fid.aperture_x, bsz.aperture_x)
    np.testing.assert_array_equal(fid.aperture_y, bsz.aperture_y)
    np.testing.assert_array_equal(fid.pointing_l, pnt.pointing_l)
    np.testing.assert_array_equal(fid.pointing_m, pnt.pointing_m)
    # and each single-type scenario leaves the other two ideal
    np.testing.assert_array_equal(pos.aperture_x, 6.0)
    np.testing.assert_array_equal(bsz.dpos, 0.0)
    np.testing.assert_array_equal(pnt.aperture_y, 6.0)


def test_error_statistics():
    n = 20000
    sig = {"position": 0.02, "beamsize": 0.1, "pointing": 0.2}
    ants = draw_antennas(n, sigmas=sig, seed=2)
    # positions: N(0, sigma) in x and y, no vertical offset
    np.testing.assert_array_equal(ants.dpos[:, 2], 0.0)
    np.testing.assert_allclose(ants.dpos[:, :2].std(axis=0), 0.02, rtol=0.03)
    assert np.all(np.abs(ants.dpos[:, :2].mean(axis=0)) < 5 * 0.02 / np.sqrt(n))
    # beam size: the half-power width at 150 MHz along each axis scatters by 0.1 deg
    k = 2 * np.pi * 150e6 / C_LIGHT
    fw0 = fwhm_deg("airy", 150e6)
    for a in (ants.aperture_x, ants.aperture_y):
        fw = np.degrees(2 * np.arcsin(half_power_argument() / (k * a)))
        np.testing.assert_allclose(fw.std(), 0.1, rtol=0.03)
        assert abs(fw.mean() - fw0) < 5 * 0.1 / np.sqrt(n)
    assert np.corrcoef(ants.aperture_x, ants.aperture_y)[0, 1] == pytest.approx(0.0, abs=0.05)
    # pointing: sin of a N(0, 0.2 deg) angle along each axis
    for p in (ants.pointing_l, ants.pointing_m):
        np.testing.assert_allclose(np.degrees(np.arcsin(p)).std(), 0.2, rtol=0.03)


def test_beam_size_error_is_exact_in_fwhm():
    # the drawn aperture gives, through the beam itself, FWHM_0 + sigma z
    sig = {"position": 0.0, "beamsize": 0.5, "pointing": 0.0}
    ants = draw_antennas(5, sigmas=sig, seed=4)
    z = standard_deviates(4, "beamsize", (5, 2))
    fw0 = fwhm_deg("airy", 150e6)
    for i in range(5):
        assert fwhm_deg("airy", 150e6, aperture=ants.aperture_x[i]) == pytest.approx(fw0 + 0.5 * z[i, 0], abs=1e-9)
        assert fwhm_deg("airy", 150e6, aperture=ants.aperture_y[i]) == pytest.approx(fw0 + 0.5 * z[i, 1], abs=1e-9)
    # a wider beam means a smaller aperture: about 1 % per 0.1 deg at 9.8 deg
    assert np.all(np.sign(ants.aperture_x - 6.0) == -np.sign(z[:, 0]))


def test_draw_antennas_rejects_bad_input():
    s = parse_errors("none", DEFAULT_LEVELS)
    with pytest.raises(ValueError, match="n_ant"):
        draw_antennas(0, sigmas=s, seed=1)
    with pytest.raises(ValueError, match="missing \\['pointing'\\]"):
        draw_antennas(3, sigmas={"position": 0.0, "beamsize": 0.0}, seed=1)
    with pytest.raises(ValueError, match="unknown \\['tilt'\\]"):
        draw_antennas(3, sigmas={**s, "tilt": 1.0}, seed=1)
    with pytest.raises(ValueError, match="non-negative"):
        draw_antennas(3, sigmas={**s, "position": -1.0}, seed=1)
    with pytest.raises(ValueError, match="seed"):
        draw_antennas(3, sigmas=s, seed=-1)
    with pytest.raises(ValueError, match="too large"):
        draw_antennas(100, sigmas={**s, "beamsize": 50.0}, seed=1)
    with pytest.raises(ValueError, match="dpos"):
        AntennaErrors(np.zeros((3, 2)), np.ones(3), np.ones(3), np.zeros(3), np.zeros(3))


def test_gain_statistics():
    n = 20000
    g = draw_gains(FREQS, n, seed=9)
    assert g.shape == (100, n) and g.dtype == np.complex128
    gamma = np.log(np.abs(g))
    # amplitude does not depend on frequency
    np.testing.assert_allclose(gamma, np.broadcast_to(gamma[:1], gamma.shape), rtol=0, atol=1e-13)
    np.testing.assert_allclose(gamma[0].std(), 0.2, rtol=0.03)
    assert abs(gamma[0].mean()) < 5 * 0.2 / np.sqrt(n)
    # phase is linear in frequency with slope 2 pi tau
    phase = np.unwrap(np.angle(g), axis=0)
    tau = (phase[-1] - phase[0]) / (2 * np.pi * (FREQS[-1] - FREQS[0]))
    np.testing.assert_allclose(tau.std(), 0.5e-9, rtol=0.03)
    resid = phase - phase[:1] - 2 * np.pi * tau[None, :] * (FREQS - FREQS[0])[:, None]
    assert np.max(np.abs(resid)) < 1e-9
    # absolute phase at nu: 2 pi tau nu modulo 2 pi
    np.testing.assert_allclose(np.exp(1j * 2 * np.pi * tau * FREQS[0]), g[0] / np.abs(g[0]), atol=1e-6)


def test_gain_reproducibility():
    a = draw_gains(FREQS, 33, seed=1)
    np.testing.assert_array_equal(a, draw_gains(FREQS, 33, seed=1))
    assert not np.allclose(a, draw_gains(FREQS, 33, seed=2))
    # a subset of channels gives the same gains on those channels
    np.testing.assert_array_equal(draw_gains(FREQS[10:20], 33, seed=1), a[10:20])
    # the scale only multiplies the deviates
    b = draw_gains(FREQS, 33, seed=1, amp_sigma=0.4, delay_sigma=0.0)
    np.testing.assert_allclose(np.log(np.abs(b)), 2 * np.log(np.abs(a)), rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.angle(b), 0.0, atol=0)
    with pytest.raises(ValueError, match="one-dimensional"):
        draw_gains(FREQS[:, None], 3, seed=1)
    with pytest.raises(ValueError, match="non-negative"):
        draw_gains(FREQS, 3, seed=1, amp_sigma=-0.2)

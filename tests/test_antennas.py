"""Tests of nonred.instrument.antennas: error scenarios, antenna errors and gains."""

import re

import numpy as np
import pytest

from nonred.instrument.antennas import (
    AntennaErrors,
    add_gain_structure,
    cable_reflection,
    draw_antennas,
    draw_gains,
    gain_ripple,
)
from nonred.instrument.beams import C_LIGHT, fwhm_deg, half_power_argument
from nonred.names import (
    DEFAULT_LEVELS,
    ERROR_TYPES,
    ERRORS_PATTERN,
    LEVELS,
    check_error_sets,
    errors_pattern,
    parse_errors,
)
from nonred.streams import STREAM, standard_deviates, stream_rng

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


# ------------------------------------------------------------ extended {errors} grammar
SETS = {"tight": {"position": 0.01, "pointing": 0.1}, "wide2": {"position": 0.05, "beamsize": 0.3, "pointing": 0.6}}
FIDUCIAL = {t: DEFAULT_LEVELS[t]["fiducial"] for t in ERROR_TYPES}


@pytest.mark.parametrize("factor", ["0.5", "2", "0.25", "1.5", "10", "0.05"])
def test_scaled_fiducial_multiplies_every_type(factor):
    f = float(factor)
    got = parse_errors(f"fiducialx{factor}", DEFAULT_LEVELS)
    assert got == {t: f * FIDUCIAL[t] for t in ERROR_TYPES}
    for t in ERROR_TYPES:
        one = parse_errors(f"{t}-fiducialx{factor}", DEFAULT_LEVELS)
        assert one == {u: (f * FIDUCIAL[t] if u == t else 0.0) for u in ERROR_TYPES}


def test_scaled_fiducial_hand_values():
    assert parse_errors("fiducialx0.5") == {"position": 0.01, "beamsize": 0.05, "pointing": 0.1}
    assert parse_errors("pointing-fiducialx2") == {"position": 0.0, "beamsize": 0.0, "pointing": 0.4}


def test_fiducialx1_is_fiducial_bit_for_bit():
    assert parse_errors("fiducialx1") == parse_errors("fiducial")
    a = draw_antennas(40, sigmas=parse_errors("fiducialx1"), seed=3)
    b = draw_antennas(40, sigmas=parse_errors("fiducial"), seed=3)
    for name in ("dpos", "aperture_x", "aperture_y", "pointing_l", "pointing_m"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    c = draw_antennas(40, sigmas=parse_errors("position-fiducialx1"), seed=3)
    d = draw_antennas(40, sigmas=parse_errors("position-fiducial"), seed=3)
    np.testing.assert_array_equal(c.dpos, d.dpos)


def test_scaled_fiducial_scales_the_same_deviates():
    half = draw_antennas(30, sigmas=parse_errors("fiducialx0.5"), seed=2)
    full = draw_antennas(30, sigmas=parse_errors("fiducial"), seed=2)
    np.testing.assert_allclose(half.dpos, 0.5 * full.dpos, rtol=1e-15, atol=0)


@pytest.mark.parametrize(
    "bad",
    [
        "fiducialx0",
        "fiducialx0.0",
        "fiducialx2.0",
        "fiducialx02",
        "fiducialx.5",
        "fiducialx1e-1",
        "fiducialx-1",
        "fiducialx",
        "position-fiducialx0",
        "beam-fiducialx2",
        "fiducialx0.50",
    ],
)
def test_bad_scale_factors_rejected(bad):
    with pytest.raises(ValueError, match=f"unknown errors value {bad!r}"):
        parse_errors(bad)


def test_named_sets():
    assert parse_errors("tight", sets=SETS) == {"position": 0.01, "beamsize": 0.0, "pointing": 0.1}
    assert parse_errors("wide2", DEFAULT_LEVELS, sets=SETS) == SETS["wide2"]
    # built-in forms still work with sets given
    assert parse_errors("fiducial", sets=SETS) == FIDUCIAL
    with pytest.raises(ValueError, match="unknown errors value 'tight'.*position-low"):
        parse_errors("tight")  # not without the sets
    with pytest.raises(ValueError, match="unknown errors value 'loose'.*named set: tight, wide2"):
        parse_errors("loose", sets=SETS)


@pytest.mark.parametrize(
    "clash", ["none", "fiducial", "fiducialx2", "position-high", "pointing-fiducialx0.5", "position", "low", "high"]
)
def test_set_names_must_not_clash_with_the_grammar(clash):
    with pytest.raises(ValueError, match=f"error set name {clash!r} clashes with the built-in errors grammar"):
        parse_errors("none", sets={clash: {"position": 0.1}})


@pytest.mark.parametrize("bad_name", ["Tight", "tight_1", "my-set", "1set", "", "a.b"])
def test_set_names_must_be_lowercase_words(bad_name):
    with pytest.raises(ValueError, match="lowercase letters and digits"):
        check_error_sets({bad_name: {}})


def test_bad_set_contents():
    with pytest.raises(ValueError, match="unknown types \\['offset'\\]"):
        check_error_sets({"x": {"offset": 1.0}})
    with pytest.raises(ValueError, match="non-negative"):
        check_error_sets({"x": {"position": -1.0}})
    with pytest.raises(ValueError, match="non-negative"):
        check_error_sets({"x": {"position": float("nan")}})
    assert check_error_sets(None) == {}
    from nonred.names import ALL_ERROR_TYPES, OUTLIER_KEY

    assert check_error_sets({"x": {}}) == {"x": {t: 0.0 for t in (*ALL_ERROR_TYPES, OUTLIER_KEY)}}


ACCEPTED = (
    ["none", "fiducial"]
    + [f"{t}-{lv}" for t in ERROR_TYPES for lv in LEVELS]
    + [f"fiducialx{f}" for f in ("0.5", "2", "0.25", "1", "1.5", "10", "0.125")]
    + [f"{t}-fiducialx{f}" for t in ERROR_TYPES for f in ("0.5", "3")]
)
REJECTED = [
    "",
    "None",
    "medium",
    "position",
    "position-medium",
    "beam-low",
    "fiducial-position",
    "position-low-x",
    "fiducialx0",
    "fiducialx2.0",
    "fiducialx.5",
    "fiducialx1e-1",
    "fiducialx",
    "xfiducial",
    "fiducial_x2",
    "fiducialx2_s1",
    "position-fiducialx0.0",
    "tight",
]


def test_errors_pattern_matches_exactly_the_accepted_names():
    for name in ACCEPTED:
        parse_errors(name)
        assert re.fullmatch(ERRORS_PATTERN, name), name
    for name in REJECTED:
        with pytest.raises(ValueError):
            parse_errors(name)
        assert re.fullmatch(ERRORS_PATTERN, name) is None, name
    pat = errors_pattern(SETS)
    for name in ACCEPTED + list(SETS):
        parse_errors(name, sets=SETS)
        assert re.fullmatch(pat, name), name
    for name in [n for n in REJECTED if n not in SETS] + ["tigh", "tightx"]:
        with pytest.raises(ValueError):
            parse_errors(name, sets=SETS)
        assert re.fullmatch(pat, name) is None, name
    assert errors_pattern(None) == ERRORS_PATTERN


def test_errors_pattern_works_inside_a_file_name_regex():
    # the way Snakemake embeds a wildcard constraint in a path pattern
    rx = re.compile(
        rf"results/vis/(?P<array>[a-z]+)_(?P<beam>[a-z]+)_(?P<errors>{errors_pattern(SETS)})_s(?P<seed>\d+)\.nc$"
    )
    m = rx.match("results/vis/hera_airy_position-fiducialx0.25_s1.nc")
    assert m and m["errors"] == "position-fiducialx0.25"
    m = rx.match("results/vis/hera_airy_tight_s12.nc")
    assert m and m["errors"] == "tight" and m["seed"] == "12"
    assert rx.match("results/vis/hera_airy_fiducialx2.0_s1.nc") is None


# ------------------------------------------------------------ gain structure
def test_gain_structure_streams_are_distinct():
    assert len(set(STREAM.values())) == len(STREAM)
    assert {"ripple", "reflection", "noise"} <= set(STREAM)
    with pytest.raises(ValueError, match="unknown random stream"):
        stream_rng(1, "thermal")
    with pytest.raises(ValueError, match="non-negative integer"):
        stream_rng(-1, "ripple")


def test_gain_ripple_rms_and_components():
    level = 0.03
    freqs = np.linspace(100e6, 200e6, 1024)
    fac = gain_ripple(freqs, 64, level=level, seed=4)
    assert fac.shape == (1024, 64) and fac.dtype == np.complex128
    r = fac - 1.0
    n = r.size  # 65536 complex samples: relative error of the rms ~ 1/sqrt(4 n) = 0.2 %
    assert np.sqrt(np.mean(np.abs(r) ** 2)) == pytest.approx(level, rel=0.02)
    assert np.std(r.real) == pytest.approx(level / np.sqrt(2), rel=0.02)
    assert np.std(r.imag) == pytest.approx(level / np.sqrt(2), rel=0.02)
    assert abs(np.mean(r)) < 5 * level / np.sqrt(n)
    assert abs(np.corrcoef(r.real.ravel(), r.imag.ravel())[0, 1]) < 5 / np.sqrt(n)
    # white: neighbouring channels uncorrelated
    lag1 = np.mean(r[1:] * np.conj(r[:-1])) / np.mean(np.abs(r) ** 2)
    assert abs(lag1) < 5 / np.sqrt(n)
    # own stream, reproducible, levels scale the same deviates
    np.testing.assert_array_equal(fac, gain_ripple(freqs, 64, level=level, seed=4))
    np.testing.assert_allclose(gain_ripple(freqs, 64, level=2 * level, seed=4) - 1, 2 * r, rtol=0, atol=1e-15)
    assert not np.allclose(gain_ripple(freqs, 64, level=level, seed=5), fac)


def test_cable_reflection_peaks_at_its_delay():
    from nonred.analyse.pspec import delay_transform

    freqs = 140e6 + 1e5 * np.arange(200)  # delay bins of exactly 50 ns
    tau = 0.8e-6  # 16 bins
    fac = cable_reflection(freqs, 5, delay_s=tau, amplitude=0.01, seed=1)
    np.testing.assert_allclose(np.abs(fac - 1.0), 0.01, rtol=1e-12)
    delays, vt = delay_transform(fac - 1.0, freqs, taper="blackmanharris")
    peak = delays[np.argmax(np.abs(vt), axis=0)]
    # kernel exp(+2 pi i nu tau) of nonred.analyse.pspec: exp(+2 pi i nu tau0) sits at -tau0
    np.testing.assert_allclose(peak, -tau, rtol=0, atol=1e-12)
    # the per-antenna phases: uniform, distinct, from their own stream
    phi = np.angle((fac[0] - 1.0) * np.exp(-2j * np.pi * tau * freqs[0]))
    assert np.unique(np.round(phi, 6)).size == 5
    np.testing.assert_array_equal(fac, cable_reflection(freqs, 5, delay_s=tau, amplitude=0.01, seed=1))


def test_cable_reflection_in_a_visibility_appears_at_both_delays():
    from nonred.analyse.pspec import delay_transform

    freqs = 140e6 + 1e5 * np.arange(200)
    tau, amp = 1.0e-6, 0.05  # 20 bins
    g = cable_reflection(freqs, 2, delay_s=tau, amplitude=amp, seed=2)
    vis = g[:, 0] * np.conj(g[:, 1])  # a flat unit visibility
    # = 1 + A e^{i phi_0} e^{+2 pi i nu tau} + A e^{-i phi_1} e^{-2 pi i nu tau} + A^2 e^{i (phi_0 - phi_1)}
    phi = np.angle((g[0] - 1.0) * np.exp(-2j * np.pi * tau * freqs[0]))
    zero = abs(1 + amp**2 * np.exp(1j * (phi[0] - phi[1]))) ** 2
    delays, vt = delay_transform(vis, freqs, taper="blackmanharris")
    p = np.abs(vt) ** 2
    p0 = p[np.argmin(np.abs(delays))]
    for d in (-tau, tau):
        k = np.argmin(np.abs(delays - d))
        # rel 1e-4: Blackman-Harris sidelobes (-92 dB) of the components 20 bins away
        assert p[k] / p0 == pytest.approx(amp**2 / zero, rel=1e-4)


def test_gain_structure_identity_at_zero_and_smooth_gains_unchanged():
    g = draw_gains(FREQS, 20, seed=9)
    np.testing.assert_array_equal(gain_ripple(FREQS, 20, level=0.0, seed=9), np.ones((FREQS.size, 20)))
    np.testing.assert_array_equal(
        cable_reflection(FREQS, 20, delay_s=1e-6, amplitude=0.0, seed=9), np.ones((FREQS.size, 20))
    )
    np.testing.assert_array_equal(add_gain_structure(g, FREQS, seed=9), g)
    # multiplying by exact identity factors does not change a bit either
    np.testing.assert_array_equal(g * gain_ripple(FREQS, 20, level=0.0, seed=9), g)
    # asking for structure does not change the smooth gains (own streams)
    s = add_gain_structure(g, FREQS, seed=9, ripple_level=0.01, reflection_delay_s=1e-6, reflection_amplitude=0.02)
    np.testing.assert_array_equal(draw_gains(FREQS, 20, seed=9), g)
    expect = (
        g
        * gain_ripple(FREQS, 20, level=0.01, seed=9)
        * cable_reflection(FREQS, 20, delay_s=1e-6, amplitude=0.02, seed=9)
    )
    np.testing.assert_allclose(s, expect, rtol=1e-15, atol=0)


def test_gain_structure_bad_input():
    with pytest.raises(ValueError, match="non-negative"):
        gain_ripple(FREQS, 3, level=-0.1, seed=1)
    with pytest.raises(ValueError, match="non-negative"):
        cable_reflection(FREQS, 3, delay_s=1e-6, amplitude=-1, seed=1)
    with pytest.raises(ValueError, match="finite"):
        cable_reflection(FREQS, 3, delay_s=np.inf, amplitude=0.1, seed=1)
    with pytest.raises(ValueError, match="n_ant"):
        gain_ripple(FREQS, 0, level=0.1, seed=1)
    with pytest.raises(ValueError, match="shape"):
        add_gain_structure(np.ones((3, 2)), FREQS, seed=1, ripple_level=0.1)

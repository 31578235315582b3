"""The diffuse sky wired into the pipeline: the axis, the sky file, the vis file's sources, the fast redundant sum."""

from __future__ import annotations

import copy
from pathlib import Path
from types import SimpleNamespace

import healpy as hp
import numpy as np
import pandas as pd
import pytest
import yaml

from nonred.analyse.metrics import metrics_table, paper_field_rows
from nonred.config import (
    check_config,
    deep_merge,
    diffuse_scenarios,
    make_scenario,
    paper_scenarios,
    parse_axes,
    sweep_scenarios,
)
from nonred.instrument.antennas import draw_antennas, draw_gains
from nonred.instrument.layout import build_layout
from nonred.names import ConfigError, parse_errors
from nonred.reading import read_settings
from nonred.report.captions import diffuse_captions, study_captions
from nonred.report.plots.diffuse import fig18_diffuse
from nonred.settings import DiffuseSky
from nonred.simulate.visibilities import simulate_redundant, simulate_scenario, simulate_visibilities
from nonred.sky.diffuse import diffuse_sky, pixel_solid_angle, rayleigh_jeans_factor, with_diffuse
from nonred.sky.geometry import field_sources
from nonred.sky.readers import read_catalog
from nonred.study.plan import GROUP_COLUMNS, WINDOW_COLUMNS, optimum_table, study_plan
from nonred.workflow.jobs import scenario_attrs

ROOT = Path(__file__).resolve().parents[1]
CONFIG = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
FREQS = np.linspace(140e6, 160e6, 100)


@pytest.fixture(scope="module")
def gleam():
    cat = read_catalog(ROOT / "resources" / "gleam_bright.csv", min_flux=15.0)
    lmn, flux, _ = field_sources(cat, freqs=FREQS, ra0_deg=150.0, lat_deg=-30.722)
    return lmn, flux


# --------------------------------------------------------------------------
# the fast error-free visibilities
# --------------------------------------------------------------------------
@pytest.mark.parametrize("beam", ["airy", "gaussian"])
def test_redundant_recurrence_equals_direct_sum_for_the_paper_sky(gleam, beam):
    """The paper's 66 GLEAM sources above the horizon, all 1,501 groups of the HERA core, 100 channels."""
    lmn, flux = gleam
    groups = build_layout(11, 14.6, split=True).group_vector
    fast = simulate_redundant(groups, FREQS, lmn, flux, beam=beam, source_chunk=17)  # several blocks
    slow = simulate_redundant(groups, FREQS, lmn, flux, beam=beam, method="direct")
    assert np.max(np.abs(fast - slow)) <= 1e-12 * np.max(np.abs(slow))


def test_redundant_falls_back_on_an_irregular_grid(gleam):
    lmn, flux = gleam
    freqs = np.sort(np.r_[FREQS[:50], FREQS[50:] + 3.0e4])
    groups = build_layout(3, 14.6, split=False).group_vector
    auto = simulate_redundant(groups, freqs, lmn, flux, beam="airy")
    direct = simulate_redundant(groups, freqs, lmn, flux, beam="airy", method="direct")
    np.testing.assert_array_equal(auto, direct)
    with pytest.raises(ValueError, match="uniform"):
        simulate_redundant(groups, freqs, lmn, flux, beam="airy", method="recurrence")


# --------------------------------------------------------------------------
# the vis file's sources
# --------------------------------------------------------------------------
def _scenario(layout, lmn, flux, kind=None, freqs=FREQS):
    ants = draw_antennas(layout.n_ant, sigmas=parse_errors("fiducial"), seed=1)
    gains = draw_gains(freqs, layout.n_ant, seed=1, amp_sigma=0.2, delay_sigma=0.5e-9)
    return simulate_scenario(
        layout, freqs=freqs, lmn=lmn, flux=flux, beam="airy", antennas=ants, gains=gains, source_kind=kind
    )


def test_points_only_is_the_papers_scenario(gleam):
    """Without the axis the sky is the point sources unchanged, ``source_kind`` all 0, the same visibilities."""
    lmn, flux = gleam
    layout = build_layout(3, 14.6, split=True)
    lmn2, flux2, kind, attrs = with_diffuse(lmn, flux, None, freqs=FREQS)
    np.testing.assert_array_equal(lmn2, lmn)
    np.testing.assert_array_equal(flux2, flux)
    assert attrs["diffuse"] == "none" and attrs["n_diffuse_pixels"] == 0 and attrs["n_point_sources"] == len(lmn)
    plain = _scenario(layout, lmn, flux)  # as before the axis existed: no source_kind given
    wired = _scenario(layout, lmn2, flux2, kind)
    assert np.all(plain["source_kind"].values == 0) and plain["source_kind"].attrs["units"] == "1"
    np.testing.assert_array_equal(plain["vis_true"].values, wired["vis_true"].values)
    np.testing.assert_array_equal(plain["vis_redundant"].values, wired["vis_redundant"].values)


def test_vis_file_holds_points_then_pixels(gleam):
    freqs = FREQS[::10]
    lmn, flux = gleam
    flux = flux[::10]
    sky = diffuse_sky(DiffuseSky("gsm", "synchrotron", 4, seed=0), freqs)
    p_lmn, p_flux, kind, attrs = with_diffuse(lmn, flux, sky, freqs=freqs)
    n_up = int(attrs["n_diffuse_pixels"])
    assert 0 < n_up < 12 * 4**2 and attrs["diffuse_nside"] == 4 and attrs["diffuse_model"] == "synchrotron"
    assert p_lmn.shape == (len(lmn) + n_up, 3) and p_flux.shape == (freqs.size, len(lmn) + n_up)
    layout = build_layout(3, 14.6, split=True)
    ds = _scenario(layout, p_lmn, p_flux, kind, freqs=freqs)
    np.testing.assert_array_equal(ds["source_kind"].values, np.r_[np.zeros(len(lmn)), np.ones(n_up)])
    np.testing.assert_array_equal(ds["source_lmn"].values[: len(lmn)], lmn)
    assert np.all(ds["source_lmn"].values[:, 2] > 0)
    # the sum is linear in the sources: points + pixels = the two simulated apart, to rounding
    kw = dict(ant1=layout.ant1, ant2=layout.ant2, beam="airy")
    ants = draw_antennas(layout.n_ant, sigmas=parse_errors("fiducial"), seed=1)
    pars = dict(
        aperture_x=ants.aperture_x, aperture_y=ants.aperture_y, pointing_l=ants.pointing_l, pointing_m=ants.pointing_m
    )
    antpos = layout.antpos + ants.dpos
    points = simulate_visibilities(antpos, freqs, lmn, flux, **kw, **pars)
    pixels = simulate_visibilities(antpos, freqs, p_lmn[len(lmn) :], p_flux[:, len(lmn) :], **kw, **pars)
    total = ds["vis_true"].values
    assert np.max(np.abs(total - points - pixels)) <= 1e-12 * np.max(np.abs(total))
    red = simulate_redundant(layout.group_vector, freqs, p_lmn, p_flux, beam="airy", method="direct")
    assert np.max(np.abs(ds["vis_redundant"].values - red)) <= 1e-12 * np.max(np.abs(red))
    with pytest.raises(ValueError, match="source_kind"):
        _scenario(layout, p_lmn, p_flux, np.full(len(kind), 2), freqs=freqs)


def test_scenario_seeds_draw_different_skies_and_a_fixed_seed_holds_it():
    """Issue 26 item 3: a sky without a fixed seed is drawn from the scenario's seed; ``seed: <int>`` holds it."""
    freqs = FREQS[:3]
    varying = DiffuseSky("gsm", "synchrotron", 4)
    assert varying.varies_with_seed and not DiffuseSky("gsm", "synchrotron", 4, seed=0).varies_with_seed
    one, two = diffuse_sky(varying, freqs, seed=1), diffuse_sky(varying, freqs, seed=2)
    assert not np.allclose(one["temperature_k"].values, two["temperature_k"].values)
    np.testing.assert_array_equal(one["temperature_k"].values, diffuse_sky(varying, freqs, seed=1)["temperature_k"])
    assert one.attrs["param_seed"] == 1 and one.attrs["param_seed_source"] == "scenario"
    fixed = DiffuseSky("gsm", "synchrotron", 4, seed=7)
    a, b = diffuse_sky(fixed, freqs, seed=1), diffuse_sky(fixed, freqs, seed=2)
    np.testing.assert_array_equal(a["temperature_k"].values, b["temperature_k"].values)
    assert a.attrs["param_seed"] == 7 and a.attrs["param_seed_source"] == "fixed"
    # a fixed seed equal to a scenario seed draws that scenario's sky (one stream, 'diffuse')
    np.testing.assert_array_equal(
        diffuse_sky(DiffuseSky("gsm", "synchrotron", 4, seed=1), freqs)["temperature_k"].values,
        one["temperature_k"].values,
    )
    with pytest.raises(ValueError, match="scenario's seed"):
        diffuse_sky(varying, freqs)


def test_diffuse_seed_config_and_files_per_seed(tmp_path):
    """Config: ``seed`` defaults to ``scenario`` (a file per scenario seed), an integer holds it; others refused."""
    cfg = copy.deepcopy(CONFIG)
    assert read_settings(cfg).diffuse_sky("gsm").varies_with_seed  # the shipped entry varies with the seed
    cfg["diffuse"] = {"a": {"model": "synchrotron", "nside": 4}, "b": {"model": "synchrotron", "nside": 4, "seed": 3}}
    settings = read_settings(cfg)
    assert settings.diffuse_sky("a").seed is None and settings.diffuse_sky("b").seed == 3
    cfg["diffuse"]["c"] = {"model": "synchrotron", "nside": 4, "seed": -1}
    with pytest.raises(ConfigError, match="diffuse.c.seed"):
        read_settings(cfg)


def test_synchrotron_sky_is_seeded_and_carries_its_parameters():
    freqs = FREQS[:3]
    a = diffuse_sky(DiffuseSky("gsm", "synchrotron", 4, seed=0), freqs)
    b = diffuse_sky(DiffuseSky("gsm", "synchrotron", 4, seed=0), freqs)
    c = diffuse_sky(DiffuseSky("gsm", "synchrotron", 4, seed=1, extra=(("t_mean_k", 300.0),)), freqs)
    np.testing.assert_array_equal(a["temperature_k"].values, b["temperature_k"].values)
    assert not np.allclose(a["temperature_k"].values, c["temperature_k"].values)
    assert a.attrs["nside"] == 4 and a.attrs["model"] == "synchrotron" and a.attrs["param_seed"] == 0
    assert c.attrs["param_t_mean_k"] == 300.0
    for v in ("ra_deg", "dec_deg", "temperature_k", "flux_jy"):
        assert "units" in a[v].attrs
    assert a["temperature_k"].dims == ("freq", "pixel") and a["ra_deg"].dims == ("pixel",)
    with pytest.raises(ValueError, match="unknown synchrotron parameters"):
        diffuse_sky(DiffuseSky("gsm", "synchrotron", 4, seed=0, extra=(("t_mean", 1.0),)), freqs)
    with pytest.raises(ValueError, match="model"):
        diffuse_sky(DiffuseSky("gsm", "haslam", 4), freqs)


def test_a_users_fits_map_through_the_same_path(tmp_path):
    """A uniform 100 K map at 150 MHz (Galactic, K): T = 100 (nu / 150 MHz)^-2.5, S = RJ T Omega, half the sky up."""
    nside = 4
    path = tmp_path / "uniform.fits"
    hp.write_map(str(path), np.full(12 * nside**2, 100.0), coord="G", column_units="K", dtype=np.float64)
    freqs = FREQS[::33]
    sky = diffuse_sky(DiffuseSky("mine", "file", nside, path=str(path), freq_hz=150e6, beta=-2.5), freqs)
    expect_t = 100.0 * (freqs / 150e6) ** -2.5
    np.testing.assert_allclose(sky["temperature_k"].values, np.repeat(expect_t[:, None], 12 * nside**2, 1), rtol=1e-12)
    expect_s = expect_t * rayleigh_jeans_factor(freqs) * pixel_solid_angle(nside)
    np.testing.assert_allclose(sky["flux_jy"].values[:, 0], expect_s, rtol=1e-12)
    assert sky.attrs["frame"] == "galactic" and sky.attrs["param_path"] == str(path)
    lmn, flux, kind, attrs = with_diffuse(np.zeros((0, 3)), np.zeros((freqs.size, 0)), sky, freqs=freqs)
    assert np.all(kind == 1) and np.all(lmn[:, 2] > 0)
    # a random horizon cuts about half of the 192 equal-area pixels
    assert 70 <= attrs["n_diffuse_pixels"] <= 122
    # a cube with a column per channel is used as it is
    cube = tmp_path / "cube.fits"
    maps = np.outer(expect_t, np.ones(12 * nside**2))
    hp.write_map(str(cube), list(maps), coord="G", column_units="K", dtype=np.float64)
    same = diffuse_sky(DiffuseSky("mine", "file", nside, path=str(cube)), freqs)
    np.testing.assert_allclose(same["temperature_k"].values, sky["temperature_k"].values, rtol=1e-12)
    # two columns are interpolated as a power law: exact for a power-law sky
    two = tmp_path / "two.fits"
    hp.write_map(str(two), [maps[0], maps[-1]], coord="G", column_units="K", dtype=np.float64)
    interp = diffuse_sky(DiffuseSky("mine", "file", nside, path=str(two), freq_hz=(freqs[0], freqs[-1])), freqs)
    np.testing.assert_allclose(interp["temperature_k"].values, sky["temperature_k"].values, rtol=1e-12)


# --------------------------------------------------------------------------
# names, config, study
# --------------------------------------------------------------------------
def test_the_axis_in_names():
    sc = make_scenario(CONFIG, "hera", "airy", "fiducial", 1, "cut3", diffuse="gsm")
    assert sc.vis_stem == "hera_airy_fiducial_s1_diffuse-gsm" and sc.stem == "hera_airy_fiducial_s1_diffuse-gsm_cut3"
    assert sc.as_dict()["diffuse"] == "gsm"
    both = make_scenario(CONFIG, "hera", "airy", "none", 2, "nocut", noise="season", field="lst4h", diffuse="gsm")
    assert both.axes == "_noise-season_lst4h_diffuse-gsm"
    assert parse_axes(both.axes, CONFIG) == {
        "noise": "season", "field": "lst4h", "track": "none", "gains": "smooth", "diffuse": "gsm"
    }  # fmt: skip
    paper = make_scenario(CONFIG, "hera", "airy", "fiducial", 1, "cut3")
    assert paper.stem == "hera_airy_fiducial_s1_cut3" and paper.diffuse == "none"


def test_paper_scenarios_leave_the_diffuse_sky_out():
    assert all(sc.diffuse == "none" for sc in paper_scenarios(CONFIG))
    diffuse = diffuse_scenarios(CONFIG)
    assert {sc.diffuse for sc in diffuse} == {"none", "gsm"}
    assert len([sc for sc in diffuse if sc.diffuse == "gsm"]) == 7  # fig06d: none, fiducial; fig11d: 5 cuts + nocut


def test_config_errors_name_the_diffuse_key():
    bad = deep_merge(CONFIG, {"sweeps": [{"arrays": ["hera"], "beams": ["airy"], "errors": ["none"], "cuts": ["nocut"],
                                          "diffuse": ["haslam"]}]})  # fmt: skip
    with pytest.raises(ConfigError, match="diffuse 'haslam' is not defined under 'diffuse'"):
        check_config(bad)
    with pytest.raises(ConfigError, match="diffuse 'haslam' is not defined"):
        read_settings(CONFIG).diffuse_sky("haslam")
    assert read_settings(CONFIG).diffuse_sky("none") is None
    assert read_settings(CONFIG).diffuse_sky("gsm").spec == CONFIG["diffuse"]["gsm"]
    with pytest.raises(ConfigError, match=r"diffuse\.mine\.path"):
        check_config(deep_merge(CONFIG, {"diffuse": {"mine": {"model": "file"}}}))
    with pytest.raises(ConfigError, match=r"diffuse\.gsm\.nside"):
        check_config(deep_merge(CONFIG, {"diffuse": {"gsm": {"nside": 12}}}))
    with pytest.raises(ConfigError, match="figure_diffuse"):
        check_config(deep_merge(CONFIG, {"figure_diffuse": "other"}))
    slices = {"d": {"diffuse": ["none", "haslam"]}}
    with pytest.raises(ConfigError, match=r"study\.slices\.d\.diffuse: diffuse 'haslam'"):
        study_plan(deep_merge(CONFIG, {"study": {"slices": slices}}))


def test_sweeps_and_study_slice_carry_the_axis():
    cfg = deep_merge(CONFIG, {"sweeps": [{"arrays": ["hera"], "beams": ["airy"], "errors": ["fiducial"],
                                          "cuts": ["cut3"], "diffuse": ["none", "gsm"]}]})  # fmt: skip
    assert [sc.stem for sc in sweep_scenarios(cfg)] == [
        "hera_airy_fiducial_s1_cut3",
        "hera_airy_fiducial_s1_diffuse-gsm_cut3",
    ]
    plan = study_plan(CONFIG)
    sub = plan[plan["slice"] == "diffuse"]
    assert len(sub) == 2 * 2 * 2 * 3 * 7  # errors x diffuse x filters x seeds x weightings
    assert set(sub["diffuse"]) == {"none", "gsm"} and set(sub["errors"]) == {"none", "fiducial"}
    assert all(s.endswith("_diffuse-gsm") == (d == "gsm") for s, d in zip(sub["vis_stem"], sub["diffuse"]))
    assert "diffuse" in GROUP_COLUMNS and WINDOW_COLUMNS[15] == "diffuse"
    assert WINDOW_COLUMNS[-2:] == ("track", "scenario")  # appended in turn
    # only the diffuse slice and the ablation slice hera (its full scenario has every axis on) add the diffuse sky
    assert (plan.loc[~plan["slice"].isin(["diffuse", "hera"]), "diffuse"] == "none").all()


def test_attributes_and_metrics_tables_carry_the_axis():
    wc = SimpleNamespace(array="hera", beam="airy", errors="none", seed="1", keys=lambda: ["array"])
    axes = {"noise": None, "field": "lst10h", "gains": None, "diffuse": {"name": "gsm", "model": "synchrotron"}}
    assert scenario_attrs(wc, axes)["diffuse"] == "gsm"
    assert scenario_attrs(wc, {**axes, "diffuse": None})["diffuse"] == "none"
    base = {"array": "hera", "beam": "airy", "errors": "fiducial", "seed": 1, "cut": "cut3", "noise": "none",
            "field": "lst10h", "gains": "smooth", "n_window": 10, "f_clean_1": 0.5, "f_clean_0.1": 0.4,
            "f_clean_lowk_1": 0.3}  # fmt: skip
    table = metrics_table([{**base, "diffuse": "gsm", "f_clean_1": 0.1}, base])
    assert list(table["diffuse"]) == ["gsm", "none"] or list(table["diffuse"]) == ["none", "gsm"]
    paper = paper_field_rows(table)
    assert list(paper["diffuse"]) == ["none"] and float(paper["f_clean_1"].iloc[0]) == 0.5


def _study_window():
    rows = []
    for errors in ("none", "fiducial"):
        for diffuse in ("none", "gsm"):
            for seed in (1, 2, 3):
                for i, w in enumerate(["cut3", "cut6", "nocut", "gauss3"]):
                    good = 0.9 - 0.1 * i if diffuse == "none" else 0.5 + 0.1 * i
                    rows.append({"slice": "diffuse", "array": "hera", "beam": "airy", "errors": errors, "seed": seed,
                                 "weighting": w, "noise": "none", "field": "lst10h", "gains": "smooth",
                                 "smoothing": "none", "filter": "none", "diffuse": diffuse, "n_window": 100,
                                 "f_clean_1": good, "f_clean_0.1": good,
                                 "f_clean_lowk_1": good + 0.01 * seed})  # fmt: skip
    return pd.DataFrame(rows)


def test_optimum_tells_the_skies_apart_and_fig18_draws():
    window = _study_window()
    opt = optimum_table(window)
    best = opt[opt["metric"] == "f_clean_lowk_1"].set_index(["errors", "diffuse"])["best_weighting"]
    assert best[("fiducial", "none")] == "cut3" and best[("fiducial", "gsm")] == "gauss3"
    fig = fig18_diffuse(window)
    lines = [line for ax in fig.axes for line in ax.get_lines()]
    assert len(fig.axes) == 2 and len(lines) >= 8
    empty = fig18_diffuse(window.iloc[0:0])
    assert any("not run" in t.get_text() for ax in empty.axes for t in ax.texts)
    text = study_captions(opt)["fig18_diffuse"]
    assert "fiducial errors, diffuse gsm: gauss3" in text


def test_diffuse_captions_compare_with_gleam_alone():
    base = {"array": "hera", "beam": "airy", "seed": 1, "n_window": 10, "f_clean_0.1": 0.1}
    rows = [
        {**base, "errors": e, "cut": c, "diffuse": d, "f_clean_1": f, "f_clean_lowk_1": f / 2}
        for e, c in (("none", "nocut"), ("fiducial", "nocut"), ("fiducial", "cut3"))
        for d, f in (("none", 0.8), ("gsm", 0.6))
    ]
    caps = diffuse_captions(pd.DataFrame(rows), seed=1)
    assert (
        "no errors 60 % of the window, 30 % of the low-k corner (GLEAM alone: 80 %, 40 %)"
        in caps["fig06d_fiducial_diffuse"]
    )
    assert "cut3 60 %" in caps["fig11d_cutoffs_diffuse"] and "'gsm'" in caps["fig11d_cutoffs_diffuse"]


def test_study_captions_read_one_seed_std_from_csv(tmp_path):
    """optimum.csv is read with keep_default_na=False: a single seed's std (NaN) comes back as an empty string."""
    window = _study_window()
    opt = optimum_table(window[window["seed"] == 1])
    path = tmp_path / "optimum.csv"
    opt.to_csv(path, index=False)
    text = study_captions(pd.read_csv(path, keep_default_na=False))["fig18_diffuse"]
    assert "± n/a" in text

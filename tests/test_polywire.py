"""The poly beam wired through the scenario: errors, antennas, simulate_scenario, vis records, Omega_pp, config."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from nonred.config import check_config, deep_merge, figure_scenarios, paper_scenarios
from nonred.instrument.antennas import draw_antennas, draw_gains, draw_scenario_antennas
from nonred.instrument.layout import build_layout
from nonred.instrument.polybeam import OUTLIER_STRETCH, PolyBeams, draw_poly_perturbations, poly_omega_pp
from nonred.names import ConfigError, parse_errors
from nonred.simulate.visibilities import simulate_redundant, simulate_scenario
from nonred.workflow.power import nominal_omega_pp

DATA = Path(__file__).parent / "data"
HEX3 = build_layout(3, 14.6, split=False)  # 19 antennas, 30 groups
FREQS = np.linspace(140e6, 160e6, 8)


def _sky(n_src=12, seed=9):
    """The sky of tests/data/airy_hex3_before_poly.npz (do not change the draws)."""
    rng = np.random.default_rng(seed)
    n = rng.uniform(np.cos(np.radians(80)), 1.0, n_src)
    phi = rng.uniform(0, 2 * np.pi, n_src)
    s = np.sqrt(1 - n**2)
    lmn = np.column_stack([s * np.cos(phi), s * np.sin(phi), n])
    flux = rng.uniform(15, 100, n_src) * (FREQS[:, None] / 151e6) ** rng.normal(-0.8, 0.2, n_src)
    return lmn, flux


def _poly_scenario(errors, *, seed=3, sets=None, outlier_antenna=0):
    lmn, flux = _sky()
    sig = parse_errors(errors, beam="poly", sets=sets)
    ants, poly = draw_scenario_antennas(HEX3.n_ant, sigmas=sig, beam="poly", seed=seed, outlier_antenna=outlier_antenna)
    gains = draw_gains(FREQS, HEX3.n_ant, seed=seed)
    ds = simulate_scenario(
        HEX3, freqs=FREQS, lmn=lmn, flux=flux, beam="poly", antennas=ants, gains=gains, poly_beams=poly
    )
    return ds, ants, poly


def test_the_paper_airy_scenario_is_unchanged_by_the_poly_wiring():
    # reference written with main's simulate_scenario before the poly beam was wired (same inputs, seed 3)
    ref = np.load(DATA / "airy_hex3_before_poly.npz")
    lmn, flux = _sky()
    ants = draw_antennas(HEX3.n_ant, sigmas=parse_errors("fiducial"), seed=3)
    gains = draw_gains(FREQS, HEX3.n_ant, seed=3)
    ds = simulate_scenario(HEX3, freqs=FREQS, lmn=lmn, flux=flux, beam="airy", antennas=ants, gains=gains)
    for name in ("vis_true", "vis_redundant"):
        scale = np.abs(ref[name]).max()
        np.testing.assert_allclose(ds[name].values, ref[name], rtol=0, atol=1e-12 * scale)
    assert not any(v.startswith("beam_") for v in ds.data_vars)
    assert ds.attrs["baseline_beam"] == "sqrt_power"
    # the airy path of draw_scenario_antennas is draw_antennas itself
    same, poly = draw_scenario_antennas(HEX3.n_ant, sigmas=parse_errors("fiducial"), beam="airy", seed=3)
    assert poly is None
    np.testing.assert_array_equal(same.dpos, ants.dpos)
    np.testing.assert_array_equal(same.aperture_x, ants.aperture_x)


def test_neutral_perturbations_give_the_nominal_poly_beam():
    lmn, flux = _sky()
    ants = draw_antennas(HEX3.n_ant, sigmas={"position": 0.0, "beamsize": 0.0, "pointing": 0.0}, seed=1)
    gains = draw_gains(FREQS, HEX3.n_ant, seed=1)
    neutral = draw_poly_perturbations(
        HEX3.n_ant, mainlobe=0.0, stretch=0.0, rotation=0.0, sidelobe=0.0, outlier=None, rng=np.random.default_rng(5)
    )
    kw = dict(freqs=FREQS, lmn=lmn, flux=flux, beam="poly", antennas=ants, gains=gains)
    a = simulate_scenario(HEX3, **kw, poly_beams=neutral)
    b = simulate_scenario(HEX3, **kw)  # nominal beams by default
    np.testing.assert_allclose(a["vis_true"].values, b["vis_true"].values, rtol=0, atol=1e-12)
    # rotation alone acts on no circular beam: rotation-fiducial equals none exactly
    rot, _, _ = _poly_scenario("rotation-fiducial")
    none, _, _ = _poly_scenario("none")
    np.testing.assert_array_equal(rot["vis_true"].values, none["vis_true"].values)


def test_redundant_poly_antennas_match_vis_redundant_per_group():
    ds, _, poly = _poly_scenario("none")
    assert np.all(poly.xstretch == 1.0) and poly.perturb_scale == 0.0
    vis, red = ds["vis_true"].values, ds["vis_redundant"].values
    expect = red[:, HEX3.bl_group]
    expect = np.where(HEX3.bl_sign[None, :] < 0, np.conj(expect), expect)
    np.testing.assert_allclose(vis, expect, rtol=0, atol=1e-12 * np.abs(red).max())
    # vis_redundant is the sum of A^2 S over sources: a zenith source gives its flux on every group
    zen = simulate_redundant(
        HEX3.group_vector, FREQS, np.array([[0.0, 0.0, 1.0]]), np.ones((FREQS.size, 1)), beam="poly"
    )
    np.testing.assert_allclose(zen, 1.0, rtol=0, atol=1e-12)


def test_poly_vis_records_every_antennas_beam_and_round_trips(tmp_path):
    from nonred.io import read_dataset, write_dataset

    ds, ants, poly = _poly_scenario("fiducial")
    assert ds.attrs["beam"] == "poly" and ds.attrs["baseline_beam"] == "voltage"
    for name in ("beam_mainlobe_scale", "beam_xstretch", "beam_ystretch", "beam_rotation_deg"):
        assert ds[name].dims == ("ant",) and "units" in ds[name].attrs
    assert ds["beam_perturb_coeffs"].dims == ("ant", "coeff")
    assert ds.attrs["beam_perturb_scale"] == 0.1
    assert ds.attrs["beam_mainlobe_width_rad"] == 0.3 and ds.attrs["beam_transition_width_rad"] == 0.05
    path = tmp_path / "v.nc"
    write_dataset(ds, path, config_hash="x")
    back = PolyBeams.from_dataset(read_dataset(path))
    l, m = np.array([0.0, 0.3, -0.5, 0.7]), np.array([0.0, 0.2, 0.4, -0.6])
    np.testing.assert_array_equal(back.voltage(l, m, FREQS), poly.voltage(l, m, FREQS))
    np.testing.assert_array_equal(back.perturb_coeffs, poly.perturb_coeffs)
    # the antennas moved exactly as the Airy beam's position-fiducial antennas do (one position stream)
    airy = draw_antennas(HEX3.n_ant, sigmas=parse_errors("position-fiducial"), seed=3)
    np.testing.assert_array_equal(ants.dpos, airy.dpos)
    np.testing.assert_array_equal(ds["antpos_true"].values, HEX3.antpos + airy.dpos)


def test_single_types_and_the_outlier_antenna():
    _, _, main = _poly_scenario("mainlobe-fiducial")
    assert np.std(main.mainlobe_scale - 1) == pytest.approx(0.02, rel=0.5)
    assert np.all(main.xstretch == 1.0) and main.perturb_scale == 0.0
    sets = {"polyout": {"position": 0.02, "stretch": 0.02, "outlier": True}}
    _, _, out = _poly_scenario("polyout", sets=sets, outlier_antenna=4)
    assert out.xstretch[4] == out.ystretch[4] == OUTLIER_STRETCH
    _, _, plain = _poly_scenario("stretch-fiducial")
    keep = np.arange(HEX3.n_ant) != 4
    np.testing.assert_array_equal(out.xstretch[keep], plain.xstretch[keep])  # the others keep their draws
    with pytest.raises(ValueError, match="not an antenna of this array"):
        _poly_scenario("polyout", sets=sets, outlier_antenna=19)


def test_poly_beams_only_with_beam_poly():
    lmn, flux = _sky()
    ants = draw_antennas(HEX3.n_ant, sigmas=parse_errors("none"), seed=1)
    with pytest.raises(ValueError, match="apply to beam 'poly' only"):
        simulate_scenario(
            HEX3, freqs=FREQS, lmn=lmn, flux=flux, beam="airy", antennas=ants,
            gains=draw_gains(FREQS, HEX3.n_ant, seed=1), poly_beams=PolyBeams.nominal(HEX3.n_ant),
        )  # fmt: skip


def test_power_spectrum_normalisation_dispatches_on_the_beam():
    from nonred.instrument.beams import omega_pp

    f = 150e6
    assert nominal_omega_pp("poly", f) == pytest.approx(float(poly_omega_pp(np.array([f]))[0]), rel=1e-15)
    assert nominal_omega_pp("airy", f, aperture=6.0) == float(omega_pp("airy", np.array([f]), aperture=6.0)[0])
    # the poly beam is wider than the 6 m Airy beam (FWHM ~ 12 deg against 9.8 deg at 150 MHz)
    assert nominal_omega_pp("poly", f) > nominal_omega_pp("airy", f)


def _config(**overlay):
    import yaml
    from conftest import ROOT

    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    return deep_merge(base, overlay)


def test_config_stops_on_error_types_of_another_beam():
    ok = _config(
        sweeps=[{"arrays": ["hera"], "beams": ["poly"], "errors": ["fiducial", "polyoutlier"], "cuts": ["cut3"]}]
    )
    check_config(ok)
    bad = [
        ("airy", "mainlobe-fiducial", "mainlobe"),
        ("gaussian", "polyoutlier", "mainlobe, stretch, rotation, sidelobe, outlier"),
        ("poly", "beamsize-low", "beamsize"),
        ("poly", "pointing-fiducialx2", "pointing"),
    ]
    for beam, errors, named in bad:
        cfg = _config(sweeps=[{"arrays": ["hera"], "beams": [beam], "errors": [errors], "cuts": ["cut3"]}])
        with pytest.raises(ConfigError, match=rf"sweeps: errors '{errors}' asks for {named}.*beam '{beam}'"):
            check_config(cfg)
    with pytest.raises(ConfigError, match="poly_errors"):
        check_config(_config(poly_errors={"mainlobe": {"low": -1.0}}))


def test_poly_figures_stay_out_of_the_default_window_table():
    cfg = _config()
    figs = figure_scenarios(cfg)
    assert [sc.beam for sc in figs["fig04"]] == ["gaussian", "airy", "poly"]
    assert len(figs["fig02p"]) == 12 and {sc.beam for sc in figs["fig07p"]} == {"poly"}
    scen = paper_scenarios(cfg)
    assert [sc for sc in scen if sc.beam == "poly"] == [sc for sc in figs["fig04"] if sc.beam == "poly"]


def test_a_written_poly_vis_file_reads_back_with_xarray(tmp_path):
    ds, _, _ = _poly_scenario("sidelobe-high")
    path = tmp_path / "v.nc"
    ds.to_netcdf(path, auto_complex=True)
    with xr.open_dataset(path, auto_complex=True) as back:
        assert back.attrs["beam_perturb_scale"] == 0.2
        assert back["beam_perturb_coeffs"].shape == (HEX3.n_ant, 8)


# ------------------------------------------------------------------ the study slice `beams` and the figures


def test_the_beams_slice_crosses_beams_with_the_errors_that_apply():
    from nonred.study.plan import study_plan

    plan = study_plan(_config())
    sl = plan[plan["slice"] == "beams"]
    points = sl.drop_duplicates(["beam", "errors"])[["beam", "errors"]].itertuples(index=False, name=None)
    assert list(points) == [
        ("airy", "fiducial"),
        ("poly", "fiducial"),
        ("poly", "mainlobe-fiducial"),
        ("poly", "stretch-fiducial"),
        ("poly", "rotation-fiducial"),
        ("poly", "sidelobe-fiducial"),
        ("poly", "polyoutlier"),
    ]
    assert len(sl) == 7 * 3 * 7 and sl["vis_stem"].nunique() == 21
    # the other slices keep study.beam (but the ablation slice hera, whose full scenario has the poly beam)
    assert set(plan.loc[~plan["slice"].isin(["beams", "hera"]), "beam"]) == {"airy"}
    assert "hera_poly_polyoutlier_s2" in set(sl["vis_stem"])
    bad = _config()
    bad["study"]["slices"] = {"x": {"beams": ["airy"], "errors": ["mainlobe-fiducial"]}}
    with pytest.raises(ConfigError, match=r"study.slices.x.errors: errors 'mainlobe-fiducial' asks for mainlobe"):
        study_plan(bad)
    bad["study"]["slices"] = {"x": {"beams": ["cosine"]}}
    with pytest.raises(ConfigError, match="study.slices.x.beams: beam 'cosine'"):
        study_plan(bad)


def _beams_window():
    """A window of the beams slice where the best weighting differs by beam: cut3 for airy, nocut for poly."""
    rows = []
    for beam, errors, best in (("airy", "fiducial", "cut3"), ("poly", "fiducial", "nocut")):
        for seed in (1, 2):
            for w in ("cut3", "cut6", "nocut", "gauss3"):
                value = 0.8 if w == best else 0.2
                rows.append(
                    {
                        "slice": "beams", "array": "hera", "beam": beam, "errors": errors, "seed": seed,
                        "weighting": w, "noise": "none", "field": "lst10h", "gains": "smooth", "smoothing": "none",
                        "filter": "none", "n_window": 10, "f_clean_1": value + 0.01 * seed, "f_clean_0.1": value,
                        "f_clean_lowk_1": value,
                    }
                )  # fmt: skip
    return __import__("pandas").DataFrame(rows)


def test_the_optimum_is_per_beam():
    from nonred.study.plan import GROUP_COLUMNS, optimum_table

    assert "beam" in GROUP_COLUMNS
    opt = optimum_table(_beams_window())
    best = opt[opt["metric"] == "f_clean_lowk_1"].set_index("beam")["best_weighting"].to_dict()
    assert best == {"airy": "cut3", "poly": "nocut"}


def test_fig17_and_the_poly_figures_draw():
    from matplotlib.figure import Figure

    from nonred.names import POLY_ERROR_TYPES
    from nonred.report.plots.make import FIGURES
    from nonred.report.plots.study import fig17_beams
    from nonred.report.plots.visibility import fig02_redundancy_scatter

    fig = fig17_beams(_beams_window())
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    assert len(fig17_beams(_beams_window().iloc[0:0]).axes) == 2  # "slice not run"
    for name in ("fig02p_redundancy_scatter_poly", "fig07p_error_grid_poly", "fig17_beams"):
        assert name in FIGURES
    grid = {tuple(e.split("-")): _poly_scenario(e)[0] for e in ("mainlobe-high", "stretch-fiducial", "rotation-low")}
    fig = fig02_redundancy_scatter(grid, group=0, types=POLY_ERROR_TYPES)
    assert len(fig.axes) == 4


def test_fig04_caption_names_the_poly_beam_when_it_ran():
    import pandas as pd

    from nonred.report.captions import ReportTables, _run_fig04

    rows = [
        {"array": "hera", "beam": b, "errors": "none", "cut": "nocut", "seed": 1, "noise": "none", "gains": "smooth",
         "field": "lst10h", "f_clean_1": v, "f_clean_lowk_1": v}
        for b, v in (("gaussian", 0.99), ("airy", 0.9), ("poly", 0.8))
    ]  # fmt: skip
    empty = pd.DataFrame()
    t = ReportTables(window=pd.DataFrame(rows), cutoffs=empty, scatter=empty, gains=empty, claims=empty, seed=1)
    text = _run_fig04(t)
    assert "HERA poly beam (FWHM 10.9 deg" in text and "80 % of the window" in text
    t = ReportTables(window=pd.DataFrame(rows[:2]), cutoffs=empty, scatter=empty, gains=empty, claims=empty, seed=1)
    assert "poly" not in _run_fig04(t)


def test_study_captions_take_a_single_seed_slice():
    import pandas as pd

    from nonred.report.captions import study_captions

    opt = pd.DataFrame(
        [{"slice": "beams", "beam": "poly", "errors": "fiducial", "metric": "f_clean_lowk_1", "best_weighting": "cut3",
          "best_mean": 0.5, "best_std": "", "within_1sd": "cut3"}]
    )  # fmt: skip
    text = study_captions(opt)["fig17_beams"]
    assert "poly fiducial: cut3 (0.500 ± n/a" in text

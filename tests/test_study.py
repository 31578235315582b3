"""The weighting study: plan, effective length, optimum table, figures 13-15."""

import copy
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from matplotlib.figure import Figure

from nonred.config import make_scenario
from nonred.names import ConfigError, weighting_kind, weighting_order
from nonred.report.plots.study import (
    fig13_weighting_curves,
    fig14_optimum_vs_level,
    fig15_optimum_fields_gains,
)
from nonred.study.plan import (
    OPTIMUM_COLUMNS,
    PLAN_COLUMNS,
    effective_length,
    error_scale,
    optimum_markdown,
    optimum_table,
    seed_statistics,
    study_plan,
    study_vis_weightings,
)

ROOT = Path(__file__).resolve().parents[1]

STUDY = yaml.safe_load("""
study:
  array: hera
  beam: airy
  seeds: [1, 2, 3, 4, 5]
  weightings: [cut2.31, cut2.5, cut3, cut4, cut5, cut6, cut7.5, cut9, cut12, cut15, nocut,
               gauss1.5, gauss2, gauss3, gauss5, gauss8]
  slices:
    levels: {errors: [fiducialx0.25, fiducialx0.5, fiducial, fiducialx2, fiducialx4,
                      position-fiducial, beamsize-fiducial, pointing-fiducial]}
    noise:  {errors: [fiducial], noise: [none, season]}
    fields: {errors: [fiducial], fields: [lst4h, lst10h, lst16h]}
    gains:  {errors: [none, fiducial], gains: [smooth, ripple4, ripple3], weightings: [cut3, cut6, nocut, gauss3]}
""")


@pytest.fixture()
def config():
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    # the example replaces the configured study whole (a deep merge would keep its slices' seeds and weightings)
    return {**base, "study": copy.deepcopy(STUDY["study"])}


# --------------------------------------------------------------------------
# Plan
# --------------------------------------------------------------------------
def test_plan_counts_of_the_example(config):
    plan = study_plan(config)
    assert tuple(plan.columns) == PLAN_COLUMNS
    counts = plan.groupby("slice", sort=False).size().to_dict()
    assert list(counts) == ["levels", "noise", "fields", "gains"]
    assert counts == {"levels": 8 * 5 * 16, "noise": 2 * 5 * 16, "fields": 3 * 5 * 16, "gains": 2 * 3 * 5 * 4}
    levels = plan[plan["slice"] == "levels"]
    assert levels["vis_stem"].nunique() == 8 * 5
    # each (slice, scenario) once
    assert not plan.duplicated(["slice", "stem"]).any()
    # vis files: 40 levels + 5 noisy + 10 off-default fields + 5 error-free smooth + 2 x 2 x 5 rippled
    vis = study_vis_weightings(plan)
    assert len(vis) == 40 + 5 + 10 + 5 + 20
    assert vis["hera_airy_fiducial_s3"] == list(STUDY["study"]["weightings"])  # union over slices, plan order
    assert vis["hera_airy_none_s1"] == ["cut3", "cut6", "nocut", "gauss3"]
    assert vis["hera_airy_fiducial_s2_gains-ripple3"] == ["cut3", "cut6", "nocut", "gauss3"]
    assert sum(len(v) for v in vis.values()) == plan["stem"].nunique()


def test_plan_names_and_defaults(config):
    plan = study_plan(config)
    noise = plan[(plan["slice"] == "noise") & (plan["noise"] == "season")].iloc[0]
    expected = make_scenario(config, "hera", "airy", "fiducial", 1, "cut2.31", noise="season")
    assert (noise["vis_stem"], noise["stem"]) == (expected.vis_stem, expected.stem)
    assert noise["stem"] == "hera_airy_fiducial_s1_noise-season_cut2.31"
    fields = plan[plan["slice"] == "fields"]
    assert set(fields["vis_stem"]) >= {"hera_airy_fiducial_s1_lst4h", "hera_airy_fiducial_s1"}  # lst10h is the paper's
    # omitted axes take the paper's values
    levels = plan[plan["slice"] == "levels"]
    assert (
        set(levels["noise"]) == {"none"} and set(levels["field"]) == {"lst10h"} and set(levels["gains"]) == {"smooth"}
    )
    # nesting order: errors, noise, field, gains, seed, weighting
    first = levels.iloc[:17]
    assert list(first["weighting"][:16]) == list(STUDY["study"]["weightings"])
    assert first["seed"].tolist() == [1] * 16 + [2]
    assert plan["seed"].dtype.kind == "i"


def test_slice_overrides_and_errors_default(config):
    cfg = copy.deepcopy(config)
    cfg["study"]["slices"] = {"quick": {"noise": ["night"], "seeds": [7], "weightings": ["gauss2", "cut4"]}}
    plan = study_plan(cfg)
    assert len(plan) == 2
    assert plan["errors"].tolist() == ["fiducial", "fiducial"]
    assert plan["seed"].tolist() == [7, 7]
    assert plan["stem"].tolist() == [
        "hera_airy_fiducial_s7_noise-night_gauss2",
        "hera_airy_fiducial_s7_noise-night_cut4",
    ]


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda s: s.pop("array"), "study.array"),
        (lambda s: s.update(colour="red"), "study.colour"),
        (lambda s: s.update(array="huge"), "study.array"),
        (lambda s: s.update(beam="square"), "study.beam"),
        (lambda s: s.update(seeds=[1, 1]), "study.seeds"),
        (lambda s: s.update(seeds=[-1]), "study.seeds"),
        (lambda s: s.update(seeds=[]), "study.seeds"),
        (lambda s: s.update(weightings=["cut3", "box4"]), "study.weightings"),
        (lambda s: s.update(slices={}), "study.slices"),
        (lambda s: s["slices"]["levels"].update(colour=["red"]), "study.slices.levels.colour"),
        (lambda s: s["slices"]["levels"].update(errors=["fiducialx-1"]), "study.slices.levels.errors"),
        (lambda s: s["slices"]["noise"].update(noise=["none", "loud"]), "study.slices.noise.noise"),
        (lambda s: s["slices"]["fields"].update(fields=["lst25h"]), "study.slices.fields.fields"),
        (lambda s: s["slices"]["gains"].update(gains=["wobbly"]), "study.slices.gains.gains"),
        (lambda s: s["slices"]["gains"].update(weightings=["gauss0"]), "study.slices.gains.weightings"),
        (lambda s: s["slices"]["gains"].update(seeds=[1.5]), "study.slices.gains.seeds"),
        (lambda s: s["slices"].update({"Bad-Name": {"errors": ["none"]}}), "study.slices.Bad-Name"),
    ],
)
def test_validation_names_the_key(config, edit, key):
    cfg = copy.deepcopy(config)
    edit(cfg["study"])
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        study_plan(cfg)


def test_missing_study_section(config):
    cfg = dict(config)
    del cfg["study"]
    with pytest.raises(ConfigError, match="^study"):
        study_plan(cfg)


# --------------------------------------------------------------------------
# Weightings and error scales
# --------------------------------------------------------------------------
def test_effective_length():
    assert effective_length("cut2.31") == 2.31
    assert effective_length("cut15") == 15.0
    assert effective_length("gauss1.5") == 1.5
    assert effective_length("nocut") == math.inf
    with pytest.raises(ConfigError):
        effective_length("cut")
    order = sorted(["nocut", "gauss3", "cut6", "cut3", "gauss2"], key=weighting_order)
    assert order == ["gauss2", "cut3", "gauss3", "cut6", "nocut"]


def test_error_scale():
    assert error_scale("fiducialx0.25") == ("all", 0.25)
    assert error_scale("fiducial") == ("all", 1.0)
    assert error_scale("pointing-fiducialx2") == ("pointing", 2.0)
    assert error_scale("position-high") == ("position", pytest.approx(5.0, rel=1e-12))
    assert error_scale("none") == ("none", 0.0)
    family, scale = error_scale("mine", sets={"mine": {"position": 0.02, "pointing": 0.4}})
    assert family == "mixed" and math.isnan(scale)


# --------------------------------------------------------------------------
# Optimum
# --------------------------------------------------------------------------
def _window(values: dict[str, list[float]], *, point=None, metric="f_clean_lowk_1", other=0.5) -> pd.DataFrame:
    """A window table of one point: ``values[weighting]`` = the metric per seed (seeds 1, 2, ...)."""
    point = point or {"slice": "levels", "errors": "fiducial", "noise": "none", "field": "lst10h", "gains": "smooth"}
    rows = []
    for w, per_seed in values.items():
        for seed, v in enumerate(per_seed, start=1):
            row = {
                **point,
                "array": "hera",
                "beam": "airy",
                "seed": seed,
                "weighting": w,
                "n_window": 100,
                "f_clean_1": other,
                "f_clean_0.1": other,
                "f_clean_lowk_1": other,
            }
            row[metric] = v
            rows.append(row)
    return pd.DataFrame(rows)


def test_optimum_known_best_and_within_1sd():
    window = _window(
        {
            "cut3": [0.82, 0.85, 0.88],  # mean 0.85: within one sd (0.1) of the best
            "cut6": [0.8, 0.9, 1.0],  # mean 0.90, std 0.10: the best
            "gauss3": [0.7, 0.75, 0.8],  # mean 0.75: outside
            "nocut": [0.1, 0.1, 0.1],
        }
    )
    opt = optimum_table(window)
    assert tuple(opt.columns) == OPTIMUM_COLUMNS
    assert len(opt) == 3  # one point x three metrics
    row = opt[opt["metric"] == "f_clean_lowk_1"].iloc[0]
    assert row["best_weighting"] == "cut6"
    assert row["best_mean"] == pytest.approx(0.9, abs=1e-12)
    assert row["best_std"] == pytest.approx(0.1, abs=1e-12)
    assert row["n_seeds"] == 3
    assert row["within_1sd"] == "cut3;cut6"
    assert (row["within_1sd_min_len"], row["within_1sd_max_len"]) == (3.0, 6.0)
    # the other metrics are equal for every weighting: a tie of all, won by the shortest
    flat = opt[opt["metric"] == "f_clean_1"].iloc[0]
    assert flat["best_weighting"] == "cut3"
    assert flat["within_1sd"] == "cut3;gauss3;cut6;nocut"
    assert flat["within_1sd_max_len"] == math.inf


def test_optimum_tie_breaking():
    same = [0.6, 0.7]
    assert optimum_table(_window({"cut9": same, "cut6": same, "nocut": [0.1, 0.2]}))["best_weighting"].iloc[2] == "cut6"
    # equal lengths: binary before Gaussian; a shorter Gaussian before a longer cutoff
    opt = optimum_table(_window({"gauss3": same, "cut3": same}))
    assert opt["best_weighting"].iloc[2] == "cut3"
    opt = optimum_table(_window({"cut3": same, "gauss2": same}))
    assert opt["best_weighting"].iloc[2] == "gauss2"
    # a mean only just below is no tie
    opt = optimum_table(_window({"cut3": [0.6, 0.7 - 1e-9], "cut6": same}))
    assert opt["best_weighting"].iloc[2] == "cut6"


def test_optimum_single_seed_and_nan():
    opt = optimum_table(_window({"cut3": [0.5], "cut6": [0.7], "nocut": [0.7]}))
    row = opt[opt["metric"] == "f_clean_lowk_1"].iloc[0]
    assert row["best_weighting"] == "cut6" and row["n_seeds"] == 1
    assert math.isnan(row["best_std"])
    assert row["within_1sd"] == "cut6;nocut"  # no scatter measured: only ties
    # seeds with a NaN metric are left out of the mean; an all-NaN point has no best
    opt = optimum_table(_window({"cut3": [0.5, math.nan], "cut6": [0.4, 0.4]}))
    row = opt[opt["metric"] == "f_clean_lowk_1"].iloc[0]
    assert row["best_weighting"] == "cut3" and row["n_seeds"] == 1
    opt = optimum_table(_window({"cut3": [math.nan], "cut6": [math.nan]}))
    row = opt[opt["metric"] == "f_clean_lowk_1"].iloc[0]
    assert row["best_weighting"] == "" and row["n_seeds"] == 0 and math.isnan(row["best_mean"])


def test_optimum_groups_points_and_reads_metrics_style_tables():
    a = _window({"cut3": [0.9, 0.9], "cut6": [0.5, 0.5]})
    b = _window(
        {"cut3": [0.2, 0.2], "cut6": [0.6, 0.8]},
        point={"slice": "noise", "errors": "fiducial", "noise": "season", "field": "lst10h", "gains": "smooth"},
    )
    window = pd.concat([a, b], ignore_index=True)
    opt = optimum_table(window, metrics=["f_clean_lowk_1"])
    assert opt[["slice", "noise", "best_weighting"]].values.tolist() == [
        ["levels", "none", "cut3"],
        ["noise", "season", "cut6"],
    ]
    # results/metrics/window.csv style: cut = weighting = the name, weighting_kind = the kind
    alt = window.assign(cut=window["weighting"], weighting_kind=window["weighting"].map(weighting_kind))
    pd.testing.assert_frame_equal(optimum_table(alt, metrics=["f_clean_lowk_1"]), opt)
    alt = alt.drop(columns="weighting")  # the name in cut alone
    pd.testing.assert_frame_equal(optimum_table(alt, metrics=["f_clean_lowk_1"]), opt)


def test_optimum_rejects_bad_tables():
    window = _window({"cut3": [0.9, 0.9]})
    with pytest.raises(ValueError, match="repeats"):
        optimum_table(pd.concat([window, window.iloc[:1]]))
    mixed = window.copy()
    mixed.loc[0, "array"] = "half"
    with pytest.raises(ValueError, match="array"):
        optimum_table(mixed)
    with pytest.raises(ValueError, match="slice"):
        optimum_table(window.drop(columns="slice"))


def test_seed_statistics():
    stats = seed_statistics(_window({"nocut": [0.1, 0.3], "cut3": [0.5, 0.9]}), metrics=["f_clean_lowk_1"])
    assert stats["weighting"].tolist() == ["cut3", "nocut"]
    assert stats["mean"].tolist() == pytest.approx([0.7, 0.2], abs=1e-12)
    assert stats["std"].tolist() == pytest.approx([math.sqrt(0.08), math.sqrt(0.02)], abs=1e-12)
    assert stats["length"].tolist() == [3.0, math.inf]


def test_optimum_markdown():
    opt = optimum_table(_window({"cut3": [0.82, 0.85, 0.88], "cut6": [0.8, 0.9, 1.0], "nocut": [0.1, 0.1, 0.1]}))
    md = optimum_markdown(opt)
    assert "## slice levels" in md
    assert "| fiducial | none | lst10h | smooth | f_clean_lowk_1 | cut6 | 0.900 ± 0.100 | 3 | cut3, cut6 | 3–6 |" in md
    assert "| f_clean_1 | cut3 | 0.500 ± 0.000 | 3 | cut3, cut6, nocut | 3–none |" in md
    header = [line for line in md.splitlines() if line.startswith("| errors")]
    assert len(header) == 1 and header[0].count("|") == 11
    assert md.endswith("\n")
    assert "No study results" in optimum_markdown(opt.iloc[0:0])


# --------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------
#: Known optimum lengths of the constructed study: the best cutoff halves as the errors double.
BEST = {"fiducialx0.5": 12.0, "fiducial": 6.0, "fiducialx2": 3.0, "position-fiducial": 9.0}


def _study_window(config, slices=None) -> pd.DataFrame:
    """A constructed window.csv: clean fraction 0.9 - |log2(L / L_best)| / 10 plus a seed offset.

    The offset is the same for every weighting of a seed and averages to 0 over seeds 1-3.
    """
    plan = study_plan(config)
    if slices is not None:
        plan = plan[plan["slice"].isin(slices)]
    rows = []
    for r in plan.itertuples(index=False):
        best = BEST.get(r.errors, 6.0) * (2.0 if r.noise != "none" else 1.0)
        length = effective_length(r.weighting)
        length = 64.0 if math.isinf(length) else length
        value = 0.9 - abs(math.log2(length / best)) / 10 + 0.01 * (r.seed - 2)
        rows.append(
            {
                "slice": r.slice,
                "array": r.array,
                "beam": r.beam,
                "errors": r.errors,
                "seed": r.seed,
                "weighting": r.weighting,
                "noise": r.noise,
                "field": r.field,
                "gains": r.gains,
                "n_window": 50,
                "f_clean_1": value,
                "f_clean_0.1": value - 0.2,
                "f_clean_lowk_1": value,
            }
        )
    return pd.DataFrame(rows)


@pytest.fixture()
def small_config(config):
    cfg = copy.deepcopy(config)
    cfg["study"]["seeds"] = [1, 2, 3]
    cfg["study"]["weightings"] = ["cut3", "cut6", "cut9", "cut12", "nocut", "gauss3"]
    cfg["study"]["slices"]["levels"]["errors"] = ["fiducialx0.5", "fiducial", "fiducialx2", "position-fiducial"]
    return cfg


def test_constructed_optimum(small_config):
    opt = optimum_table(_study_window(small_config))
    lev = opt[(opt["slice"] == "levels") & (opt["metric"] == "f_clean_lowk_1")].set_index("errors")
    assert lev["best_weighting"].to_dict() == {
        "fiducialx0.5": "cut12",
        "fiducial": "cut6",
        "fiducialx2": "cut3",
        "position-fiducial": "cut9",
    }
    assert lev["best_std"].tolist() == pytest.approx([0.01] * 4, abs=1e-12)
    noisy = opt[(opt["slice"] == "noise") & (opt["noise"] == "season") & (opt["metric"] == "f_clean_1")]
    assert noisy["best_weighting"].tolist() == ["cut12"]


def _texts(fig: Figure) -> list[str]:
    return [t.get_text() for ax in fig.axes for t in ax.texts]


def test_fig13(small_config):
    window = _study_window(small_config)
    fig = fig13_weighting_curves(window, sep=14.6)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    ax = fig.axes[2]  # low-k
    assert ax.get_xscale() == "log"
    # one solid cutoff curve per error level, its points the means over seeds
    solid = [line for line in ax.lines if line.get_linestyle() == "-" and line.get_marker() == "o"]
    assert len(solid) == 4
    fiducial = [line for line in solid if line.get_ydata().max() == pytest.approx(0.9, abs=1e-12)]
    assert len(fiducial) == 4  # every level peaks at 0.9 at its own best cutoff
    xs = min(tuple(line.get_xdata()) for line in solid)
    assert list(xs) == [3.0, 6.0, 9.0, 12.0]
    dashed = [line for line in ax.lines if line.get_linestyle() == "--"]
    assert len(dashed) == 4
    assert "none" in [t.get_text() for t in ax.get_xticklabels()]
    assert not _texts(fig)


def test_fig14(small_config):
    window = _study_window(small_config)
    opt = optimum_table(window)
    fig = fig14_optimum_vs_level(opt, window)
    assert isinstance(fig, Figure) and len(fig.axes) == 4
    top_lowk = fig.axes[0]
    curve = [line for line in top_lowk.lines if line.get_linestyle() == "-" and len(line.get_xdata()) == 3]
    assert len(curve) == 1
    assert list(curve[0].get_xdata()) == [0.5, 1.0, 2.0]
    assert list(curve[0].get_ydata()) == [12.0, 6.0, 3.0]
    assert not _texts(fig)


def test_fig15(small_config):
    window = _study_window(small_config)
    opt = optimum_table(window)
    fig = fig15_optimum_fields_gains(opt, window)
    assert isinstance(fig, Figure) and len(fig.axes) == 4
    ax = fig.axes[0]  # fields, low-k
    assert [t.get_text() for t in ax.get_xticklabels()] == ["cut3", "cut6", "cut9", "cut12", "gauss3", "nocut"]
    assert len(ax.patches) == 3 * 6  # three fields x six weightings
    stars = [line for line in ax.lines if line.get_marker() == "*"]
    assert len(stars) == 3
    assert not _texts(fig)


@pytest.mark.parametrize("slices", [["noise", "gains"], ["levels"], ["fields"], []])
def test_figures_with_missing_slices(small_config, slices):
    window = _study_window(small_config, slices)
    opt = optimum_table(window) if not window.empty else pd.DataFrame(columns=list(OPTIMUM_COLUMNS))
    fig13 = fig13_weighting_curves(window)
    fig14 = fig14_optimum_vs_level(opt, window)
    fig15 = fig15_optimum_fields_gains(opt, window)
    assert [len(f.axes) for f in (fig13, fig14, fig15)] == [3, 4, 4]
    assert ("slice 'levels' not run" in _texts(fig13)) == ("levels" not in slices)
    assert ("slice 'levels' not run" in _texts(fig14)) == ("levels" not in slices)
    assert ("slice 'fields' not run" in _texts(fig15)) == ("fields" not in slices)
    assert ("slice 'gains' not run" in _texts(fig15)) == ("gains" not in slices)
    if "noise" in slices and "levels" not in slices:
        drawn = [line for line in fig14.axes[0].lines if len(line.get_xdata())]
        assert len(drawn) >= 2  # the noise slice's points, with and without noise


def test_figures_are_reproducible(small_config, tmp_path):
    from nonred.report.plots.style import save_figure

    window = _study_window(small_config)
    opt = optimum_table(window)
    for i in range(2):
        save_figure(fig14_optimum_vs_level(opt, window), tmp_path / f"f{i}.png")
    assert (tmp_path / "f0.png").read_bytes() == (tmp_path / "f1.png").read_bytes()
    assert np.isfinite(opt["best_mean"]).all()


def test_study_window_joins_plan_and_rows(small_config):
    from nonred.study.plan import WINDOW_COLUMNS, study_window

    plan = study_plan(small_config)
    rows = {
        stem: pd.DataFrame(
            {
                "weighting": ws,
                "n_window": 10,
                "f_clean_1": 0.5,
                "f_clean_0.1": 0.2,
                "f_clean_lowk_1": 0.4,
                "array": "hera",
                "beam": "airy",
                "errors": "x",
                "seed": 1,
                "noise": "none",
                "field": "lst10h",
                "gains": "smooth",
                "config_sha256": "0" * 64,
            }
        )
        for stem, ws in study_vis_weightings(plan).items()
    }
    window = study_window(plan, rows)
    assert tuple(window.columns[: len(WINDOW_COLUMNS)]) == WINDOW_COLUMNS
    assert len(window) == len(plan) and "config_sha256" not in window
    first = next(iter(rows))
    del rows[first]
    with pytest.raises(ValueError, match="study rows missing"):
        study_window(plan, rows)

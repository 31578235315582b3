"""Integration: the reduced DAG (config/ci.yaml) from scratch in a temporary directory."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from conftest import ROOT, ci_snakemake

from nonred.config import paper_scenarios
from nonred.io import read_dataset
from nonred.study.plan import study_plan

STUDY_FIGURE_NAMES = (
    "fig13_weighting_curves",
    "fig14_optimum_vs_level",
    "fig15_optimum_fields_gains",
    "fig16_practice",
    "fig17_beams",
    "fig18_diffuse",
    "fig19_answer",
)


def _ci_config() -> dict:
    import yaml

    from nonred.config import deep_merge

    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    return deep_merge(base, yaml.safe_load((ROOT / "config" / "ci.yaml").read_text()))


pytestmark = pytest.mark.integration


_snakemake = ci_snakemake


@pytest.fixture(scope="module")
def run(reduced_run):
    return reduced_run


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_outputs_exist(run):
    figs = sorted(p.name for p in (run / "results" / "figures").glob("fig0*.png")) + sorted(
        p.name for p in (run / "results" / "figures").glob("fig1[0-2]*.png")
    )
    assert len(figs) == 12, figs
    for png in (run / "results" / "figures").glob("*.png"):
        assert png.stat().st_size > 5000
        assert png.with_suffix(".pdf").stat().st_size > 5000
    assert (run / "results" / "tables" / "errors.tex").exists()


def test_claims_table(run):
    table = pd.read_csv(run / "results" / "claims.csv", keep_default_na=False, dtype={"holds": str})
    assert list(table.columns[:7]) == ["claim", "source", "statement", "quantity", "value", "criterion", "holds"]
    assert set(table["holds"]) <= {"true", "false"}
    assert {"table2_exact", "fig2_fiducial_level", "bigger_arrays_worse", "gain_structure_grows_with_cutoff"} <= set(
        table["claim"]
    )
    # the reduced core is not the paper's: Table 2 cannot match
    assert table.set_index("claim").loc["table2_exact", "holds"] == "false"
    assert (run / "results" / "claims.md").read_text().startswith("# Claims")


def test_report_holds_every_figure_and_the_claims(run):
    import zipfile

    _snakemake(run, "--report", "results/report.zip", "all", "study")
    with zipfile.ZipFile(run / "results" / "report.zip") as zf:
        names = zf.namelist()
    figures = sorted(p.name for p in (run / "results" / "figures").glob("*.png"))
    assert len(figures) == 12 + len(STUDY_FIGURE_NAMES)
    for name in figures + ["claims.csv", "cutoffs.csv", "window.csv", "optimum.csv"]:
        assert any(n.endswith("/" + name) for n in names), name
    captions = sorted((run / "results" / "report" / "captions").glob("fig*.rst"))
    drawn = {f.removesuffix(".png") for f in figures}
    # the captions rule also writes those of the poly figures (target poly), which the report leaves out
    assert drawn <= {c.stem for c in captions}
    assert {c.stem for c in captions} - drawn == {"fig02p_redundancy_scatter_poly", "fig07p_error_grid_poly"}
    for caption in captions:
        if caption.stem not in drawn:
            continue
        text = caption.read_text()
        assert "This run" in text or "signal table" in text, caption


def test_reduced_study(run):
    window = pd.read_csv(run / "results" / "study" / "window.csv")
    for column in [
        "slice",
        "array",
        "beam",
        "errors",
        "seed",
        "weighting",
        "noise",
        "field",
        "gains",
        "n_window",
        "f_clean_1",
        "f_clean_0.1",
        "f_clean_lowk_1",
    ]:
        assert column in window.columns, column
    # config/ci.yaml: levels 2 x 2 seeds x 4, noise 2 x 2 x 4, fields 2 x 2 x 4, gains 2 x 2 x 2 weightings,
    # practice 2 noises (config.yaml's) x 2 gains x 2 smoothings x 2 seeds x 2, filter 2 smoothings x 2 filters x 2,
    # diffuse 2 skies x 2 filters (config.yaml's) x 2, beams (airy fiducial + poly's six sets) x 2,
    # track (none, ci3) x 2 smoothings x 2,
    # hera (full, two ablations, paper) x 2 x 2
    assert len(window) == 16 + 16 + 16 + 8 + 32 + 8 + 8 + 14 + 8 + 16
    assert len(window) == len(study_plan(_ci_config()))
    assert set(window["smoothing"]) == {"none", "dpss30", "dpss30t"} and set(window["filter"]) == {"none", "dayenu"}
    tracks = window[window["track"] == "ci3"]  # the time track: 3 snapshots in memory, no vis file
    assert set(tracks["field"]) == {"none"} and (tracks["n_snapshots"] == 3).all()
    # the track slice's 4 rows, and hera's three track scenarios (full, no-smoothing, no-filter) x 2 seeds x 2
    assert tracks.groupby("slice").size().to_dict() == {"track": 4, "hera": 12}
    assert set(window.loc[window["track"] == "none", "field"]) == {"lst4h", "lst10h"}
    assert not list((run / "results" / "vis").glob("*_track-*"))
    # study_vis simulates in memory too: the only vis files are the paper DAG's (its figures and sweeps)
    paper_vis = {f"{sc.array}_{sc.beam}_{sc.errors}_s{sc.seed}{sc.axes}.nc" for sc in paper_scenarios(_ci_config())}
    written = {p.name for p in (run / "results" / "vis").glob("*.nc")}
    assert written <= paper_vis, sorted(written - paper_vis)
    assert set(window["diffuse"]) == {"none", "gsm"}  # the study's no-error diffuse scenario is in none of them
    assert set(window["noise"]) == {"none", "season"} and set(window["field"]) == {"lst4h", "lst10h", "none"}
    assert window[["f_clean_1", "f_clean_lowk_1"]].apply(lambda c: c.between(0, 1)).all().all()
    optimum = pd.read_csv(run / "results" / "study" / "optimum.csv", keep_default_na=False)
    slices = {"levels", "noise", "fields", "gains", "practice", "filter", "diffuse", "beams", "track", "hera"}
    assert set(optimum["slice"]) == slices
    assert set(optimum["best_weighting"]) <= {"cut3", "cut6", "nocut", "gauss2"}
    for name in STUDY_FIGURE_NAMES:
        assert (run / "results" / "figures" / f"{name}.png").stat().st_size > 5000
        assert "This run" in (run / "results" / "report" / "captions" / f"{name}.rst").read_text()


def test_reduced_answer(run):
    answer = pd.read_csv(run / "results" / "study" / "answer.csv", keep_default_na=False)
    metrics = ("leak_lowk", "leak_window", "f_clean_lowk_1", "f_clean_1")  # the leakage statistics first
    assert list(zip(answer["metric"], answer["scenario"])) == [
        (m, s) for m in metrics for s in ("full", "no-smoothing", "no-filter", "paper")
    ]
    assert set(answer["best_weighting"]) <= {"cut3", "nocut"} and (answer["n_seeds"] == 2).all()
    # the gain is the improvement over nocut: less leakage, or a larger clean fraction
    lower = answer["metric"].str.startswith("leak")
    diff = answer["best_mean"].astype(float) - answer["nocut_mean"].astype(float)
    gain = diff.where(~lower, -diff)
    # (the csv holds 6 significant digits: leakage of ~10 dex differs by up to 1e-4 between the columns)
    scale = answer["nocut_mean"].astype(float).abs().clip(lower=1.0)
    assert ((answer["gain_mean"].astype(float) - gain).abs() <= 2e-5 * scale).all() and (gain >= -2e-5 * scale).all()
    # two seeds tell no weighting apart (five are needed), and the answer says so
    assert not answer["distinguishable"].astype(bool).any() and (answer["n_paired"] == 2).all()
    text = (run / "results" / "study" / "answer.md").read_text()
    assert text.startswith("# The answer for HERA") and "| no-filter | filter none |" in text
    assert "Scenario full: no weighting is distinguishable from no cutoff (only 2 seeds; 5 are needed)." in text
    caption = (run / "results" / "report" / "captions" / "fig19_answer.rst").read_text()
    assert "This run" in caption and "full: " in caption


def test_hera_with_every_axis_returned_is_the_levels_fiducial_row(run):
    """Consistency: the hera slice's ablation `paper` is bit for bit the levels slice's fiducial row.

    The ablation returns every axis to the paper's choice (airy, fiducial, no diffuse sky, smooth gains, no noise,
    no smoothing, no filter).
    """
    window = pd.read_csv(run / "results" / "study" / "window.csv", dtype=str, keep_default_na=False)
    paper = window[(window["slice"] == "hera") & (window["scenario"] == "paper")]
    levels = window[(window["slice"] == "levels") & (window["errors"] == "fiducial")]
    levels = levels[levels["weighting"].isin(paper["weighting"]) & levels["seed"].isin(paper["seed"])]
    cols = [c for c in window.columns if c not in ("slice", "scenario")]
    key = ["seed", "weighting"]
    assert len(paper) == len(levels) == 4
    pd.testing.assert_frame_equal(
        paper[cols].sort_values(key).reset_index(drop=True), levels[cols].sort_values(key).reset_index(drop=True)
    )
    assert (paper["beam"] == "airy").all() and (paper["diffuse"] == "none").all() and (paper["filter"] == "none").all()
    # and the paper's own DAG (calibrate, pspec, metrics) measured the same numbers for the figures' seed
    metrics = pd.read_csv(run / "results" / "metrics" / "window.csv", dtype=str, keep_default_na=False)
    paper_axes = {"array": "hera", "beam": "airy", "errors": "fiducial", "seed": "1", "noise": "none"}
    paper_axes |= {"field": "lst10h", "gains": "smooth", "smoothing": "none", "filter": "none", "diffuse": "none"}
    for col, value in paper_axes.items():
        metrics = metrics[metrics[col] == value]
    dag = metrics.set_index("cut").loc[["cut3", "nocut"], ["n_window", "f_clean_1", "f_clean_0.1", "f_clean_lowk_1"]]
    study = paper[paper["seed"] == "1"].set_index("weighting").loc[["cut3", "nocut"], list(dag.columns)]
    assert dag.to_numpy().tolist() == study.to_numpy().tolist()


def test_table2_of_the_reduced_array(run):
    table = pd.read_csv(run / "results" / "tables" / "cutoffs.csv")
    assert table["cutoff"].astype(str).tolist() == ["minimum", "3", "6", "none"]
    assert table["n_bl"].iloc[-1] == 33 * 32 // 2
    assert table["config_sha256"].nunique() == 1


def test_window_metrics_rows(run):
    window = pd.read_csv(run / "results" / "metrics" / "window.csv")
    assert list(window.columns[:9]) == [
        "array",
        "beam",
        "errors",
        "seed",
        "cut",
        "n_window",
        "f_clean_1",
        "f_clean_0.1",
        "f_clean_lowk_1",
    ]
    # 9 error grid + none x 3 beams + fiducial for 3 arrays + fiducial cut3, cut6 + the ripple claim's scenario,
    # + the sweeps of config/ci.yaml: smoothed/filtered (6 new), diffuse (2), poly (2)
    assert len(window) == 9 + 3 + 3 + 2 + 1 + 6 + 2 + 2
    assert len(window) == len(paper_scenarios(_ci_config()))
    post = window[(window["smoothing"] == "dpss30") & (window["filter"] == "dayenu")]
    assert sorted(post["cut"]) == ["cut3", "nocut"]
    assert (window["diffuse"] == "gsm").sum() == 2 and (window["beam"] == "poly").sum() == 3
    assert list(window.columns[9:13]) == ["noise", "field", "gains", "weighting"]
    assert (window["gains"] == "ripple3").sum() == 1
    assert window[["f_clean_1", "f_clean_0.1"]].apply(lambda c: c.between(0, 1)).all().all()
    assert (window["f_clean_0.1"] <= window["f_clean_1"]).all()


def test_files_carry_provenance_and_units(run):
    for path in list((run / "results").glob("*/*.nc"))[:40]:
        ds = read_dataset(path)
        assert len(ds.attrs["config_sha256"]) == 64, path
        assert "nonred_version" in ds.attrs
        for name, var in ds.variables.items():
            if var.dtype.kind not in "USO":
                assert "units" in var.attrs, (path, name)


def test_nothing_left_to_do_and_reruns_are_identical(run):
    proc = _snakemake(run, "-n")
    assert "Nothing to be done" in proc.stdout + proc.stderr
    fig = run / "results" / "figures" / "fig09_redundancy.pdf"
    png = fig.with_suffix(".png")
    before = _sha(fig), _sha(png)
    _snakemake(run, "--forcerun", "fig09_redundancy", "fig09_redundancy")
    assert (_sha(fig), _sha(png)) == before
    # complex-valued netCDF output too: same config and seed, same bytes
    vis = run / "results" / "vis" / "hera_airy_fiducial_s1.nc"
    cal = run / "results" / "cal" / "hera_airy_fiducial_s1_cut3.nc"
    before = _sha(vis), _sha(cal)
    _snakemake(run, "--forcerun", "simulate", "calibrate", "--", str(vis.relative_to(run)), str(cal.relative_to(run)))
    assert (_sha(vis), _sha(cal)) == before


def test_config_typo_is_named(run, tmp_path):
    bad = run / "config" / "typo.yaml"
    bad.write_text("calibration:\n  cutof: [3]\n")
    proc = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "--configfile", "config/ci.yaml", "config/typo.yaml"],
        cwd=run,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode != 0
    assert "cutof" in proc.stdout + proc.stderr


def test_impossible_cutoff_is_named(run):
    bad = run / "config" / "lowcut.yaml"
    bad.write_text("calibration:\n  cutoffs: [1.5, 3]\n")
    proc = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "--configfile", "config/ci.yaml", "config/lowcut.yaml"],
        cwd=run,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode != 0
    assert "below the minimum calibratable cutoff" in proc.stdout + proc.stderr


def _same_as_recorded(table: Path, recorded: Path, keys: list[str]) -> None:
    """Every column of ``recorded`` has the same strings in ``table`` (new columns and the config hash may differ)."""
    now = pd.read_csv(table, dtype=str, keep_default_na=False).drop(columns=["config_sha256"])
    then = pd.read_csv(recorded, dtype=str, keep_default_na=False)
    assert set(then.columns) <= set(now.columns), sorted(set(then.columns) - set(now.columns))
    now = now[list(then.columns)].sort_values(keys).reset_index(drop=True)
    then = then.sort_values(keys).reset_index(drop=True)
    pd.testing.assert_frame_equal(now, then)


def test_reduced_study_rows_as_recorded(run):
    """The reduced study's rows are those recorded before the redesign (tests/data, session 7), as strings."""
    _same_as_recorded(
        run / "results" / "study" / "window.csv",
        ROOT / "tests" / "data" / "reduced_study_window.csv",
        ["slice", "stem"],
    )


def test_reduced_paper_window_as_recorded(run):
    """The reduced paper DAG's window metrics are those recorded before the redesign, as strings."""
    _same_as_recorded(
        run / "results" / "metrics" / "window.csv",
        ROOT / "tests" / "data" / "reduced_paper_window.csv",
        ["array", "beam", "errors", "seed", "cut", "noise", "field", "gains", "smoothing", "filter", "diffuse"],
    )

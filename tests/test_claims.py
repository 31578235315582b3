"""Tests of nonred.report.claims and the `claims` rule on constructed results where claims hold and where they fail."""

from __future__ import annotations

import csv
import subprocess
import sys

import pandas as pd
import pytest
import yaml
from conftest import ROOT, copy_workflow

from nonred.config import deep_merge
from nonred.io import write_csv
from nonred.report.claims import CLAIM_COLUMNS, claims_markdown, claims_table, evaluate_claims

CONFIG = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
PAPER_CUTS = ["cut3", "cut6", "cut9", "cut12", "cut15", "nocut"]


def _cutoffs() -> pd.DataFrame:
    rows = [
        {
            "cutoff": str(r["cutoff"]),
            "n_bl": r["n_bl"],
            "n_group": r["n_group"],
            "median_gain_error": r["median_gain_error"] + 2e-4,
        }
        for r in CONFIG["claims"]["table2"]
    ]
    return pd.DataFrame(rows)


def _window(overrides: dict | None = None) -> pd.DataFrame:
    """A window table in which every claim of the paper holds (values like the real run's)."""
    values = {
        ("hera", "airy", "none", "nocut"): (0.91, 0.76),
        ("hera", "gaussian", "none", "nocut"): (0.997, 0.95),
        ("hera", "airy", "fiducial", "cut3"): (0.90, 0.745),
        ("hera", "airy", "fiducial", "cut6"): (0.898, 0.71),
        ("hera", "airy", "fiducial", "cut9"): (0.889, 0.58),
        ("hera", "airy", "fiducial", "cut12"): (0.868, 0.38),
        ("hera", "airy", "fiducial", "cut15"): (0.845, 0.25),
        ("hera", "airy", "fiducial", "nocut"): (0.825, 0.20),
        ("half", "airy", "fiducial", "nocut"): (0.906, 0.69),
        ("double", "airy", "fiducial", "nocut"): (0.374, 0.0),
    }
    for kind, (fid, high) in {"position": (0.909, 0.79), "beamsize": (0.883, 0.58), "pointing": (0.878, 0.1)}.items():
        values[("hera", "airy", f"{kind}-low", "nocut")] = (0.91, 0.76)
        values[("hera", "airy", f"{kind}-fiducial", "nocut")] = (fid, 0.5)
        values[("hera", "airy", f"{kind}-high", "nocut")] = (high, 0.0)
    values.update(overrides or {})
    ripple = values.pop("ripple3", (0.5, 0.1))
    rows = [
        {
            "array": a,
            "beam": b,
            "errors": e,
            "seed": 1,
            "cut": c,
            "n_window": 1000,
            "f_clean_1": f1,
            "f_clean_0.1": f1 - 0.1,
            "f_clean_lowk_1": lk,
            "gains": "smooth",
        }
        for (a, b, e, c), (f1, lk) in values.items()
    ]
    rows.append(
        {
            **rows[0],
            "errors": "none",
            "cut": "nocut",
            "f_clean_1": ripple[0],
            "f_clean_lowk_1": ripple[1],
            "gains": "ripple3",
        }
    )
    return pd.DataFrame(rows)


def _scatter(position_high: float = 0.058) -> pd.DataFrame:
    vals = {
        "position": (0.0023, 0.0113, position_high),
        "beamsize": (0.011, 0.056, 0.27),
        "pointing": (0.021, 0.103, 0.54),
    }
    rows = [
        {"errors": f"{t}-{lvl}", "type": t, "level": lvl, "group": 0, "group_length": 14.6, "scatter": v}
        for t, vs in vals.items()
        for lvl, v in zip(("low", "fiducial", "high"), vs)
    ]
    return pd.DataFrame(rows)


def _gains(double: float = 7.8e-4) -> pd.DataFrame:
    frac = dict(zip(PAPER_CUTS, (2.3e-5, 1.3e-4, 1.5e-4, 1.6e-4, 1.8e-4, 2.0e-4)))
    rows = [
        {
            "array": "hera",
            "beam": "airy",
            "errors": "fiducial",
            "seed": 1,
            "cut": c,
            "rms_gain_error": 0.083,
            "frac_high_delay": f,
        }
        for c, f in frac.items()
    ]
    rows += [
        {
            "array": a,
            "beam": "airy",
            "errors": "fiducial",
            "seed": 1,
            "cut": "nocut",
            "rms_gain_error": 0.082,
            "frac_high_delay": f,
        }
        for a, f in (("half", 8.6e-5), ("double", double))
    ]
    return pd.DataFrame(rows)


def _evaluate(**tables) -> dict[str, dict]:
    args = {"cutoffs": _cutoffs(), "window": _window(), "scatter": _scatter(), "gains": _gains(), **tables}
    table = claims_table(evaluate_claims(config=CONFIG, **args))
    assert tuple(table.columns) == CLAIM_COLUMNS
    assert table["claim"].is_unique
    return {r["claim"]: r for r in table.to_dict("records")}


def test_every_claim_holds_on_paper_like_results():
    rows = _evaluate()
    assert len(rows) >= 17
    failing = [k for k, r in rows.items() if r["holds"] != "true"]
    assert failing == []
    # statements are sentences with their commas; CSV quoting keeps every row's fields apart
    assert "51,040 baselines in 1,501 groups" in rows["table2_exact"]["statement"]
    assert any("," in r["statement"] for r in rows.values())


def test_claims_csv_round_trips_commas(tmp_path):
    args = {"cutoffs": _cutoffs(), "window": _window(), "scatter": _scatter(), "gains": _gains()}
    table = claims_table(evaluate_claims(config=CONFIG, **args))
    path = tmp_path / "claims.csv"
    write_csv(table, path)
    back = pd.read_csv(path, keep_default_na=False, dtype=str)
    pd.testing.assert_frame_equal(back, table.astype(str))
    with path.open(newline="") as fh:
        assert all(len(row) == len(CLAIM_COLUMNS) for row in csv.reader(fh))


def test_table2_off_by_one_fails_and_names_the_row():
    bad = _cutoffs()
    bad.loc[bad["cutoff"] == "6", "n_bl"] = 14361
    row = _evaluate(cutoffs=bad)["table2_exact"]
    assert row["holds"] == "false" and "6: 14361/189 vs 14362/189" in row["value"]


def test_table2_noise_column_compared_to_three_decimals():
    bad = _cutoffs()
    bad.loc[bad["cutoff"] == "none", "median_gain_error"] = 0.0586
    assert _evaluate(cutoffs=bad)["table2_exact"]["holds"] == "false"


def test_a_level_far_from_the_paper_fails():
    rows = _evaluate(scatter=_scatter(position_high=0.001))
    assert rows["fig2_high_level"]["holds"] == "false"  # the types are no longer comparable
    assert rows["fig2_low_level"]["holds"] == "true"


def test_window_claims_fail_where_the_numbers_contradict_the_paper():
    # a 9x cutoff better than 6x breaks the monotone trend; a bigger array that is cleaner breaks Fig. 8
    rows = _evaluate(
        window=_window(
            {("hera", "airy", "fiducial", "cut9"): (0.95, 0.9), ("double", "airy", "fiducial", "nocut"): (0.95, 0.9)}
        )
    )
    assert rows["looser_cutoffs_progressively_worse"]["holds"] == "false"
    assert rows["bigger_arrays_worse"]["holds"] == "false"
    assert rows["short_cutoffs_recover_lowk"]["holds"] == "true"


def test_lowk_corner_that_stays_clean_fails_the_fiducial_claim():
    rows = _evaluate(window=_window({("hera", "airy", "fiducial", "nocut"): (0.80, 0.7)}))
    assert rows["fiducial_nocut_empties_lowk"]["holds"] == "false"
    assert rows["fiducial_nocut_contaminates_window"]["holds"] == "true"


def test_ripple_claim():
    assert _evaluate()["gain_ripple3_collapses_lowk"]["holds"] == "true"
    row = _evaluate(window=_window({"ripple3": (0.91, 0.7)}))["gain_ripple3_collapses_lowk"]
    assert row["holds"] == "false" and row["value"] == "0.760, 0.700"


def test_gain_structure_claims():
    rows = _evaluate(gains=_gains(double=5e-5))
    assert rows["gain_structure_grows_with_array"]["holds"] == "false"
    assert rows["gain_structure_grows_with_cutoff"]["holds"] == "true"


def test_missing_scenario_is_recorded_as_not_run():
    window = _window()
    window = window[window["array"] != "double"]
    row = _evaluate(window=window)["bigger_arrays_worse"]
    assert row["holds"] == "false" and row["value"].startswith("not run")


def test_seeds_are_averaged():
    w1, w2 = _window(), _window({("hera", "airy", "fiducial", "cut9"): (0.95, 0.9)})
    w2["seed"] = 2
    # seed 2 alone breaks the trend, but the mean of the two seeds (0.92, 0.74) does too: both seeds count
    rows = _evaluate(window=pd.concat([w1, w2]))
    assert rows["looser_cutoffs_progressively_worse"]["holds"] == "false"
    assert "0.919" in rows["looser_cutoffs_progressively_worse"]["value"]


def test_markdown_summary():
    table = claims_table(
        evaluate_claims(config=CONFIG, cutoffs=_cutoffs(), window=_window(), scatter=_scatter(), gains=_gains())
    )
    text = claims_markdown(table)
    assert f"{len(table)} of {len(table)} claims hold." in text
    assert text.count("\n| ") == len(table) + 1


@pytest.mark.integration
@pytest.mark.parametrize("holds", [True, False])
def test_claims_rule_on_constructed_inputs(tmp_path, holds):
    """Run the `claims` rule of the real Snakefile on constructed input tables."""
    copy_workflow(tmp_path)
    overlay = deep_merge(yaml.safe_load((ROOT / "config" / "ci.yaml").read_text()), {})
    (tmp_path / "overlay.yaml").write_text(yaml.safe_dump(overlay))
    tables = {
        "results/tables/cutoffs.csv": _cutoffs(),
        # config/ci.yaml runs the cutoffs 3 and 6 only: a no-cutoff calibration cleaner than 6x breaks the trend
        "results/metrics/window.csv": _window()
        if holds
        else _window({("hera", "airy", "fiducial", "nocut"): (0.95, 0.9)}),
        "results/metrics/redundancy.csv": _scatter(),
        "results/metrics/gains.csv": _gains(),
    }
    for rel, frame in tables.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        frame.to_csv(tmp_path / rel, index=False)
    cmd = [
        sys.executable,
        "-m",
        "snakemake",
        "-c1",
        "--configfile",
        "config/config.yaml",
        "overlay.yaml",
        "--allowed-rules",
        "claims",
        "--rerun-triggers",
        "mtime",
        "--",
        "results/claims.csv",
    ]
    out = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-3000:]
    table = pd.read_csv(tmp_path / "results/claims.csv", keep_default_na=False, dtype={"holds": str})
    assert set(table["holds"]) <= {"true", "false"}
    row = table.set_index("claim").loc["looser_cutoffs_progressively_worse"]
    assert row["holds"] == ("true" if holds else "false")
    assert (tmp_path / "results/claims.md").read_text().startswith("# Claims")
    assert table["config_sha256"].str.fullmatch("[0-9a-f]{64}").all()

"""The study's practice and filter slices: smoothing and delay-filter axes in the plan, the tables and Fig. 16."""

from __future__ import annotations

import copy
import itertools

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from nonred.names import ConfigError
from nonred.report.plots.practice import fig16_practice
from nonred.study.plan import GROUP_COLUMNS, WINDOW_COLUMNS, optimum_table, study_plan, study_vis_tasks, study_window

SLICES = {
    "practice": {
        "errors": ["fiducial"],
        "gains": ["smooth", "cable"],
        "smoothing": ["none", "dpss30"],
        "seeds": [1, 2],
        "weightings": ["cut3", "nocut"],
    },
    "filter": {"errors": ["fiducial"], "filters": ["none", "dayenu"], "seeds": [1], "weightings": ["cut3", "nocut"]},
}


@pytest.fixture()
def config(paper_config):
    cfg = copy.deepcopy(paper_config)
    cfg["study"]["slices"] = copy.deepcopy(SLICES)
    return cfg


def test_plan_carries_smoothing_and_filter(config):
    plan = study_plan(config)
    assert len(plan) == 2 * 2 * 2 * 2 + 2 * 2
    assert set(plan["smoothing"]) == {"none", "dpss30"} and set(plan["filter"]) == {"none", "dayenu"}
    smoothed = plan[(plan["smoothing"] == "dpss30") & (plan["gains"] == "smooth")].iloc[0]
    assert smoothed["stem"] == f"{smoothed['vis_stem']}_{smoothed['weighting']}_smooth-dpss30"
    tasks = study_vis_tasks(plan)
    # the filter slice's vis files are the practice slice's smooth-gain ones: tasks merge per vis file
    assert tasks["hera_airy_fiducial_s1"] == [
        ["cut3", "none", "none"],
        ["nocut", "none", "none"],
        ["cut3", "dpss30", "none"],
        ["nocut", "dpss30", "none"],
        ["cut3", "none", "dayenu"],
        ["nocut", "none", "dayenu"],
    ]
    assert "hera_airy_fiducial_s2_gains-cable" in tasks


def test_undefined_smoother_or_filter_named(config):
    config["study"]["slices"]["practice"]["smoothing"] = ["none", "dpss99"]
    with pytest.raises(ConfigError, match="dpss99"):
        study_plan(config)
    config["study"]["slices"]["practice"]["smoothing"] = ["none"]
    config["study"]["slices"]["filter"]["filters"] = ["wiener"]
    with pytest.raises(ConfigError, match="wiener"):
        study_plan(config)


def _window(config):
    plan = study_plan(config)
    rows = {}
    rng = np.random.default_rng(0)
    for vis_stem, tasks in study_vis_tasks(plan).items():
        frame = []
        for weighting, smoothing, filt in tasks:
            base = 0.5 + 0.2 * (smoothing != "none") + 0.1 * (filt != "none") - 0.1 * (weighting == "nocut")
            value = float(np.clip(base + 0.01 * rng.standard_normal(), 0, 1))
            frame.append(
                {"weighting": weighting, "smoothing": smoothing, "filter": filt, "n_window": 100}
                | {"f_clean_1": value, "f_clean_0.1": value / 2, "f_clean_lowk_1": value}
            )
        sc = plan[plan["vis_stem"] == vis_stem].iloc[0]
        rows[vis_stem] = pd.DataFrame(frame).assign(
            **{k: sc[k] for k in ("array", "beam", "errors", "seed", "noise", "field", "gains")}
        )
    return study_window(plan, rows)


def test_window_and_optimum_per_smoothing_and_filter(config):
    window = _window(config)
    assert tuple(window.columns[: len(WINDOW_COLUMNS)]) == WINDOW_COLUMNS
    assert list(WINDOW_COLUMNS[13:16]) == ["smoothing", "filter", "diffuse"]  # in place; later axes append
    assert list(WINDOW_COLUMNS[-2:]) == ["track", "scenario"]
    opt = optimum_table(window)
    assert {"smoothing", "filter"} <= set(GROUP_COLUMNS) <= set(opt.columns)
    practice = opt[(opt["slice"] == "practice") & (opt["metric"] == "f_clean_lowk_1")]
    # one optimum per (gains, smoothing) point; the constructed data make cut3 best everywhere
    assert sorted(itertools.product(["cable", "smooth"], ["dpss30", "none"])) == sorted(
        zip(practice["gains"], practice["smoothing"])
    )
    assert set(practice["best_weighting"]) == {"cut3"}


def test_fig16_draws_one_curve_per_smoothing_and_gains(config):
    window = _window(config)
    fig = fig16_practice(window)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 2  # two metrics x one noise level
    ax = fig.axes[1]
    # errorbar containers: smoothing (2) x gains (2)
    assert len(ax.containers) == 4
    assert [t.get_text() for t in ax.get_xticklabels()] == ["cut3", "nocut"]
    empty = fig16_practice(window[window["slice"] == "filter"])
    assert any("not run" in t.get_text() for ax in empty.axes for t in ax.texts)


def test_manuscript_macros_stay_unique_with_the_new_axes(config):
    import re

    from nonred.report.manuscript import study_latex

    macros, table = study_latex(optimum_table(_window(config)))
    names = re.findall(r"\\newcommand\{\\(\w+)\}", macros)
    assert len(names) == len(set(names)) > 0
    assert "StudybestPracticeFiducialNoneLstOneZeroHSmoothSmoothDpssThreeZero" in names
    # rows without smoothing or filter keep the macro names they had before these axes
    assert "StudybestPracticeFiducialNoneLstOneZeroHSmooth" in names
    assert "smooth; smooth dpss30" in table


def test_manuscript_nocut_macros(config):
    import re

    from nonred.report.manuscript import study_latex

    window = _window(config)
    macros, _ = study_latex(optimum_table(window), window=window)
    value = re.search(r"\\newcommand\{\\StudynocutPracticeFiducialNoneLstOneZeroHSmooth\}\{([0-9.]+)\}", macros)
    expected = window[
        (window["slice"] == "practice")
        & (window["weighting"] == "nocut")
        & (window["gains"] == "smooth")
        & (window["smoothing"] == "none")
    ]["f_clean_lowk_1"].mean()
    assert value is not None and float(value.group(1)) == pytest.approx(100 * expected, abs=0.05)


def test_select_runs_only_the_named_slices(config):
    config["study"]["select"] = ["filter"]
    plan = study_plan(config)
    assert set(plan["slice"]) == {"filter"}
    config["study"]["select"] = ["filter", "nosuch"]
    with pytest.raises(ConfigError, match="nosuch"):
        study_plan(config)


def test_slice_costs_split_shared_jobs():
    from nonred.study.plan import slice_costs

    window = pd.DataFrame(
        {"slice": ["a", "a", "b", "b", "b"], "vis_stem": ["v1", "v1", "v1", "v2", "v2"], "f_clean_1": 0.5}
    )
    costs = slice_costs(window, {"v1": 30.0})
    a, b = costs.set_index("slice").loc["a"], costs.set_index("slice").loc["b"]
    # v1 has three rows (two of a, one of b): a pays 2/3 of it; v2 has no benchmark
    assert a["seconds"] == pytest.approx(20.0) and b["seconds"] == pytest.approx(10.0)
    assert (a["n_jobs"], a["n_rows"], b["n_jobs"], b["n_rows"]) == (1, 2, 2, 3)
    assert b["missing"] == 1 and a["missing"] == 0
    assert costs["seconds"].sum() == pytest.approx(30.0)
    assert list(slice_costs(window.iloc[:0], {}).columns) == ["slice", "n_jobs", "n_rows", "seconds", "missing"]

"""Tests of the registries: the scenario axes (nonred.axes) and the figures (nonred.figures), and what they derive."""

from __future__ import annotations

import dataclasses
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml

from nonred import axes as registry
from nonred import names
from nonred.axes import AXES, AXIS, STAGES, later_axes, stage_axes, sweep_axes
from nonred.config import (
    Scenario,
    check_axis_value,
    deep_merge,
    figure_scenarios,
    make_scenario,
    parse_axes,
    sweep_scenarios,
)
from nonred.figures import BY_KEY, FIGURES, figure_keys, figure_names
from nonred.names import ConfigError, parse_post
from nonred.report import captions
from nonred.report.plots import make
from nonred.study import plan

ROOT = Path(__file__).resolve().parents[1]
CONFIG = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
SCHEMA = yaml.safe_load((ROOT / "config" / "schema.yaml").read_text())


def _section(tree, dotted):
    """The config entry at a dotted path (``noise.levels``), or None."""
    for part in dotted.split("."):
        tree = tree.get(part) if isinstance(tree, dict) else None
    return tree


def _a_value(axis):
    """A value of ``axis`` other than its default: the first name defined in its config section (the field: lst4h)."""
    if axis.section is None:
        return "lst4h"
    return next(iter(_section(CONFIG, axis.section)))


# ---------------------------------------------------------------- the axis registry


def test_axes_are_distinct_and_well_formed():
    for attr in ("key", "option"):
        values = [getattr(a, attr) for a in AXES]
        assert len(set(values)) == len(values), attr
    for stage in STAGES:
        markers = [a.marker for a in stage_axes(stage)]
        assert len(set(markers)) == len(markers), stage
    for a in AXES:
        assert a.stage in STAGES
        assert re.compile(a.pattern).groups == 0, a.key
        assert (a.default is None) == (a.section is None) == (a.key == "field"), a.key
        if a.default is not None:
            assert re.fullmatch(a.pattern, a.default), a.key
        assert a.label and a.description.endswith(".") and a.meaning


def test_every_section_is_in_the_config_and_the_schema():
    for a in AXES:
        if a.section is None:
            continue
        assert isinstance(_section(CONFIG, a.section), dict) and _section(CONFIG, a.section), a.section
        node = SCHEMA
        for part in a.section.split("."):
            node = node["properties"][part]
        assert node["type"] == "object", a.section


def test_stage_order_follows_the_registry():
    # the paper's file names: these parts in this order (a new axis may follow them)
    assert [a.key for a in names.VIS_AXES][:5] == ["noise", "field", "track", "gains", "diffuse"]
    assert [a.key for a in names.CAL_AXES][:1] == ["smoothing"] and [a.key for a in names.PSPEC_AXES][:1] == ["filter"]
    for stage in STAGES:
        assert [a.key for a in stage_axes(stage)] == [a.key for a in AXES if a.stage == stage]
    assert names.AXIS_WILDCARDS["axes"] == names.AXES_PATTERN
    assert names.AXIS_WILDCARDS["calaxes"] == names.CAL_AXES_PATTERN
    assert names.AXIS_WILDCARDS["psaxes"] == names.PSPEC_AXES_PATTERN
    assert names.AXIS_WILDCARDS["smoothing"] == AXIS["smoothing"].pattern
    assert "**AXIS_WILDCARDS" in (ROOT / "Snakefile").read_text()


def test_later_axes_are_the_tables_optional_columns():
    # the columns the first tables lack, in the order the metrics table sorts by (a new axis follows them)
    assert list(names.LATER_AXIS_DEFAULTS)[:3] == ["smoothing", "filter", "diffuse"]
    assert list(names.STUDY_AXIS_DEFAULTS)[:4] == ["smoothing", "filter", "diffuse", "track"]
    assert [a.key for a in later_axes()] == list(names.STUDY_AXIS_DEFAULTS)
    assert set(names.STUDY_AXIS_DEFAULTS) - set(names.LATER_AXIS_DEFAULTS) == {a.key for a in AXES if not a.in_sweeps}


def test_scenario_has_a_field_per_axis_with_its_default():
    fields = {f.name: f.default for f in dataclasses.fields(Scenario)}
    missing = [a.key for a in AXES if a.key not in fields]
    assert not missing, f"add to nonred.config.Scenario the fields {missing}"
    for a in AXES:
        if a.default is not None:
            assert fields[a.key] == a.default, a.key


@pytest.mark.parametrize("key", list(AXIS))
def test_every_axis_is_spelled_in_its_stage_and_read_back(key):
    axis, value = AXIS[key], _a_value(AXIS[key])
    sc = make_scenario(CONFIG, "hera", "airy", "fiducial", 1, "cut3", **{key: value})
    assert getattr(sc, key) == value and sc.as_dict()[key] == value
    part = f"_{axis.marker}{value}"
    paper = make_scenario(CONFIG, "hera", "airy", "fiducial", 1, "cut3")
    if axis.stage == "vis":
        assert sc.vis_stem == paper.vis_stem + part and sc.axes == part
        read = parse_axes(sc.axes, CONFIG)
        assert read[key] == value
    else:
        assert sc.vis_stem == paper.vis_stem and sc.stem == paper.stem + part
        calaxes, psaxes = (part, "") if axis.stage == "cal" else ("", part)
        assert parse_post(calaxes, psaxes)[key] == value


def test_check_axis_value_names_the_key_and_the_section():
    for a in AXES:
        assert check_axis_value(CONFIG, a.key, _a_value(a), where="here") == _a_value(a)
        if a.default is not None:
            assert check_axis_value(CONFIG, a.key, a.default, where="here") == a.default
            with pytest.raises(ConfigError, match=rf"^here: {a.key} 'zz9' is neither .* '{re.escape(a.section)}'"):
                check_axis_value(CONFIG, a.key, "zz9", where="here")
    with pytest.raises(ConfigError, match="^here: field 'lst25h'"):
        check_axis_value(CONFIG, "field", "lst25h", where="here")


def test_sweeps_take_every_sweep_axis_of_the_registry():
    entry = {"arrays": ["hera"], "beams": ["airy"], "errors": ["none"], "cuts": ["nocut"], "seeds": [1]}
    entry.update({a.option: [a.default or "lst10h", _a_value(a)] for a in sweep_axes()})
    found = sweep_scenarios({**CONFIG, "sweeps": [entry]})
    assert len(found) == 2 ** len(sweep_axes())
    for a in sweep_axes():
        assert {getattr(sc, a.key) for sc in found} == {a.default or "lst10h", _a_value(a)}
    assert "track" not in {a.key for a in sweep_axes()}  # a track has no vis file: study only


def test_study_keys_and_columns_hold_every_axis():
    assert set(plan.SCENARIO_AXES) == {"beams", "errors", *(a.option for a in AXES)}
    for columns in (plan.PLAN_COLUMNS, plan.GROUP_COLUMNS, plan.WINDOW_COLUMNS):
        assert {a.key for a in AXES} <= set(columns)
    # columns in the order the axes were added: a table written before an axis is a prefix of one after
    order = [c for c in plan.WINDOW_COLUMNS if c in AXIS]
    assert order == [a.key for a in registry.column_axes()]
    assert order[:7] == ["noise", "field", "gains", "smoothing", "filter", "diffuse", "track"]
    assert plan.GROUP_COLUMNS[:10] == (
        "slice", "errors", "noise", "field", "gains", "smoothing", "filter", "diffuse", "beam", "track",
    )  # fmt: skip
    assert plan.GROUP_COLUMNS[-1] == "scenario"


def test_study_slice_of_every_axis_plans_its_values():
    study = {
        "array": "hera",
        "beam": "airy",
        "seeds": [1],
        "weightings": ["cut3"],
        "slices": {a.key: {a.option: [a.default or "lst10h", _a_value(a)]} for a in AXES},
    }
    rows = plan.study_plan({**CONFIG, "study": study})
    for a in AXES:
        assert rows.loc[rows["slice"] == a.key, a.key].tolist() == [a.default or "lst10h", _a_value(a)]


# ---------------------------------------------------------------- the generated blocks


def _schema_properties(path):
    node = SCHEMA
    for part in path:
        node = node[part]
    return node["properties"]


@pytest.mark.parametrize(
    ("block", "path"),
    [
        ("scenario_axes", ("definitions", "scenario_axes")),
        ("slices", ("properties", "study", "properties", "slices", "additionalProperties")),
        ("sweeps", ("properties", "sweeps", "items")),
    ],
)
def test_schema_axis_blocks_equal_the_registry(block, path):
    props = _schema_properties(path)
    axes = registry.SCHEMA_BLOCKS[block][1]
    assert {k: v for k, v in props.items() if k in {a.option for a in AXES}} == registry.schema_properties(axes)


def test_generated_files_are_current():
    for rel in registry.GENERATED_FILES:
        path = ROOT / rel
        assert registry.generated_text(path, path.read_text()) == path.read_text(), f"run python -m nonred.axes ({rel})"
    assert registry.main(["--check", "--root", str(ROOT)]) == 0


def test_drift_is_found_and_regenerated(tmp_path, capsys):
    for rel in registry.GENERATED_FILES:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / rel, tmp_path / rel)
    schema = tmp_path / "config" / "schema.yaml"
    docs = tmp_path / "docs" / "scenarios.md"
    schema.write_text(schema.read_text().replace("Noise levels (none or keys", "Noise (none or keys", 1))
    docs.write_text(docs.read_text().replace("| thermal noise |", "| noise |", 1))
    assert registry.main(["--check", "--root", str(tmp_path)]) == 1
    assert "config/schema.yaml, docs/scenarios.md" in capsys.readouterr().err
    assert registry.main(["--root", str(tmp_path)]) == 0
    assert schema.read_text() == (ROOT / "config" / "schema.yaml").read_text()
    assert docs.read_text() == (ROOT / "docs" / "scenarios.md").read_text()


def test_a_new_axis_reaches_the_schema_and_the_docs(monkeypatch):
    extra = dataclasses.replace(
        AXIS["diffuse"], key="rfi", marker="rfi-", section="rfi", option="rfi", label="RFI", meaning="RFI flags"
    )
    monkeypatch.setattr(registry, "AXES", (*AXES, extra))
    assert "rfi" in registry.schema_properties(registry.AXES)
    assert any(line.startswith("| `_rfi-{name}` | RFI | a key of `rfi` |") for line in registry.docs_table())


def test_missing_markers_stop():
    with pytest.raises(ValueError, match="markers"):
        registry.generated_text(Path("docs/scenarios.md"), "no markers here\n")


# ---------------------------------------------------------------- the figure registry


def test_figures_are_distinct_and_targeted():
    assert len({f.key for f in FIGURES}) == len(FIGURES) == len({f.name for f in FIGURES})
    assert figure_keys("all") == tuple(f"fig{n:02d}" for n in range(1, 13))
    assert figure_keys("study") == tuple(f"fig{n}" for n in range(13, 20))
    assert {f.category for f in FIGURES if f.target == "study"} == {"Study"}
    assert BY_KEY["fig06"].name == "fig06_fiducial"
    with pytest.raises(ValueError, match="target"):
        dataclasses.replace(FIGURES[0], target="paper")


def test_every_figure_has_one_builder():
    assert list(make.FIGURES) == figure_names()
    assert set(make._BUILDERS) == set(figure_keys())


def test_every_figure_has_one_caption():
    assert set(captions.PAPER_TEXT) == set(captions._RUN) == set(figure_keys("all", "poly"))
    assert set(captions.study_captions(pd.DataFrame(columns=plan.OPTIMUM_COLUMNS))) == set(figure_names("study"))
    window = pd.DataFrame(columns=["seed", "array", "beam", "errors", "cut", "diffuse", "f_clean_1", "f_clean_lowk_1"])
    assert set(captions.diffuse_captions(window, seed=1)) == set(figure_names("diffuse"))
    assert {f.captions for f in FIGURES} == {"captions", "diffuse_captions", "study_captions"}


def test_figures_that_read_scenarios_have_them():
    scenarios = figure_scenarios(CONFIG)
    for f in FIGURES:
        if f.reads_scenarios:
            assert scenarios.get(f.key), f.key
        else:
            assert f.key not in scenarios, f.key
    assert set(scenarios) - set(figure_keys()) == {"claims"}  # the claim on gain structure, not a figure


def test_poly_and_diffuse_figures_stay_out_of_window_csv():
    from nonred.config import DIFFUSE_FIGURES, EXTRA_FIGURES, paper_scenarios

    assert DIFFUSE_FIGURES == ("fig06d", "fig11d") and EXTRA_FIGURES == ("fig02p", "fig07p")
    config = deep_merge(CONFIG, {"seeds": [1], "figure_seed": 1})
    found = set(paper_scenarios(config))
    assert all(sc.diffuse == "none" for sc in found)
    assert not {sc for sc in figure_scenarios(config)["fig02p"]} & found

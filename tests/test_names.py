"""Tests of nonred.names: the grammars of scenario names, by example and by property (hypothesis)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from nonred import names
from nonred.axes import FIELD_PATTERN, STAGES, stage_axes
from nonred.names import (
    AXES_PATTERN,
    WEIGHTING_PATTERN,
    ConfigError,
    as_cutoff,
    format_axes,
    format_cut,
    format_field,
    format_weighting,
    parse_axes,
    parse_field,
    parse_weighting,
    weighting_label,
    weighting_order,
)

ROOT = Path(__file__).resolve().parents[1]
#: The axes of each stage's names (from the registry nonred.axes.AXES).
AXIS_TUPLES = {stage: stage_axes(stage) for stage in STAGES}
#: Defaults that no axis carries itself (the field comes from the config).
AXIS_DEFAULTS = {"field": "lst10h"}

# the values a name can spell: up to six digits before and after the point
positive = st.builds(lambda n, k: n / 10**k, st.integers(1, 10**6 - 1), st.integers(0, 6))
kinds = st.sampled_from(["binary", "gaussian"])
# strings made of the characters a weighting name can hold, plus a few that it cannot
near_names = st.text(alphabet="cutgasno0123456789.-e", max_size=12)


# ------------------------------------------------------------------ weighting


@pytest.mark.parametrize(
    ("name", "kind", "scale"),
    [("nocut", "uniform", None), ("cut3", "binary", 3.0), ("cut2.31", "binary", 2.31), ("gauss0.5", "gaussian", 0.5)],
)
def test_parse_weighting_examples(name, kind, scale):
    w = parse_weighting(name)
    assert (w.kind, w.scale) == (kind, scale)
    kind_, scale_ = w  # unpacks as a pair
    assert w.name == name and format_weighting(kind_, scale_) == name


@pytest.mark.parametrize(
    "bad", ["cut", "cut0", "cut3.0", "cut03", "cut.5", "cut1e1", "gauss", "nocut3", "Cut3", "cut-1"]
)
def test_parse_weighting_rejects(bad):
    with pytest.raises(ConfigError, match="weighting"):
        parse_weighting(bad)


@given(kinds, positive)
def test_weighting_value_name_value(kind, scale):
    name = format_weighting(kind, scale)
    assert re.fullmatch(WEIGHTING_PATTERN, name)
    assert parse_weighting(name) == (kind, scale)


@given(st.from_regex(rf"\A{WEIGHTING_PATTERN}\Z"))
def test_weighting_name_value_name(name):
    assert parse_weighting(name).name == name


@given(st.one_of(near_names, st.from_regex(rf"\A{WEIGHTING_PATTERN}\Z")))
def test_wildcard_regex_and_parser_agree(text):
    accepted = re.fullmatch(WEIGHTING_PATTERN, text) is not None
    try:
        parse_weighting(text)
        parsed = True
    except ConfigError:
        parsed = False
    assert accepted == parsed


def test_schema_spells_the_weighting_as_the_grammar():
    schema = (ROOT / "config" / "schema.yaml").read_text()
    patterns = set(re.findall(r'pattern: "(\^\(\?:nocut[^"]*)"', schema))
    assert patterns, "no weighting pattern found in schema.yaml"
    for pattern in patterns:
        regex = yaml.safe_load(f'p: "{pattern}"')["p"]
        for name in ("nocut", "cut3", "gauss1.5", "cut2.31"):
            assert re.fullmatch(regex, name)
        for bad in ("cut3.0", "cut03", "gauss"):
            assert re.fullmatch(regex, bad) is None
        assert regex == rf"^{WEIGHTING_PATTERN}$"


def test_values_a_name_cannot_spell():
    for bad in (1e-7, 1234567.0, 0.1234567, 0.0, -1.0, math.nan):
        with pytest.raises(ConfigError):
            format_weighting("binary", bad)


def test_format_cut_and_as_cutoff():
    assert [format_cut(c) for c in (None, 3, 3.0, 2.5, 12)] == ["nocut", "cut3", "cut3", "cut2.5", "cut12"]
    assert [as_cutoff(c) for c in (None, "none", "nocut", "cut6", "6", 2.5)] == [None, None, None, 6.0, 6.0, 2.5]
    for bad in (0, -1, math.inf, "seven", "gauss3"):
        with pytest.raises(ConfigError):
            as_cutoff(bad)


def test_one_order_and_one_label():
    order = sorted(["nocut", "gauss3", "cut6", "cut3", "gauss2", "cut2.31"], key=weighting_order)
    assert order == ["gauss2", "cut2.31", "cut3", "gauss3", "cut6", "nocut"]
    assert [weighting_label(w) for w in ("cut6", "gauss2", "nocut")] == ["6x cutoff", "Gaussian, width 2", "no cutoff"]
    assert [weighting_label(w, style="scale") for w in ("cut6", 2.5, None, math.inf)] == ["6", "2.5", "none", "none"]


# ------------------------------------------------------------------ errors and fields


def _beam_of(name):
    """The beam a built-in errors name applies to: poly if it names a poly type, else airy."""
    return "poly" if name.partition("-")[0] in names.POLY_ERROR_TYPES else "airy"


@given(st.from_regex(rf"\A{names.ERRORS_PATTERN}\Z"))
def test_every_errors_name_the_wildcard_accepts_parses(name):
    beam = _beam_of(name)
    sigmas = names.parse_errors(name, beam=beam)
    assert set(sigmas) - {names.OUTLIER_KEY} == set(names.beam_error_types(beam))
    if beam == "airy":
        assert set(sigmas) == set(names.ERROR_TYPES)
        assert sigmas == names.parse_errors(name)  # the paper's call, without a beam, is unchanged


@given(st.text(alphabet="abcdefghilmnoprstuwxz0123456789.-", max_size=20))
def test_errors_wildcard_and_parser_agree(text):
    accepted = re.fullmatch(names.ERRORS_PATTERN, text) is not None
    try:
        names.parse_errors(text, beam=_beam_of(text))
        parsed = True
    except ValueError:
        parsed = False
    assert accepted == parsed


@given(
    st.sampled_from(names.ALL_ERROR_TYPES),
    st.sampled_from(("airy", "gaussian", "poly")),
    st.sampled_from(("low", "fiducial", "high", "fiducialx2", "fiducialx0.5")),
)
def test_an_error_type_of_another_beam_stops_naming_it(typ, beam, level):
    name = f"{typ}-{level}"
    if typ in names.beam_error_types(beam):
        sigmas = names.parse_errors(name, beam=beam)
        assert [t for t, v in sigmas.items() if v != 0.0] == [typ]
    else:
        with pytest.raises(ConfigError, match=rf"{typ}.*does not apply to beam '{beam}'|{typ}.*do not apply"):
            names.parse_errors(name, beam=beam)


def test_poly_fiducial_is_positions_and_the_four_perturbations():
    sig = names.parse_errors("fiducial", beam="poly")
    assert sig == {
        "position": 0.02,
        "mainlobe": 0.02,
        "stretch": 0.02,
        "rotation": 10.0,
        "sidelobe": 0.1,
        names.OUTLIER_KEY: 0.0,
    }
    assert names.parse_errors("rotation-high", beam="poly")["rotation"] == "uniform"
    assert names.parse_errors("fiducialx2", beam="poly")["stretch"] == pytest.approx(0.04, abs=0)
    with pytest.raises(ValueError, match="cannot be scaled"):
        names.parse_errors(
            "rotation-fiducialx2",
            beam="poly",
            poly_levels={
                **names.DEFAULT_POLY_LEVELS,
                "rotation": {"low": 5.0, "fiducial": "uniform", "high": "uniform"},
            },
        )


def test_default_poly_levels_are_the_librarys():
    from nonred.instrument.polybeam import PERTURBATION_LEVELS

    assert names.DEFAULT_POLY_LEVELS == PERTURBATION_LEVELS


def test_error_sets_with_poly_types_and_the_outlier():
    sets = {"polyout": {"position": 0.02, "stretch": 0.02, "outlier": True}, "tight": {"position": 0.01}}
    sig = names.parse_errors("polyout", beam="poly", sets=sets)
    assert sig["outlier"] == 1.0 and sig["stretch"] == 0.02 and sig["mainlobe"] == 0.0
    assert names.parse_errors("tight", beam="poly", sets=sets)["position"] == 0.01
    assert names.parse_errors("tight", sets=sets) == {"position": 0.01, "beamsize": 0.0, "pointing": 0.0}
    with pytest.raises(ConfigError, match="stretch, outlier, which do not apply to beam 'airy'"):
        names.parse_errors("polyout", beam="airy", sets=sets)
    with pytest.raises(ConfigError, match="beamsize"):
        names.parse_errors("x", beam="poly", sets={"x": {"beamsize": 0.1}})
    with pytest.raises(ValueError, match="outlier in error set 'bad' must be 0 or 1"):
        names.check_error_sets({"bad": {"outlier": 2}})
    with pytest.raises(ValueError, match="clashes"):
        names.check_error_sets({"mainlobe": {"position": 0.1}})


@given(st.from_regex(rf"\A{FIELD_PATTERN}\Z").filter(lambda f: float(f[3:-1]) < 24))
def test_field_name_value_name(field):
    assert format_field(parse_field(field)) == field


# ------------------------------------------------------------------ axes


def _axis_values(axes):
    def value(axis):
        if axis.key == "field":
            return st.sampled_from(["lst10h", "lst4h", "lst0.5h", "lst16h"])
        return st.from_regex(rf"\A{axis.pattern}\Z").filter(lambda v: len(v) < 10)

    def one_of_field_and_track(values):  # a scenario is a snapshot at a field or a track, never both
        if "track" in values and values.get("field", "lst10h") != "lst10h":
            return {**values, "track": "none"}
        return values

    return st.fixed_dictionaries({a.key: value(a) for a in axes}).map(one_of_field_and_track)


@pytest.mark.parametrize("which", sorted(AXIS_TUPLES))
def test_axes_round_trip(which):
    axes = AXIS_TUPLES[which]

    @given(_axis_values(axes))
    def check(values):
        text = format_axes(values, axes=axes, defaults=AXIS_DEFAULTS)
        assert re.fullmatch(names.axes_pattern(axes), text)
        assert parse_axes(text, axes=axes, defaults=AXIS_DEFAULTS) == values

    check()


def test_axes_examples():
    assert format_axes({"noise": "none", "field": "lst10h", "gains": "smooth"}, defaults=AXIS_DEFAULTS) == ""
    text = format_axes({"noise": "season", "field": "lst4h", "gains": "ripple3"}, defaults=AXIS_DEFAULTS)
    assert text == "_noise-season_lst4h_gains-ripple3"
    assert re.fullmatch(AXES_PATTERN, text)
    with pytest.raises(ConfigError, match="do not read"):
        parse_axes("_gains-ripple3_noise-season", defaults=AXIS_DEFAULTS)  # out of order
    with pytest.raises(ConfigError, match="unknown axes"):
        format_axes({"beam": "airy"}, defaults=AXIS_DEFAULTS)


def test_track_axis_replaces_the_field():
    text = format_axes({"noise": "season", "track": "lst9to11", "gains": "cable"}, defaults=AXIS_DEFAULTS)
    assert text == "_noise-season_track-lst9to11_gains-cable"
    assert re.fullmatch(names.TRACK_AXES_PATTERN, text) and not re.fullmatch(names.SNAPSHOT_AXES_PATTERN, text)
    assert re.fullmatch(names.SNAPSHOT_AXES_PATTERN, "_noise-season_lst4h") and not re.fullmatch(
        names.TRACK_AXES_PATTERN, "_noise-season_lst4h"
    )
    assert parse_axes(text, defaults=AXIS_DEFAULTS)["track"] == "lst9to11"
    assert parse_axes("", defaults=AXIS_DEFAULTS)["track"] == "none"
    with pytest.raises(ConfigError, match="never both"):
        format_axes({"field": "lst4h", "track": "lst9to11"}, defaults=AXIS_DEFAULTS)
    with pytest.raises(ConfigError, match="never both"):
        parse_axes("_lst4h_track-lst9to11", defaults=AXIS_DEFAULTS)


@given(st.from_regex(rf"\A{names.TOKEN_PATTERN}\Z").filter(lambda v: len(v) < 12 and v != "none"))
def test_track_name_round_trip(name):
    text = format_axes({"track": name}, defaults=AXIS_DEFAULTS)
    assert text == f"_track-{name}" and re.fullmatch(names.TRACK_AXES_PATTERN, text)
    assert parse_axes(text, defaults=AXIS_DEFAULTS) == {
        "noise": "none", "field": "lst10h", "track": name, "gains": "smooth", "diffuse": "none"
    }  # fmt: skip

"""Configuration checks, wildcards and scenarios."""

import copy
from pathlib import Path

import pytest
import yaml

from nonred.config import (
    Scenario,
    check_config,
    check_cutoffs,
    check_errors_name,
    deep_merge,
    figure_scenarios,
    frequencies,
    paper_scenarios,
)
from nonred.names import ConfigError, format_cut, parse_cut

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def config():
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def test_paper_config_is_consistent(config):
    check_config(config)
    minima = check_cutoffs(config)
    assert set(minima) == {"hera", "half", "double"}
    assert minima["hera"] == pytest.approx(2.3094, abs=1e-4)


def test_schema_validates_paper_and_ci_configs(config):
    jsonschema = pytest.importorskip("jsonschema")
    schema = yaml.safe_load((ROOT / "config" / "schema.yaml").read_text())
    jsonschema.validate(config, schema)
    ci = deep_merge(config, yaml.safe_load((ROOT / "config" / "ci.yaml").read_text()))
    jsonschema.validate(ci, schema)
    bad = copy.deepcopy(config)
    bad["calibration"]["cutof"] = [3]
    with pytest.raises(jsonschema.ValidationError, match="cutof"):
        jsonschema.validate(bad, schema)


def test_frequencies(config):
    f = frequencies(config)
    assert f.size == 100 and f[0] == 140e6 and f[-1] == 160e6


@pytest.mark.parametrize("value,name", [(None, "nocut"), (3, "cut3"), (6.0, "cut6"), (2.5, "cut2.5")])
def test_cut_names_round_trip(value, name):
    assert format_cut(value) == name
    assert parse_cut(name) == value


@pytest.mark.parametrize("bad", ["cut", "cutx", "cut-1", "none", "cut0"])
def test_bad_cut_names(bad):
    with pytest.raises(ConfigError):
        parse_cut(bad)


def test_errors_names():
    for ok in ("none", "fiducial", "position-low", "pointing-high", "beamsize-fiducial"):
        assert check_errors_name(ok) == ok
    with pytest.raises(ConfigError, match="positon-low"):
        check_errors_name("positon-low")


def test_cutoff_below_minimum_stops(config):
    config["calibration"]["cutoffs"] = [2, 3]
    with pytest.raises(ConfigError, match=r"calibration.cutoffs: cutoff 2 is below .* 2.3094 x sep = 33.717 m"):
        check_cutoffs(config)


def test_inconsistent_values_named(config):
    config["figure_seed"] = 99
    with pytest.raises(ConfigError, match="figure_seed"):
        check_config(config)
    config["figure_seed"] = 1
    config["frequency"]["stop"] = 100e6
    with pytest.raises(ConfigError, match="frequency.stop"):
        check_config(config)


def test_sweep_with_unknown_array(config):
    config["sweeps"] = [{"arrays": ["triple"], "beams": ["airy"], "errors": ["fiducial"], "cuts": ["cut4"]}]
    with pytest.raises(ConfigError, match="triple"):
        check_config(config)


def test_scenarios(config):
    figs = figure_scenarios(config)
    assert Scenario("hera", "airy", "fiducial", 1, "cut6") in figs["fig12"]
    assert [sc.cut for sc in figs["fig11"]] == ["cut3", "cut6", "cut9", "cut12", "cut15", "nocut"]
    allsc = paper_scenarios(config)
    assert len(allsc) == len(set(allsc))
    # 9 error grid + none x3 beams (Fig. 4: gaussian, airy, poly) + half/double + 5 cuts + fiducial nocut
    # + the ripple claim's scenario
    assert len(allsc) == 9 + 3 + 2 + 5 + 1 + 1
    ripple = [sc for sc in allsc if sc.gains != "smooth"]
    assert [sc.stem for sc in ripple] == ["hera_airy_none_s1_gains-ripple3_nocut"]
    config["seeds"] = [1, 2]
    config["sweeps"] = [{"arrays": ["hera"], "beams": ["airy"], "errors": ["fiducial"], "cuts": ["cut4", "cut5"]}]
    assert len(paper_scenarios(config)) == 2 * 21 + 4
    assert Scenario("hera", "airy", "fiducial", 2, "cut4").stem == "hera_airy_fiducial_s2_cut4"

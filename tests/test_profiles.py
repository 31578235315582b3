"""Cluster and local profiles, the lock file, the conda environment and version provenance."""

from __future__ import annotations

import importlib.metadata
import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml
from conftest import ROOT
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from nonred import __version__
from nonred.io import KEY_PACKAGES, provenance_path, read_dataset, write_csv, write_dataset

PROFILES = ROOT / "workflow" / "profiles"
LOCK = ROOT / "requirements.lock"
#: Targets dry-run with each profile (add "study" once it exists).
TARGETS = ["all", "export", "study"]
LOCK_EXTRAS = ("test", "uvdata", "slurm")


# ---------------------------------------------------------------- profiles


@pytest.fixture(scope="module")
def workdir(workflow_copy) -> Path:
    """A copy of the workflow, so that the dry runs see no results and take no lock in the repository."""
    return workflow_copy("profiles")


def _dry_run(workdir: Path, profile: str, target: str) -> str:
    cmd = [sys.executable, "-m", "snakemake", "--profile", f"workflow/profiles/{profile}", "-n", target]
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{out[-6000:]}"
    return out


@pytest.mark.integration
@pytest.mark.parametrize("target", TARGETS)
def test_slurm_profile_dry_run(workdir, target):
    out = _dry_run(workdir, "slurm", target)
    assert "Using profile workflow/profiles/slurm" in out
    assert "Job stats" in out
    assert "Group job setup" in out  # small jobs are batched into group jobs


@pytest.mark.integration
@pytest.mark.parametrize("target", TARGETS)
def test_default_profile_dry_run(workdir, target):
    out = _dry_run(workdir, "default", target)
    assert "Job stats" in out
    assert "Group job" not in out  # groups are a cluster matter


def _rules(workdir: Path) -> set[str]:
    proc = subprocess.run(
        [sys.executable, "-m", "snakemake", "--list-rules"],
        cwd=workdir,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    return {line.strip() for line in proc.stdout.splitlines() if re.fullmatch(r"\s*[A-Za-z_][A-Za-z0-9_]*\s*", line)}


@pytest.mark.integration
def test_slurm_profile_names_only_existing_rules(workdir):
    prof = yaml.safe_load((PROFILES / "slurm" / "config.yaml").read_text())
    named = set(prof["set-resources"]) | set(prof["set-threads"]) | {g.split("=")[0] for g in prof["groups"]}
    rules = _rules(workdir)
    assert {"calibrate", "simulate", "export_vis", "export_cal"} <= rules
    assert named <= rules, f"profile names unknown rules: {sorted(named - rules)}"
    groups = {g.split("=")[1] for g in prof["groups"]}
    assert groups == {c.split("=")[0] for c in prof["group-components"]}
    # Every per-rule memory request fits a group job's memory limit, and runtimes are minutes (a rule
    # without one in the profile keeps its own: study_rows's depends on the track's snapshots).
    limit = int(prof["resources"][0].split("=")[1])
    for rule, res in prof["set-resources"].items():
        assert 0 < res["mem_mb"] <= limit, rule
        assert 1 <= res.get("runtime", 1) <= 24 * 60, rule
    assert "runtime" not in prof["set-resources"]["study_rows"]
    assert prof["executor"] == "slurm"


# ---------------------------------------------------------------- lock file


def _lock() -> dict[str, str]:
    pins = {}
    for line in LOCK.read_text().splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        match = re.fullmatch(r"([A-Za-z0-9][A-Za-z0-9._-]*)==([A-Za-z0-9.+!_-]+)", line)
        assert match, f"requirements.lock: not an exact pin: {line!r}"
        name = canonicalize_name(match.group(1))
        assert name not in pins, f"requirements.lock pins {name} twice"
        pins[name] = match.group(2)
    return pins


def _project_requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = [Requirement(r) for r in project["dependencies"]]
    for extra in LOCK_EXTRAS:
        reqs += [Requirement(r) for r in project["optional-dependencies"][extra]]
    return reqs


def test_lock_is_generated_with_the_documented_command():
    header = LOCK.read_text().splitlines()[:3]
    assert any(
        "uv pip compile pyproject.toml --extra test --extra uvdata --extra slurm "
        "--python-version 3.11 --python-platform x86_64-unknown-linux-gnu -o requirements.lock" in h
        for h in header
    )
    makefile = (ROOT / "Makefile").read_text()
    assert "-r requirements.lock" in makefile and "--no-deps -e ." in makefile


def test_lock_pins_every_requirement_within_its_range():
    pins = _lock()
    for req in _project_requirements():
        name = canonicalize_name(req.name)
        assert name in pins, f"{req} is not in requirements.lock"
        assert req.specifier.contains(pins[name], prereleases=True), f"{name}=={pins[name]} violates {req}"
    assert "nonred" not in pins


def _installed_mode() -> str:
    marker = Path(sys.prefix) / ".installed"
    text = marker.read_text().strip() if marker.exists() else ""
    return text or "unknown"


def test_environment_matches_lock():
    """After `make install` every locked package has exactly its locked version.

    After `make install-unpinned` (marker "unpinned") or in an environment
    not made by `make`, the weaker check: pyproject's ranges hold.
    """
    pins = _lock()
    if _installed_mode() == "pinned":
        wrong = {}
        for name, version in pins.items():
            try:
                have = importlib.metadata.version(name)
            except importlib.metadata.PackageNotFoundError:
                have = "missing"
            if have != version:
                wrong[name] = (have, version)
        assert not wrong, f"installed != locked (installed, locked): {wrong}"
    else:
        for req in _project_requirements():
            have = importlib.metadata.version(req.name)
            assert req.specifier.contains(have, prereleases=True), f"{req.name} {have} violates {req}"


def test_conda_environment_uses_the_lock():
    env_file = ROOT / "workflow" / "envs" / "nonred.yaml"
    env = yaml.safe_load(env_file.read_text())
    deps = env["dependencies"]
    assert "python=3.11" in deps
    pip = next(d["pip"] for d in deps if isinstance(d, dict) and "pip" in d)
    assert "-r ../../requirements.lock" in pip and "-e ../.." in pip
    assert (env_file.parent / "../../requirements.lock").resolve() == LOCK.resolve()
    # Nothing is pinned twice: conda installs only Python and pip itself.
    assert all(isinstance(d, dict) or d.split("=")[0] in ("python", "pip") for d in deps)


# ---------------------------------------------------------------- versions in outputs


def test_outputs_record_package_versions(tmp_path):
    ds = xr.Dataset({"x": ("i", np.arange(3.0), {"units": "1"})})
    write_dataset(ds, tmp_path / "x.nc", config_hash="abc")
    attrs = read_dataset(tmp_path / "x.nc").attrs
    assert attrs["nonred_version"] == __version__
    for name in KEY_PACKAGES:
        assert attrs[f"{name}_version"] == importlib.metadata.version(name)
    assert attrs["numpy_version"] == np.__version__ and attrs["xarray_version"] == xr.__version__

    write_csv(pd.DataFrame({"a": [1]}), tmp_path / "t.csv", config_hash="abc")
    assert (tmp_path / "t.csv").read_text() == "a\n1\n"  # the table itself is untouched
    meta = json.loads(provenance_path(tmp_path / "t.csv").read_text())
    assert meta["config_sha256"] == "abc" and meta["nonred_version"] == __version__
    assert {f"{n}_version" for n in KEY_PACKAGES} <= set(meta)
    assert meta["snakemake_version"] == importlib.metadata.version("snakemake")

"""Shared fixtures and the test layout of the suite.

Two kinds of test live in ``tests/``:

- unit tests (most files): one function or module at a time, on small
  arrays; ``pytest -m "not integration"`` runs only these (the editing loop);
- integration tests, marked ``@pytest.mark.integration`` (a whole file with
  ``pytestmark``): they run reduced Snakemake DAGs in a temporary copy of
  the repository and take minutes (``tests/test_workflow.py``, the
  ``claims`` rule in ``tests/test_claims.py``, the profiles' runs in
  ``tests/test_profiles.py``). ``pytest`` (``make test``) runs everything.

The layouts below are built once per session and shared by every file
that asks for them; treat them as read-only.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from nonred.instrument.layout import Layout, build_layout

#: The repository's root directory.
ROOT = Path(__file__).resolve().parents[1]
#: HERA's antenna separation, m.
SEP = 14.6
#: What a Snakemake run needs of the repository (copied by :func:`copy_workflow`).
WORKFLOW_ITEMS = ("Snakefile", "workflow", "config", "src", "resources")


def copy_workflow(dest: Path) -> Path:
    """Copy :data:`WORKFLOW_ITEMS` of the repository into ``dest`` (created) and return ``dest``.

    Caches (``__pycache__``) and install metadata (``*.egg-info``) are left out, so the copy sees no
    results, takes no lock in the repository and runs its rules from scratch.
    """
    dest.mkdir(parents=True, exist_ok=True)
    for item in WORKFLOW_ITEMS:
        src = ROOT / item
        if src.is_dir():
            shutil.copytree(src, dest / item, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        elif src.exists():
            shutil.copy2(src, dest / item)
    return dest


@pytest.fixture(scope="session")
def workflow_copy(tmp_path_factory) -> Callable[[str], Path]:
    """A factory of Snakemake work directories: ``workflow_copy("dag")`` is a fresh copy of the workflow.

    Each call copies the repository's Snakefile, ``workflow/``, ``config/``, ``src/`` and ``resources/``
    (:func:`copy_workflow`) into a new temporary directory whose name starts with the given name; the
    integration tests run Snakemake there.
    """

    def make(name: str) -> Path:
        return copy_workflow(tmp_path_factory.mktemp(name))

    return make


def ci_snakemake(workdir: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    """Run Snakemake with the reduced CI overlay (``-c2 --configfile config/ci.yaml``) in ``workdir``."""
    cmd = [sys.executable, "-m", "snakemake", "-c2", "--configfile", "config/ci.yaml", *args]
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=1500)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-8000:]}")
    return proc


@pytest.fixture(scope="session")
def reduced_run(workflow_copy) -> Path:
    """The reduced DAG (config/ci.yaml) and its study, built once for every integration test that reads them."""
    work = workflow_copy("dag")
    ci_snakemake(work)
    ci_snakemake(work, "--", "study")
    return work


@pytest.fixture(scope="session")
def small_layout() -> Layout:
    """The small split hexagon used across the suite: hex number 4, 14.6 m (calibratable, seconds to solve)."""
    return build_layout(4, SEP)


@pytest.fixture(scope="session")
def hex3_layout() -> Layout:
    """An unsplit hexagon of 19 antennas (hex number 3), 14.6 m."""
    return build_layout(3, SEP, split=False)


@pytest.fixture(scope="session")
def hera_layout() -> Layout:
    """The 320-antenna HERA core of the paper (hex number 11, split), 14.6 m: 51,040 baselines in 1,501 groups."""
    return build_layout(11, SEP)


@pytest.fixture(scope="session")
def paper_config() -> dict:
    """``config/config.yaml`` as read (the paper's run); copy it before changing it."""
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())

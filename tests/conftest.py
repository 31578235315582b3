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

from pathlib import Path

import pytest
import yaml

from nonred.instrument.layout import Layout, build_layout

#: The repository's root directory.
ROOT = Path(__file__).resolve().parents[1]
#: HERA's antenna separation, m.
SEP = 14.6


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

"""Named runs: `--config run=NAME` writes everything under results/runs/NAME/ (dry runs of the reduced DAG)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import ROOT

pytestmark = pytest.mark.integration


def _outputs(*args: str) -> list[str]:
    cmd = [sys.executable, "-m", "snakemake", "--summary", "--configfile", "config/ci.yaml", *args]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    lines = [line.split("\t")[0] for line in proc.stdout.splitlines()[1:] if line.strip()]
    assert lines, proc.stdout[-2000:]
    return lines


def test_named_run_writes_only_under_its_folder():
    outputs = _outputs("--config", "run=trial", "--", "all", "study", "paper")
    outside = [p for p in outputs if not p.startswith("results/runs/trial/")]
    assert not outside, outside[:5]
    assert "results/runs/trial/claims.csv" in outputs
    assert "results/runs/trial/paper/ms.pdf" in outputs


def test_default_run_stays_in_results():
    outputs = _outputs("--", "all", "study")
    assert all(p.startswith("results/") and not p.startswith("results/runs/") for p in outputs)
    assert "results/metrics/window.csv" in outputs


def test_bad_run_name_is_refused():
    cmd = [sys.executable, "-m", "snakemake", "-n", "--configfile", "config/ci.yaml", "--config", "run=../escape"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode != 0
    assert "run" in (proc.stdout + proc.stderr)

"""Integration: a job's params are the definitions its own wildcards name, so an unused definition reruns nothing.

The reduced run (config/ci.yaml, built once by conftest.reduced_run) holds a smoothed and filtered power spectrum,
two snapshot study rows (Airy and poly beams) and one track's rows; an overlay adds definitions
that none of these jobs uses (an error set, a poly level none of them draws, a smoother, a filter, a noise level, a
gain structure, a track and a diffuse sky) and ``snakemake -n`` must schedule no job. With the whole config
sections as params (before nonred.settings), every simulating and study job was scheduled again.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]
TARGETS = (
    "results/pspec/hera_airy_fiducial_s1_cut3_smooth-dpss30_filt-dayenu.nc",
    "results/study/rows/hera_airy_fiducial_s1.csv",
    "results/study/rows/hera_poly_fiducial_s1.csv",
    "results/study/rows/hera_airy_fiducial_s1_noise-season_track-ci3.csv",
)
#: Definitions no job of TARGETS uses (the poly rows draw the fiducial levels, not the low ones).
UNUSED = {
    "error_sets": {"unusedset": {"position": 0.01, "beamsize": 0.05, "pointing": 0.1}},
    "poly_errors": {"mainlobe": {"low": 0.005}, "sidelobe": {"low": 0.03}},
    "smoothing": {"unusedsm": {"freq_scale_mhz": 20.0, "eigenval_cutoff": 1.0e-9}},
    "filters": {"unusedfl": {"horizon": 1.0, "standoff_ns": 30.0, "tol": 1.0e-9}},
    "noise": {"levels": {"unusedno": 5000.0}},
    "gain_structures": {"unusedgs": {"ripple": 2.0e-3, "tracked": False}},
    "tracks": {"unusedtr": {"start_h": 3.0, "stop_h": 4.0, "step_min": 30.0}},
    "diffuse": {"unuseddf": {"model": "synchrotron", "nside": 4, "seed": 7}},
}


def _snakemake(work: Path, *args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "snakemake", "-c2", "--configfile", "config/ci.yaml", *args]
    proc = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=1200)
    if proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}")
    return proc


def _scheduled(proc: subprocess.CompletedProcess) -> str:
    """The jobs a dry run would run ('' if none), from its job-stats table."""
    text = proc.stdout + proc.stderr
    if "Nothing to be done" in text:
        return ""
    start = text.find("Job stats")
    if start < 0:
        return text[-3000:]
    stop = text.find("total", start)
    return text[start : stop + 40]


@pytest.fixture(scope="module")
def built(reduced_run):
    """The reduced DAG and study (conftest.reduced_run, shared with test_workflow), which build TARGETS."""
    work = reduced_run
    missing = [t for t in TARGETS if not (work / t).exists()]
    assert not missing, f"the reduced run does not build {missing}"
    again = _scheduled(_snakemake(work, "-n", "--", *TARGETS))
    assert again == "", "a second dry run of the same config schedules jobs:\n" + again
    return work


def test_unused_definitions_rerun_nothing(built):
    overlay = built / "config" / "unused.yaml"
    overlay.write_text(yaml.safe_dump(UNUSED))
    proc = _snakemake(built, "-n", "--configfile", "config/ci.yaml", str(overlay.relative_to(built)), "--", *TARGETS)
    assert _scheduled(proc) == "", "unused definitions reran jobs:\n" + _scheduled(proc)


def test_a_used_definition_reruns_its_jobs(built):
    """The converse: changing the smoother the pspec file names schedules its smooth and pspec jobs again."""
    overlay = built / "config" / "used.yaml"
    overlay.write_text(yaml.safe_dump({"smoothing": {"dpss30": {"eigenval_cutoff": 1.0e-10}}}))
    proc = _snakemake(built, "-n", "--configfile", "config/ci.yaml", str(overlay.relative_to(built)), "--", TARGETS[0])
    jobs = _scheduled(proc)
    assert "smooth" in jobs and "pspec" in jobs and "simulate" not in jobs, jobs

"""Benchmark of the workflow: the ``calibrate`` rule alone and the paper DAG from scratch.

Run with ``.venv/bin/python benchmarks/bench_workflow.py [--dag]``. It clones
the committed workflow and configuration of this repository (``git clone``)
into a temporary directory (the ``nonred`` package the rules import is the
one installed in the environment, with ``make install`` this working tree)
and there

1. builds the inputs of ``results/cal/hera_airy_fiducial_s1_{nocut,cut6}.nc``
   (layout, sky, the fiducial simulation), then runs the ``calibrate`` rule
   alone (``snakemake -c1 --forcerun``) ``--repeat`` times for each and
   prints the wall times that Snakemake's rule benchmark files record
   (``results/benchmarks/cal/*.tsv``: the whole job, Python start-up,
   imports, reading, calibrating, writing); the targets of the calibration
   issue are 8 s (nocut) and 4 s (cut6);
2. with ``--dag``, times the whole paper DAG (``snakemake -c2``, the target
   of ``make all``) from scratch in a second clone and prints the wall time
   (target 2.5 min), the job count and the per-rule sums of the benchmark
   files.

The pipeline runs with the ``snakemake`` next to the running Python (the
project's ``.venv``). Prints the load average beside each figure: on a
busy machine the times are not the machine's.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))
TARGETS = {"nocut": 8.0, "cut6": 4.0}
STEM = "hera_airy_fiducial_s1"


def clone(dest: Path) -> Path:
    """A clean clone of the committed repository at ``dest``."""
    subprocess.run(["git", "clone", "--quiet", str(REPO), str(dest)], check=True)
    return dest


def snakemake(workdir: Path, *args: str) -> float:
    """Run Snakemake in ``workdir`` (targets first: ``-q`` takes optional values); return the wall time, s."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    subprocess.run([SNAKEMAKE, *args], cwd=workdir, check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def rule_seconds(tsv: Path, column: str = "s") -> float:
    """Wall time (column ``s``) or another column (``cpu_time``) of a Snakemake benchmark file."""
    with tsv.open() as f:
        value = next(csv.DictReader(f, delimiter="\t"))[column]
    return float(value) if value not in ("", "NA") else 0.0


def bench_calibrate(root: Path, repeat: int) -> None:
    work = clone(root / "calibrate")
    t = snakemake(work, "results/layout/hera.nc", f"results/vis/{STEM}.nc", "-c2", "-q")
    print(f"inputs built in {t:.0f} s (layout, sky, {STEM})")
    for cut, target in TARGETS.items():
        out = f"results/cal/{STEM}_{cut}.nc"
        times = []
        for _ in range(repeat):
            load = os.getloadavg()[0]
            snakemake(work, out, "-c1", "--force", "-q")
            times.append(rule_seconds(work / "results" / "benchmarks" / "cal" / f"{STEM}_{cut}.tsv"))
        best = min(times)
        print(
            f"calibrate {cut:>6s}: rule benchmark {best:5.2f} s best of {repeat} "
            f"({', '.join(f'{x:.2f}' for x in times)}; load {load:.1f}); "
            f"target < {target:g} s: {'met' if best < target else 'MISSED'}"
        )


def bench_dag(root: Path) -> None:
    work = clone(root / "dag")
    load = os.getloadavg()[0]
    wall = snakemake(work, "-c2", "-q")
    sums: dict[str, list[float]] = defaultdict(list)
    for tsv in (work / "results" / "benchmarks").rglob("*.tsv"):
        sums[tsv.parent.name if tsv.parent.name != "benchmarks" else tsv.stem].append(rule_seconds(tsv))
    jobs = sum(len(v) for v in sums.values())
    cpu = sum(rule_seconds(tsv, "cpu_time") for tsv in (work / "results" / "benchmarks").rglob("*.tsv"))
    print(f"  job wall sum {sum(sum(v) for v in sums.values()):.0f} s, job CPU sum {cpu:.0f} s")
    print(
        f"paper DAG from scratch (snakemake -c2): {wall / 60:.0f} min {wall % 60:02.0f} s wall, {jobs} jobs "
        f"(load at start {load:.1f}); target < 2.5 min: {'met' if wall < 150 else 'MISSED'}"
    )
    parts = sorted(((sum(v), k, len(v)) for k, v in sums.items()), reverse=True)
    print("  job seconds by kind: " + ", ".join(f"{k} {s:.0f} s ({n})" for s, k, n in parts))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each calibrate job")
    parser.add_argument("--dag", action="store_true", help="also time the paper DAG from scratch")
    parser.add_argument("--dag-only", action="store_true", help="time the paper DAG only (not the calibrate rule)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="nonred-bench-") as tmp:
        if not args.dag_only:
            bench_calibrate(Path(tmp), args.repeat)
        if args.dag or args.dag_only:
            bench_dag(Path(tmp))


if __name__ == "__main__":
    main()

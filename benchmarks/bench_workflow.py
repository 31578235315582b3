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
   (target 100 s), the job count and the per-rule sums of the benchmark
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

from _record import add_record_options, write_record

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


def bench_calibrate(root: Path, repeat: int) -> list[tuple[str, float, str]]:
    work = clone(root / "calibrate")
    t = snakemake(work, "results/layout/hera.nc", f"results/vis/{STEM}.nc", "-c2", "-q")
    print(f"inputs built in {t:.0f} s (layout, sky, {STEM})")
    figures = []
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
        figures.append((f"calibrate rule, {cut}, best of {repeat}", best, "s"))
    return figures


def bench_dag(root: Path) -> list[tuple[str, float, str]]:
    work = clone(root / "dag")
    load = os.getloadavg()[0]
    wall = snakemake(work, "-c2", "-q")
    sums: dict[str, list[float]] = defaultdict(list)
    for tsv in (work / "results" / "benchmarks").rglob("*.tsv"):
        sums[tsv.parent.name if tsv.parent.name != "benchmarks" else tsv.stem].append(rule_seconds(tsv))
    jobs = sum(len(v) for v in sums.values())
    cpu = sum(rule_seconds(tsv, "cpu_time") for tsv in (work / "results" / "benchmarks").rglob("*.tsv"))
    job_wall = sum(sum(v) for v in sums.values())
    minutes, seconds = divmod(round(wall), 60)
    print(
        f"paper DAG from scratch (snakemake -c2): {minutes} min {seconds:02d} s wall ({wall:.1f} s), {jobs} jobs "
        f"(load at start {load:.1f}, at the end {os.getloadavg()[0]:.1f}); target < 100 s: "
        f"{'met' if wall < 100 else 'MISSED'}"
    )
    print(f"  job wall sum {job_wall:.0f} s, job CPU sum {cpu:.0f} s")
    parts = sorted(((sum(v), k, len(v)) for k, v in sums.items()), reverse=True)
    print("  job seconds by kind: " + ", ".join(f"{k} {s:.0f} s ({n})" for s, k, n in parts))
    return [
        ("paper DAG from scratch, wall", wall, "s"),
        ("jobs", jobs, ""),
        ("job wall sum", job_wall, "s"),
        ("job CPU sum", cpu, "s"),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each calibrate job")
    parser.add_argument("--dag", action="store_true", help="also time the paper DAG from scratch")
    parser.add_argument("--dag-only", action="store_true", help="time the paper DAG only (not the calibrate rule)")
    add_record_options(parser)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="nonred-bench-") as tmp:
        if not args.dag_only:
            figures = bench_calibrate(Path(tmp), args.repeat)
            what = "the calibrate rule alone (Snakemake's rule benchmark file: start-up, reading, solving, writing)"
            write_record("bench_workflow_calibrate", what, figures, args)
        if args.dag or args.dag_only:
            figures = bench_dag(Path(tmp))
            write_record("bench_workflow_dag", "the paper DAG (make all) from scratch, snakemake -c2", figures, args)


if __name__ == "__main__":
    main()

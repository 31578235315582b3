"""The result file a benchmark script writes: ``benchmarks/results/<name>.json``.

Each ``bench_*.py`` prints its figures and, unless run with ``--no-record``,
writes them with the date, the machine (``nproc``, CPU model, load average at
the start and the end) and the command line into one small JSON file, which
is committed. ``python -m nonred.report.docs performance`` renders those
files into the table of ``docs/performance.md``, so the page states what the
scripts measured last and nothing typed by hand.

The file's keys: ``benchmark`` (the script's name), ``what`` (one line),
``command``, ``date`` (UTC, ``YYYY-MM-DD``), ``machine`` (``nproc``, ``cpu``,
``load_start``, ``load_end``), ``source`` (``measured``: written by the
script), and ``figures``: a list of ``{"name", "value", "unit"}``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import shlex
import sys
from pathlib import Path

#: Where the result files live.
RESULTS = Path(__file__).resolve().parent / "results"
_LOAD_START = os.getloadavg()[0]


def cpu_model() -> str:
    """The CPU model named by ``/proc/cpuinfo`` (``unknown`` where there is none)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def add_record_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--record DIR`` and ``--no-record`` to a benchmark's command line."""
    parser.add_argument(
        "--record", type=Path, default=RESULTS, help="directory of the result file (default: benchmarks/results)"
    )
    parser.add_argument("--no-record", action="store_true", help="print only; write no result file")


def command_line() -> str:
    """The command that ran this script, as it would be typed from the repository root."""
    env = " ".join(f"{k}={os.environ[k]}" for k in ("OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS") if k in os.environ)
    args = " ".join(shlex.quote(a) for a in sys.argv[1:])
    script = Path(sys.argv[0]).resolve()
    try:
        script = script.relative_to(Path(__file__).resolve().parents[1])
    except ValueError:
        pass
    return " ".join(part for part in (env, "PYTHONPATH=src .venv/bin/python", str(script), args) if part)


def write_record(name: str, what: str, figures: list[tuple[str, float, str]], args: argparse.Namespace) -> Path | None:
    """Write ``benchmarks/results/<name>.json`` (or into ``args.record``); None with ``--no-record``.

    Parameters
    ----------
    name : str
        The benchmark's name (the script's stem).
    what : str
        What it measures, one line.
    figures : list of (str, float, str)
        Each printed figure: its name, value and unit.
    args : argparse.Namespace
        The parsed command line (:func:`add_record_options`).
    """
    if args.no_record:
        return None
    record = {
        "benchmark": name,
        "what": what,
        "command": command_line(),
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d"),
        "machine": {
            "nproc": len(os.sched_getaffinity(0)),
            "cpu": cpu_model(),
            "load_start": round(_LOAD_START, 1),
            "load_end": round(os.getloadavg()[0], 1),
        },
        "source": "measured",
        "figures": [{"name": n, "value": round(float(v), 4), "unit": u} for n, v, u in figures],
    }
    args.record.mkdir(parents=True, exist_ok=True)
    path = args.record / f"{name}.json"
    path.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {path}")
    return path

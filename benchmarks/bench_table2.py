"""Time Table 2 of Orosz et al. (2019) for the HERA core.

Builds the 320-antenna layout, finds the minimum calibratable cutoff by the
rank test and computes all seven rows (counts and the thermal-noise gain
error). Target: under 20 s on a 2-core machine.

Run: ``PYTHONPATH=src .venv/bin/python benchmarks/bench_table2.py`` (writes
``benchmarks/results/bench_table2.json`` unless ``--no-record``).
"""

from __future__ import annotations

import argparse
import resource
import time

from _record import add_record_options, write_record

from nonred.instrument.layout import build_layout
from nonred.report.tables import cutoff_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs (best counts)")
    add_record_options(parser)
    args = parser.parse_args()
    repeats = args.repeat
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        layout = build_layout(11, 14.6)
        table = cutoff_table(layout, [3, 6, 9, 12, 15])
        times.append(time.perf_counter() - t0)
    print(table.to_string(index=False, float_format=lambda x: f"{x:.3f}"))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"Table 2 (layout + rank test + 7 rows): first {times[0]:.2f} s, best {min(times):.2f} s "
        f"of {repeats}; peak RSS {peak:.0f} MB"
    )
    write_record(
        "bench_table2",
        "Table 2 for the HERA core: the layout, the minimum cutoff's rank test and the seven rows",
        [("Table 2, best of runs", min(times), "s"), ("Table 2, first run", times[0], "s"), ("peak RSS", peak, "MB")],
        args,
    )


if __name__ == "__main__":
    main()

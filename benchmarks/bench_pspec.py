"""Benchmark of nonred.analyse.pspec.cylindrical_power on the HERA core.

Random complex visibilities of shape (100 channels, 51,040 baselines) with
the HERA core's baseline lengths; prints the wall time and the peak memory
(traced numpy/Python allocations during the call, and the process's peak
resident set size).

Run: ``PYTHONPATH=src .venv/bin/python benchmarks/bench_pspec.py`` (writes
``benchmarks/results/bench_pspec.json`` unless ``--no-record``).
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import numpy as np
from _record import add_record_options, write_record

from nonred.analyse.pspec import cylindrical_power
from nonred.instrument.layout import build_layout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_record_options(parser)
    args = parser.parse_args()
    layout = build_layout(11, 14.6)
    freqs = np.linspace(140e6, 160e6, 100)
    rng = np.random.default_rng(0)
    vis = rng.normal(size=(freqs.size, layout.n_bl)) + 1j * rng.normal(size=(freqs.size, layout.n_bl))
    lengths = layout.bl_length
    print(f"input {vis.shape} {vis.dtype}: {vis.nbytes / 1e6:.0f} MB")

    cylindrical_power(vis[:, :100], freqs, lengths[:100], omega_pp=0.02)  # warm-up
    tracemalloc.start()
    t0 = time.perf_counter()
    ds = cylindrical_power(vis, freqs, lengths, omega_pp=0.02)
    wall = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB -> MB on Linux
    print(f"kperp bins: {ds.sizes['kperp']}, kpar bins: {ds.sizes['kpar']}, n_bl total: {int(ds['n_bl'].sum())}")
    print(f"cylindrical_power wall time: {wall:.2f} s")
    print(f"peak traced allocation during the call: {peak / 1e6:.0f} MB (input not included)")
    print(f"peak resident set size of the process: {rss:.0f} MB (input included)")
    write_record(
        "bench_pspec",
        "cylindrical_power on the HERA core: 100 channels x 51,040 baselines of random visibilities",
        [("cylindrical_power", wall, "s"), ("peak traced allocation", peak / 1e6, "MB"), ("peak RSS", rss, "MB")],
        args,
    )


if __name__ == "__main__":
    main()

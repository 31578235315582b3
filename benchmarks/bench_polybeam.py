"""Time per-antenna poly beams (nonred.instrument.polybeam) against today's per-antenna Airy voltage beams.

Usage::

    OPENBLAS_NUM_THREADS=1 PYTHONPATH=src python benchmarks/bench_polybeam.py --repeat 3

For each number of sources it times, best of ``--repeat``, the voltage beams
of 320 antennas at 100 channels (100-200 MHz): Airy with per-antenna
apertures (``nonred.instrument.beams.voltage_beam``), nominal poly beams and poly beams
with every perturbation type on (fiducial levels, uniform rotation). Sources
are evaluated in blocks of ``--block`` sources, as the simulator calls the
beam, so that memory stays bounded.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _record import add_record_options, write_record

from nonred.instrument.beams import voltage_beam
from nonred.instrument.polybeam import PERTURBATION_LEVELS, PolyBeams, draw_poly_perturbations


def best_time(fn, repeat: int) -> float:
    """Smallest wall time of ``repeat`` calls, s."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def blocked(fn, l: np.ndarray, m: np.ndarray, block: int):
    """Call ``fn(l_block, m_block)`` over blocks of sources."""

    def run() -> None:
        for j in range(0, l.size, block):
            fn(l[j : j + block], m[j : j + block])

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-ant", type=int, default=320)
    parser.add_argument("--n-freq", type=int, default=100)
    parser.add_argument("--n-src", type=int, nargs="+", default=[66, 10_000])
    parser.add_argument("--block", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=3)
    add_record_options(parser)
    args = parser.parse_args()
    figures = []
    rng = np.random.default_rng(0)
    freqs = np.linspace(100e6, 200e6, args.n_freq)
    a = 6.0 * (1.0 + 0.02 * rng.standard_normal((2, args.n_ant)))
    nominal = PolyBeams.nominal(args.n_ant)
    levels = {k: v["fiducial"] for k, v in PERTURBATION_LEVELS.items()} | {"rotation": "uniform"}
    perturbed = draw_poly_perturbations(args.n_ant, outlier=0, rng=rng, **levels)
    for n_src in args.n_src:
        za = np.arccos(rng.uniform(0.0, 1.0, n_src))
        az = rng.uniform(0.0, 2.0 * np.pi, n_src)
        l, m = np.sin(za) * np.cos(az), np.sin(za) * np.sin(az)
        cases = {
            "airy": lambda lb, mb: voltage_beam("airy", lb, mb, freqs, a_x=a[0], a_y=a[1], l_pc=0.0, m_pc=0.0),
            "poly nominal": lambda lb, mb: nominal.voltage(lb, mb, freqs),
            "poly perturbed": lambda lb, mb: perturbed.voltage(lb, mb, freqs),
        }
        times = {k: best_time(blocked(fn, l, m, args.block), args.repeat) for k, fn in cases.items()}
        for k, t in times.items():
            print(
                f"{args.n_ant} ant x {args.n_freq} freq x {n_src} src, {k:>14}: {t:8.3f} s "
                f"({t / times['airy']:.2f} x airy)"
            )
            figures.append((f"{n_src} sources, {k}", t, "s"))
    write_record(
        "bench_polybeam",
        f"voltage beams of {args.n_ant} antennas x {args.n_freq} channels: per-antenna Airy against poly beams",
        figures,
        args,
    )


if __name__ == "__main__":
    main()

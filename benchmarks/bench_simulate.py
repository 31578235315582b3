"""Benchmark of one full HERA-core scenario and the figure-2 scatter numbers.

Run with ``.venv/bin/python benchmarks/bench_simulate.py``. It simulates the
320-antenna core, 100 channels over 140-160 MHz, the GLEAM sources above
15 Jy that are up at LST 10 h (from ``../shared/data/gleam_bright_126.csv``
if present, else a synthetic sky of 66 sources), an Airy beam and the
fiducial errors; prints the wall time (first run and best of 3) and the
peak memory; then prints, for each of the nine single-type scenarios, the
median over frequency of the figure-2 ratio for group 0 (14.6 m).
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

import numpy as np

from nonred.antennas import DEFAULT_LEVELS, ERROR_TYPES, LEVELS, draw_antennas, draw_gains, parse_errors
from nonred.layout import build_layout
from nonred.plots.visibility import redundancy_scatter
from nonred.simulate import simulate_scenario

GLEAM = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "gleam_bright_126.csv"
LST_DEG = 150.0
LAT_DEG = -30.722
REF_FREQ = 151e6


def gleam_sky(path: Path, freqs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Direction cosines and fluxes of the catalogue's sources above the horizon."""
    data = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    ra = np.radians(data["ra_deg"].astype(float))
    dec = np.radians(data["dec_deg"].astype(float))
    ha = np.radians(LST_DEG) - ra
    lat = np.radians(LAT_DEG)
    l = -np.cos(dec) * np.sin(ha)
    m = np.sin(dec) * np.cos(lat) - np.cos(dec) * np.cos(ha) * np.sin(lat)
    n = np.sin(dec) * np.sin(lat) + np.cos(dec) * np.cos(ha) * np.cos(lat)
    up = n > 0
    lmn = np.column_stack([l, m, n])[up]
    flux = data["flux_151mhz_jy"][up] * (freqs[:, None] / REF_FREQ) ** data["spectral_index"][up]
    return lmn, flux


def synthetic_sky(freqs: np.ndarray, n_src: int = 66, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Isotropic sources above the horizon with a power-law flux distribution."""
    rng = np.random.default_rng(seed)
    n = rng.uniform(0.0, 1.0, n_src) + 1e-3
    n = np.clip(n, 1e-3, 1.0)
    phi = rng.uniform(0.0, 2.0 * np.pi, n_src)
    s = np.sqrt(1.0 - n**2)
    lmn = np.column_stack([s * np.cos(phi), s * np.sin(phi), n])
    s151 = 15.0 * (1.0 - rng.uniform(0.0, 1.0, n_src)) ** (-1.0 / 1.5)
    alpha = rng.normal(-0.8, 0.2, n_src)
    return lmn, s151 * (freqs[:, None] / REF_FREQ) ** alpha


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--catalog", type=Path, default=GLEAM, help="GLEAM CSV (name, ra_deg, dec_deg, ...)")
    args = parser.parse_args()

    layout = build_layout(11, 14.6)
    freqs = np.linspace(140e6, 160e6, 100)
    if args.catalog.exists():
        lmn, flux = gleam_sky(args.catalog, freqs)
        origin = f"GLEAM ({args.catalog})"
    else:
        lmn, flux = synthetic_sky(freqs)
        origin = "synthetic"
    print(f"layout: {layout.n_ant} antennas, {layout.n_bl} baselines, {layout.n_group} groups")
    print(f"sky: {origin}, {lmn.shape[0]} sources above the horizon; {freqs.size} channels")

    gains = draw_gains(freqs, layout.n_ant, seed=args.seed)
    ants = draw_antennas(layout.n_ant, sigmas=parse_errors("fiducial", DEFAULT_LEVELS), seed=args.seed)
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        ds = simulate_scenario(layout, freqs=freqs, lmn=lmn, flux=flux, beam="airy", antennas=ants, gains=gains)
        times.append(time.perf_counter() - t0)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"simulate_scenario (airy, fiducial): first {times[0]:.3f} s, best of {args.repeat} {min(times):.3f} s")
    print(f"peak resident memory (ru_maxrss): {peak_mb:.0f} MB")
    print(f"output vis_true {ds['vis_true'].shape}, dataset {ds.nbytes / 1e6:.0f} MB")

    group = 0
    print(
        f"\nfigure-2 ratio std(V)/|V_red|, group {group} "
        f"({layout.group_length[group]:.2f} m, {layout.group_count[group]} baselines), "
        "median over frequency [min, max]:"
    )
    print(f"{'type':<10}" + "".join(f"{lev:>26}" for lev in LEVELS))
    for typ in ERROR_TYPES:
        row = []
        for lev in LEVELS:
            name = f"{typ}-{lev}"
            ants = draw_antennas(layout.n_ant, sigmas=parse_errors(name, DEFAULT_LEVELS), seed=args.seed)
            ds = simulate_scenario(layout, freqs=freqs, lmn=lmn, flux=flux, beam="airy", antennas=ants, gains=gains)
            ratio = redundancy_scatter(ds, group)
            row.append(f"{np.median(ratio):8.4f} [{ratio.min():.4f}, {ratio.max():.4f}]")
        print(f"{typ:<10}" + "".join(f"{r:>26}" for r in row))


if __name__ == "__main__":
    main()

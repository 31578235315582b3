"""Compare nonred.instrument.polybeam with hera_sim 4.x ``PolyBeam`` / ``PerturbedPolyBeam`` at random directions.

hera_sim is not a dependency of nonred: run this with the python of a side
environment that has both hera_sim and nonred's own requirements, e.g.::

    python3 -m venv /work/side_sim && /work/side_sim/bin/pip install "hera-sim>=4,<5"
    PYTHONPATH=src /work/side_sim/bin/python benchmarks/compare_hera_sim.py

For ``n_arrays`` random arrays of ``n_ant`` antennas (one ``perturb_scale`` per
array, as in a vis file; per antenna random main-lobe scale, stretches,
rotation and sidelobe coefficients, some of them left neutral) it evaluates
both codes at random (za, az) over the hemisphere and random frequencies in
50-250 MHz and prints the largest absolute and relative differences.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import hera_sim  # noqa: E402
from hera_sim.beams import PerturbedPolyBeam, PolyBeam  # noqa: E402

from nonred.instrument.polybeam import PolyBeams, poly_voltage  # noqa: E402


def hera_voltage(beam: PolyBeam, za: np.ndarray, az: np.ndarray, freqs: np.ndarray) -> np.ndarray:
    """hera_sim's (theta, n) E-field element, shape (n_freq, n_src), real."""
    vals = beam.efield_eval(az_array=az, za_array=za, freq_array=freqs)
    assert np.all(vals[1, 0].imag == 0)
    return vals[1, 0].real


def random_array(rng: np.random.Generator, n_ant: int, perturb_scale: float) -> PolyBeams:
    """Random per-antenna parameters; about a quarter of each kind left neutral."""

    def maybe(values: np.ndarray, neutral: float) -> np.ndarray:
        return np.where(rng.random(n_ant) < 0.25, neutral, values)

    return PolyBeams(
        mainlobe_scale=maybe(1.0 + 0.05 * rng.standard_normal(n_ant), 1.0),
        xstretch=maybe(1.0 + 0.1 * rng.standard_normal(n_ant), 1.0),
        ystretch=maybe(1.0 + 0.1 * rng.standard_normal(n_ant), 1.0),
        rotation_deg=rng.uniform(0.0, 360.0, n_ant),
        perturb_coeffs=rng.standard_normal((n_ant, 8)),
        perturb_scale=perturb_scale,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--n-arrays", type=int, default=4)
    parser.add_argument("--n-ant", type=int, default=12)
    parser.add_argument("--n-src", type=int, default=4000)
    parser.add_argument("--n-freq", type=int, default=16)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"hera_sim {hera_sim.__version__}")

    za = np.arccos(rng.uniform(0.0, 1.0, args.n_src))  # uniform on the hemisphere
    az = rng.uniform(0.0, 2.0 * np.pi, args.n_src)
    za[:3], az[:3] = 0.0, 0.0  # zenith included
    freqs = np.sort(rng.uniform(50e6, 250e6, args.n_freq))
    l, m = np.sin(za) * np.cos(az), np.sin(za) * np.sin(az)

    ref = hera_voltage(PolyBeam.like_fagnoni19(), za, az, freqs)
    for label, ours in (
        ("table", poly_voltage(za, freqs)),
        ("chebval", poly_voltage(za, freqs, exact=True)),
        ("PolyBeams.nominal", PolyBeams.nominal(1).voltage(l, m, freqs)[:, 0]),
    ):
        d = np.abs(ours - ref)
        print(
            f"PolyBeam vs poly_voltage ({label}): max |diff| {d.max():.3e}, "
            f"max |diff|/max|A| {d.max() / np.abs(ref).max():.3e}"
        )

    worst_abs, worst_rel, n_beams = 0.0, 0.0, 0
    for scale in rng.uniform(0.0, 0.3, args.n_arrays):
        beams = random_array(rng, args.n_ant, float(scale))
        ours = beams.voltage(l, m, freqs)
        for i in range(beams.n_ant):
            hs = PerturbedPolyBeam.like_fagnoni19(
                perturb_coeffs=beams.perturb_coeffs[i],
                perturb_scale=beams.perturb_scale,
                mainlobe_width=beams.mainlobe_width,
                transition_width=beams.transition_width,
                mainlobe_scale=float(beams.mainlobe_scale[i]),
                xstretch=float(beams.xstretch[i]),
                ystretch=float(beams.ystretch[i]),
                rotation=float(beams.rotation_deg[i]),
            )
            theirs = hera_voltage(hs, za, az, freqs)
            d = np.abs(ours[:, i] - theirs)
            worst_abs = max(worst_abs, float(d.max()))
            worst_rel = max(worst_rel, float(np.max(d / np.maximum(np.abs(theirs), 1e-3))))
            n_beams += 1
    print(
        f"PerturbedPolyBeam vs PolyBeams.voltage: {n_beams} beams x {args.n_freq} freqs x {args.n_src} directions: "
        f"max |diff| {worst_abs:.3e}, max |diff| / max(|A|, 1e-3) {worst_rel:.3e}"
    )


if __name__ == "__main__":
    main()

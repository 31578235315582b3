"""Cross-check of the diffuse sky's amplitude against hera_sim's HERA sky temperature.

Run with ``.venv/bin/python benchmarks/compare_hera_sim_tsky.py [--hera-sim-data NPZ]``;
the data file comes from an installed hera_sim (a side environment: hera_sim is
not a dependency of nonred; default path ``/work/side_sim/.../hera_sim/data``).

hera_sim ships ``HERA_Tsky_Reformatted.npz``: the sky temperature seen by a
HERA dish (the Global Sky Model weighted by the HERA H1C power beam) against
LST, 100-200 MHz, the input of its noise model. This script computes the
same beam-weighted temperature of our default diffuse sky (config
``diffuse.gsm``: the statistical synchrotron model of
:mod:`nonred.sky.diffuse`, nside 32, seed 0) or, with ``--model gsm2008``, of
the Global Sky Model 2008 (:mod:`nonred.sky.gsm2008`, its components fetched
by rule ``gsm2008``),

    ``T_beam(LST, nu) = sum_p T_p A_p^2 / sum_p A_p^2``  over pixels above the horizon,

with ``A`` the fitted HERA voltage beam (:func:`nonred.instrument.polybeam.poly_voltage`),
and prints both, and their ratio, at 150 MHz for every hour of LST and at
the band's edges for the paper's field (LST 10 h).

What it tests: the monopole-like level of the model (Rogers & Bowman 2008's
237 K at 150 MHz) against a real-sky (GSM) number at the same LST; what it
cannot test: the model has no Galactic plane (see the module docstring of
:mod:`nonred.sky.diffuse`), so at LSTs where the plane crosses the beam
(16-20 h) hera_sim's temperature is far higher than ours by construction.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from nonred.instrument.polybeam import poly_voltage
from nonred.settings import DiffuseSky
from nonred.sky.diffuse import GSM2008_CACHE, diffuse_sky, field_pixels

HERA_SIM_DATA = Path("/work/side_sim/lib/python3.11/site-packages/hera_sim/data/HERA_Tsky_Reformatted.npz")
#: GSM2008's components as rule gsm2008 fetches them (nonred.sky.gsm2008).
GSM_FILE = Path(__file__).resolve().parents[1] / GSM2008_CACHE


def hera_sim_tsky(path: Path = HERA_SIM_DATA) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """hera_sim's beam-weighted sky temperature: (lst_h, freq_hz, tsky_k[xx] (lst, freq))."""
    data = np.load(path, allow_pickle=True)
    return data["lsts"] * 12.0 / np.pi, data["freqs"] * 1e9, data["tsky"][0]


def our_sky(model: str, freqs: np.ndarray, *, nside: int = 32, seed: int = 0, gsm_file: Path = GSM_FILE):
    """Our diffuse sky on ``freqs``: the statistical synchrotron model, or GSM2008 from its fetched components."""
    if model == "gsm2008":
        return diffuse_sky(DiffuseSky("gsm08", "gsm2008", 64, path=str(gsm_file)), freqs)
    return diffuse_sky(DiffuseSky("gsm", "synchrotron", nside, seed=seed), freqs)


def ours_tsky(lst_h: np.ndarray, freqs: np.ndarray, sky) -> np.ndarray:
    """A diffuse sky's temperature weighted by the fitted HERA power beam, (lst, freq), K."""
    temp = np.asarray(sky["temperature_k"].values)
    out = np.empty((lst_h.size, freqs.size))
    for i, lst in enumerate(lst_h):
        lmn, _, pix = field_pixels(sky, freqs=freqs, ra0_deg=15.0 * float(lst))
        za = np.arccos(np.clip(lmn[:, 2], -1.0, 1.0))
        power = poly_voltage(za, freqs) ** 2  # (freq, pixel)
        out[i] = np.sum(temp[:, pix] * power, axis=1) / np.sum(power, axis=1)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hera-sim-data", type=Path, default=HERA_SIM_DATA, help="HERA_Tsky_Reformatted.npz")
    parser.add_argument("--model", choices=("synchrotron", "gsm2008"), default="synchrotron", help="our sky")
    parser.add_argument("--gsm-file", type=Path, default=GSM_FILE, help="GSM2008 components (rule gsm2008)")
    args = parser.parse_args()
    lst_hs, freq_hs, t_hs = hera_sim_tsky(args.hera_sim_data)
    freqs = np.array([140e6, 150e6, 160e6])
    lsts = np.arange(0.0, 24.0, 1.0)
    ours = ours_tsky(lsts, freqs, our_sky(args.model, freqs, gsm_file=args.gsm_file))
    print(f"beam-weighted sky temperature, K: hera_sim (GSM x HERA H1C beam) vs ours ({args.model} x poly beam)")
    print(f"{'LST h':>6} {'hera_sim 150':>13} {'ours 150':>9} {'ours/hs':>8}")
    ratios = []
    for i, lst in enumerate(lsts):
        j = int(np.argmin(np.abs(lst_hs - lst) % 24.0))
        t_ref = float(np.interp(150e6, freq_hs, t_hs[j]))
        ratios.append(ours[i, 1] / t_ref)
        print(f"{lst:6.1f} {t_ref:13.1f} {ours[i, 1]:9.1f} {ratios[-1]:8.2f}")
    j = int(np.argmin(np.abs(lst_hs - 10.0)))
    print("paper's field (LST 10 h; hera_sim's nearest LST bin %.2f h):" % lst_hs[j])
    for k, f in enumerate(freqs):
        t_ref = float(np.interp(f, freq_hs, t_hs[j]))
        print(f"  {f / 1e6:.0f} MHz: hera_sim {t_ref:.1f} K, ours {ours[10, k]:.1f} K, ratio {ours[10, k] / t_ref:.2f}")
    slope_hs = np.log(np.interp(160e6, freq_hs, t_hs[j]) / np.interp(140e6, freq_hs, t_hs[j])) / np.log(160 / 140)
    slope_us = np.log(ours[10, 2] / ours[10, 0]) / np.log(160 / 140)
    print(f"  spectral slope 140-160 MHz: hera_sim {slope_hs:.2f}, ours {slope_us:.2f}")
    lo, mid, hi = min(ratios), float(np.median(ratios)), max(ratios)
    print(f"ratio ours / hera_sim over LST: min {lo:.2f}, median {mid:.2f}, max {hi:.2f}")


if __name__ == "__main__":
    main()

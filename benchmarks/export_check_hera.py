"""Check an export with hera_cal: its redcal, from the exported true gains, lands on the exported solution.

Not a rule script and not part of nonred: it imports only hera_cal (and
numpy) and runs in a separate environment that has hera_cal, e.g.::

    python3 -m venv /work/side_pspec
    /work/side_pspec/bin/pip install hera-calibration==3.8.1 hera-pspec
    OPENBLAS_NUM_THREADS=1 /work/side_pspec/bin/python benchmarks/export_check_hera.py \\
        results/export/hera_airy_fiducial_s1.uvh5 results/export/hera_airy_fiducial_s1_cut6.calfits

Steps: read the uvh5 with ``hera_cal.io.HERAData`` and both calfits
(``{stem}_true.calfits`` beside the uvh5, and the solution) with
``hera_cal.io.HERACal``; find the redundant groups from the file's antenna
positions (``hera_cal.redcal.get_reds``) and keep those no longer than the
solution's cutoff (from the file name, ``cut{X}``, in units of the shortest
baseline; ``nocut`` keeps all); divide the data by the true gains and
average each group (``RedSol.update_vis_from_data``) for a starting model;
run omnical (``d_ij = g_i conj(g_j) V``), then a few steps of hera_cal's
lincal to converge fully; move the result
along the degeneracies onto the true gains (``RedSol.remove_degen``, as
the pipeline fixes them); compare with the exported solution, as is and
after putting it through the same ``remove_degen`` (nonred fixes the mean
log-amplitude, hera_cal the mean ``|g_i g_j|``: the two differ at second
order in the gain errors).
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np


def _cutoff(path: Path) -> float | None:
    match = re.search(r"_(nocut|cut([0-9.]+))\.calfits$", path.name)
    if match is None:
        raise SystemExit(f"{path}: the name must end in _nocut.calfits or _cut<X>.calfits")
    return None if match.group(1) == "nocut" else float(match.group(2))


def main(argv: list[str] | None = None) -> int:
    """Read an export with hera_cal and hera_pspec and compare their model with the exported solution."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("uvh5", type=Path)
    p.add_argument("solution", type=Path, help="{stem}_{cut}.calfits")
    p.add_argument("--true", type=Path, help="true gains (default: {stem}_true.calfits beside the uvh5)")
    p.add_argument("--maxiter", type=int, default=5000)
    p.add_argument("--conv-crit", type=float, default=1e-12)
    p.add_argument(
        "--lincal-iter",
        type=int,
        default=10,
        help="linsolve lincal iterations after omnical (0: none; slow for the full HERA core)",
    )
    args = p.parse_args(argv)

    import hera_cal
    from hera_cal import io, redcal

    true_path = args.true or args.uvh5.with_name(args.uvh5.stem + "_true.calfits")
    t0 = time.perf_counter()
    hd = io.HERAData(str(args.uvh5))
    data, flags, nsamples = hd.read()
    g_true = io.HERACal(str(true_path)).read()[0]
    g_sol = io.HERACal(str(args.solution)).read()[0]
    print(
        f"hera_cal {hera_cal.__version__}: read {len(data)} baselines x {data[next(iter(data))].shape} "
        f"(times, freqs), pols {data.pols()}, {len(g_true)} true gains, {len(g_sol)} solved gains "
        f"in {time.perf_counter() - t0:.1f} s"
    )

    antpos = hd.antpos
    pol = sorted(data.pols())[0]
    reds = redcal.get_reds(antpos, pols=[pol], bl_error_tol=0.01)
    lengths = np.array([np.linalg.norm(antpos[r[0][1]] - antpos[r[0][0]]) for r in reds])
    sep = float(lengths.min())
    cut = _cutoff(args.solution)
    if cut is not None:
        reds = redcal.filter_reds(reds, antpos=antpos, max_bl_cut=cut * sep * (1 + 1e-6))
    n_bl = sum(len(r) for r in reds)
    print(
        f"get_reds: {len(lengths)} groups; cutoff {cut if cut is not None else 'none'} x {sep:.3f} m keeps "
        f"{len(reds)} groups, {n_bl} baselines"
    )

    sol0 = redcal.RedSol(reds, gains={k: v.copy() for k, v in g_true.items()})
    sol0.update_vis_from_data(data)
    rc = redcal.RedundantCalibrator(reds)
    t0 = time.perf_counter()
    meta, sol = rc.omnical(data, sol0, conv_crit=args.conv_crit, maxiter=args.maxiter)
    print(
        f"omnical: {time.perf_counter() - t0:.1f} s, iterations median {np.median(meta['iter']):.0f} "
        f"max {np.max(meta['iter'])}, final conv_crit max {np.max(meta['conv_crit']):.2e}"
    )
    if args.lincal_iter > 0:
        t0 = time.perf_counter()
        meta, sol = rc.lincal(data, sol, conv_crit=1e-10, maxiter=args.lincal_iter)
        print(
            f"lincal: {time.perf_counter() - t0:.1f} s, iterations {meta['iter']}, "
            f"final conv_crit {np.max(meta['conv_crit']):.2e}"
        )
    sol.remove_degen(degen_sol=g_true)

    ants = sorted(g_sol)
    solved = np.array([sol.gains[a][0] for a in ants])
    exported = np.array([g_sol[a][0] for a in ants])
    truth = np.array([g_true[a][0] for a in ants])
    diff = np.max(np.abs(solved - exported) / np.abs(exported))
    print(f"max |g_exported / g_true - 1|                 = {np.max(np.abs(exported / truth - 1)):.3e}  (for scale)")
    print(f"max |g_hera_cal - g_exported| / |g_exported|  = {diff:.3e}  (degeneracies: hera_cal's vs nonred's)")
    # nonred fixes the mean log-amplitude to the truth's, hera_cal the mean
    # |g_i g_j|: to compare the solutions themselves, put the exported one
    # through hera_cal's degeneracy convention too.
    exp_sol = redcal.RedSol(reds, gains={k: v.copy() for k, v in g_sol.items() if k in sol.gains})
    exp_sol.update_vis_from_data(data)
    exp_sol.remove_degen(degen_sol=g_true)
    same = np.array([exp_sol.gains[a][0] for a in ants])
    print(f"same, both through hera_cal's remove_degen    = {np.max(np.abs(solved - same) / np.abs(same)):.3e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

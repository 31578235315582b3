"""Benchmark of lincal on the HERA core, gain-error numbers and a thermal-noise check.

Run with ``.venv/bin/python benchmarks/bench_redcal.py``. It

1. simulates the 320-antenna HERA core (100 channels, 140-160 MHz, Airy
   beam, fiducial errors; GLEAM sources > 15 Jy above the horizon from
   ``resources/gleam_bright.csv``, else a synthetic 66-source sky) with
   ``nonred.simulate.visibilities`` — or, if that module cannot be imported, with a
   small private generator;
2. measures this machine (one core: dgemm rate, Cholesky rate, streaming
   bandwidth) and times :func:`nonred.calibrate.redcal.lincal` from the true start
   (true gains and error-free unique visibilities) to ``tol = 1e-10`` on
   all 51,040 baselines, the 6x-cutoff subset and the minimum cutoff,
   ``--repeat`` times each (default 3), printing the fastest wall time and
   every run's (the first run also loads the compiled kernels of
   :mod:`nonred.calibrate.redcal._kernels` from numba's cache, or compiles them on a
   fresh checkout; a wide spread means a busy machine), the CPU time, the
   load average, iterations,
   factorisations, converged fraction, peak memory (``ru_maxrss``; a
   high-water mark of the whole process, simulation included), the floor
   estimate of :func:`floor_estimate` and the issue's targets;
3. prints, per cutoff (3, 6, 9, 12, 15, none) and for the half / hera /
   double arrays without a cutoff, the rms relative gain error and the
   fraction of its power above 200 ns (median over antennas);
4. runs a thermal-noise Monte Carlo at the 6x cutoff (S/N 100 on every
   visibility, noise N per real component, weights 1/sigma^2) and compares
   the median gain-amplitude scatter with ``thermal_gain_error`` (0.107 in
   Table 2).

BLAS runs single-threaded (``OPENBLAS_NUM_THREADS=1``) unless the
environment says otherwise.
"""

from __future__ import annotations

import os

# lincal works on many small (320 x 320) matrices; a multi-threaded BLAS on a
# shared machine spends its time spinning. Single-threaded unless overridden.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import resource  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg.lapack  # noqa: E402
from _record import add_record_options, write_record  # noqa: E402

from nonred.calibrate.redcal.calibration import calibrate  # noqa: E402
from nonred.calibrate.redcal.degeneracies import fix_degeneracies  # noqa: E402
from nonred.calibrate.redcal.diagnostics import gain_error_delay_fraction, northwest_antenna, relative_gain_error  # noqa: E402
from nonred.calibrate.redcal.lincal import lincal  # noqa: E402
from nonred.calibrate.redcal.model import model_visibilities  # noqa: E402
from nonred.calibrate.redcal.plan import RedcalPlan  # noqa: E402
from nonred.calibrate.weighting import Weighting  # noqa: E402
from nonred.instrument.layout import build_layout, cutoff_group_mask, minimum_cutoff, thermal_gain_error  # noqa: E402

GLEAM = Path(__file__).resolve().parents[1] / "resources" / "gleam_bright.csv"
FREQS = np.linspace(140e6, 160e6, 100)
CUTOFFS = (3.0, 6.0, 9.0, 12.0, 15.0, None)


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# ------------------------------------------------------------------ data


def _fallback_scenario(layout, freqs, seed):
    """Private generator: 66 sources, Airy beams sqrt(B_i B_j), 1 % apertures, 2 cm positions."""
    from scipy.special import j1

    rng = np.random.default_rng(seed)
    n_src = 66
    n = rng.uniform(0.05, 1.0, n_src)
    phi = rng.uniform(0, 2 * np.pi, n_src)
    s = np.sqrt(1 - n**2)
    lmn = np.column_stack([s * np.cos(phi), s * np.sin(phi), n])
    flux = 15.0 * rng.pareto(1.5, n_src)[None, :] + 15.0
    flux = flux * (freqs[:, None] / 151e6) ** rng.normal(-0.8, 0.2, n_src)
    n_ant = layout.n_ant
    ap = 6.0 * (1 + 0.01 * rng.standard_normal((n_ant, 2)))
    pos = layout.antpos + np.column_stack([0.02 * rng.standard_normal((n_ant, 2)), np.zeros(n_ant)])
    gains = np.exp(rng.normal(0, 0.2, n_ant)[None] + 2j * np.pi * rng.normal(0, 0.5e-9, n_ant)[None] * freqs[:, None])

    def beam(ax, ay, f):
        k = 2 * np.pi * f / 299792458.0
        rho = k * np.sqrt((ax[:, None] * lmn[None, :, 0]) ** 2 + (ay[:, None] * lmn[None, :, 1]) ** 2)
        return np.where(rho > 0, (2 * j1(rho) / np.where(rho > 0, rho, 1)) ** 2, 1.0)

    vis_true = np.empty((freqs.size, layout.n_bl), complex)
    vis_red = np.empty((freqs.size, layout.n_group), complex)
    for c, f in enumerate(freqs):
        z = np.sqrt(beam(ap[:, 0], ap[:, 1], f) * flux[c]) * np.exp(2j * np.pi * f * (pos @ lmn.T) / 299792458.0)
        v = z @ z.conj().T
        vis_true[c] = v[layout.ant1, layout.ant2]
        b0 = beam(np.array([6.0]), np.array([6.0]), f)[0] * flux[c]
        vis_red[c] = (b0[None] * np.exp(-2j * np.pi * f * (layout.group_vector @ lmn.T) / 299792458.0)).sum(1)
    vis_obs = vis_true * gains[:, layout.ant1] * np.conj(gains[:, layout.ant2])
    return {"vis_obs": vis_obs, "vis_redundant": vis_red, "gain_true": gains}, "private fallback generator"


def scenario(layout, freqs, seed, *, errors="fiducial"):
    """Observed, error-free and gain data of one scenario (dict of arrays) and a label."""
    try:
        from nonred.instrument.antennas import draw_antennas, draw_gains
        from nonred.names import DEFAULT_LEVELS, parse_errors
        from nonred.simulate.visibilities import simulate_scenario
        from nonred.sky.geometry import field_sources
        from nonred.sky.readers import read_catalog
        from nonred.sky.synthetic import synthetic_catalog
    except ImportError:
        return _fallback_scenario(layout, freqs, seed)
    if GLEAM.exists():
        cat = read_catalog(GLEAM)
        origin = f"GLEAM {GLEAM.name}"
    else:
        cat = synthetic_catalog(rng=np.random.default_rng(seed))
        origin = "synthetic catalogue"
    lmn, flux, _ = field_sources(cat, freqs=freqs)
    ants = draw_antennas(layout.n_ant, sigmas=parse_errors(errors, DEFAULT_LEVELS), seed=seed)
    gains = draw_gains(freqs, layout.n_ant, seed=seed)
    ds = simulate_scenario(layout, freqs=freqs, lmn=lmn, flux=flux, beam="airy", antennas=ants, gains=gains)
    out = {k: ds[k].values for k in ("vis_obs", "vis_redundant", "gain_true")}
    return out, f"nonred.simulate.visibilities, {origin}, {lmn.shape[0]} sources above the horizon"


# ------------------------------------------------------------------ parts


def machine_rates(n_ant: int = 320, n_grp: int = 1501) -> dict:
    """Single-core rates of this machine: dgemm and Cholesky (flop/s) and streaming copy (bytes/s)."""
    rng = np.random.default_rng(0)

    def best(f, n=7):
        f()
        times = []
        for _ in range(n):
            t0 = time.perf_counter()
            f()
            times.append(time.perf_counter() - t0)
        return min(times)

    x = rng.random((n_ant, n_grp))
    y = rng.random((n_ant, n_grp))  # not x: numpy would use syrk (half the flops) for x @ x.T
    gemm = 2.0 * n_ant * n_ant * n_grp / best(lambda: x @ y.T)
    spd = x @ x.T + n_ant * np.eye(n_ant)
    chol = n_ant**3 / 3.0 / best(lambda: scipy.linalg.lapack.dpotrf(spd, lower=1, clean=0))
    big = np.ones(2**24)
    out = np.empty_like(big)
    copy = 2.0 * big.nbytes / best(lambda: np.copyto(out, big))
    return {"gemm": gemm, "chol": chol, "bw": copy}


def floor_estimate(layout, w, n_iter, n_factor, rates) -> tuple[float, str]:
    """Lower bound on lincal's time for these iteration and factorisation counts, s.

    Per factorisation and channel, each of the two Schur complements is
    charged ``2 sum_g A_g^2`` flops (``A_g`` antennas on group ``g``'s
    baselines: one multiply-add per entry of the square outer product of
    each group's column of the sparse ``B D^-1/2``, i.e. of the Gram
    product ``B D^-1 B^T``) at the dgemm rate, plus a Cholesky
    factorisation of ``n_ant^3 / 3`` flops at the potrf rate; every
    iteration must stream the data and weights (complex and real: 24 bytes
    per baseline and channel; the model and residual can be formed from the
    gains on the fly, as :mod:`nonred.calibrate.redcal._kernels` does) at least once
    at the copy bandwidth. Returns the seconds and a one-line description.

    Two approximations, in opposite directions, are kept as they are so
    that the ratio stays comparable with earlier runs: the Gram term counts
    the whole square although only its upper triangle is needed (about
    ``sum_g A_g (A_g + 1) / 2`` multiply-adds, so the floor's Gram part is
    twice a strict lower bound: 0.15 s of the full core's 0.8 s), and the
    two triangular solves with the factors that every iteration needs (at
    least one read of the two triangles, ``8 n_ant^2`` bytes, about 0.07 s
    on the full core) are not charged.
    """
    used = np.ones(layout.n_bl, bool) if w is None else w > 0
    a = np.concatenate([layout.ant1[used], layout.ant2[used]])
    g = np.concatenate([layout.bl_group[used]] * 2)
    pairs = np.unique(g * layout.n_ant + a)
    a_g = np.bincount(pairs // layout.n_ant)
    n_ant, n_bl = layout.n_ant, int(used.sum())
    flops_fact = 2 * (2.0 * np.sum(a_g.astype(float) ** 2)) + 2 * n_ant**3 / 3.0
    t_fact = 2 * (2.0 * np.sum(a_g.astype(float) ** 2)) / rates["gemm"] + 2 * n_ant**3 / 3.0 / rates["chol"]
    bytes_iter = 24.0 * n_bl
    total = float(np.sum(n_factor) * t_fact + np.sum(n_iter) * bytes_iter / rates["bw"])
    text = (
        f"floor {total:5.2f} s = {np.sum(n_factor)} factorisations x ({flops_fact / 1e6:.0f} Mflop) + "
        f"{np.sum(n_iter)} channel-iterations x ({bytes_iter / 1e6:.2f} MB)"
    )
    return total, text


def time_lincal(layout, data, cutoff, label, rates, target, repeat=3, figures=None):
    """Time lincal ``repeat`` times on the same problem; judge the target on the fastest run.

    The spread of the runs shows how busy the machine is (the first run of
    the process also loads the compiled kernels). Each timed call builds its
    own :class:`nonred.calibrate.redcal.plan.RedcalPlan`; the time of building one, and the
    fastest call with one plan shared by the ``repeat`` calls (as a time
    track does), are printed after the floor. With ``figures`` (a list), the
    best wall time, its CPU time and the ratio to the floor are appended to it.
    """
    w = None if cutoff is None else cutoff_group_mask(layout, cutoff)[layout.bl_group].astype(float)
    bl = dict(ant1=layout.ant1, ant2=layout.ant2, bl_group=layout.bl_group, bl_sign=layout.bl_sign)
    kw = dict(**bl, antpos=layout.antpos, gain0=data["gain_true"], vis0=data["vis_redundant"], weights=w, tol=1e-10)
    load = os.getloadavg()[0]
    walls, cpus = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        res = lincal(data["vis_obs"], **kw, max_iter=100)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    t0 = time.perf_counter()
    plan = RedcalPlan.build(**bl, antpos=layout.antpos, n_group=layout.n_group, weights=w)
    t_plan = time.perf_counter() - t0
    shared = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        lincal(data["vis_obs"], **kw, max_iter=100, plan=plan)
        shared.append(time.perf_counter() - t0)
    dt = min(walls)
    n_bl = layout.n_bl if w is None else int(w.sum())
    floor, text = floor_estimate(layout, w, res.n_iter, res.n_factor, rates)
    print(
        f"lincal {label:>8s}: {n_bl:6d} baselines, wall {dt:6.2f} s best of {repeat} "
        f"({', '.join(f'{x:.2f}' for x in walls)}; cpu {min(cpus):.2f} s, load {load:4.1f}; "
        f"target < {target:g} s: {'met' if dt < target else 'MISSED'}), iterations max {res.n_iter.max()} "
        f"median {np.median(res.n_iter):.0f}, factorisations median {np.median(res.n_factor):.0f}, "
        f"converged {res.converged.mean():.2f}, peak RSS {peak_mb():.0f} MB"
    )
    print(f"       {'':>8s}  {text}; measured / floor = {dt / floor:.1f}")
    print(
        f"       {'':>8s}  RedcalPlan built in {t_plan:.3f} s; with it shared, best of {repeat} "
        f"{min(shared):.2f} s ({', '.join(f'{x:.2f}' for x in shared)}; load {os.getloadavg()[0]:4.1f})"
    )
    if figures is not None:
        figures += [
            (f"lincal {label} ({n_bl} baselines), best wall", dt, "s"),
            (f"lincal {label}, CPU of the best", min(cpus), "s"),
            (f"lincal {label}, best wall / floor", dt / floor, ""),
        ]
    return res


def compare_solution(res, path: Path, layout, data) -> None:
    """Print how far ``res`` (the full core's lincal) is from a solution saved by ``--save-solution``."""
    ref = np.load(path)
    kw = dict(gain_ref=data["gain_true"], antpos=layout.antpos, group_vector=layout.group_vector)
    g0, v0 = fix_degeneracies(ref["gain"], ref["vis"], **kw)
    g1, v1 = fix_degeneracies(res.gain, res.vis, **kw)
    print(
        f"solution against {path.name}: max |dg|/|g| {np.max(np.abs(g1 - g0) / np.abs(g0)):.2e}, "
        f"max |dV|/|V| {np.max(np.abs(v1 - v0) / np.abs(v0)):.2e}, "
        f"max |dchi^2|/chi^2 {np.max(np.abs(res.chisq - ref['chisq']) / ref['chisq']):.2e}, "
        f"iterations {int(ref['n_iter'].sum())} -> {int(res.n_iter.sum())}, "
        f"factorisations {int(ref['n_factor'].sum())} -> {int(res.n_factor.sum())}"
    )


def gain_stats(cal, gain_true, freqs):
    err = relative_gain_error(cal["gain"].values, gain_true)
    rms = float(np.sqrt(np.mean(np.abs(err) ** 2)))
    frac = gain_error_delay_fraction(cal["gain"].values, gain_true, freqs)
    return rms, float(np.median(frac)), err


def thermal_mc(layout, data, *, cutoff=6.0, n_real=30, channels=(49, 50), snr=100.0, seed=0):
    """Equal-S/N thermal noise on the error-free data; scatter of ln|g| at a cutoff."""
    rng = np.random.default_rng(seed)
    ch = np.asarray(channels)
    gt = np.repeat(data["gain_true"][ch], n_real, axis=0)
    vt = np.repeat(data["vis_redundant"][ch], n_real, axis=0)
    bl = dict(ant1=layout.ant1, ant2=layout.ant2, bl_group=layout.bl_group, bl_sign=layout.bl_sign)
    model = model_visibilities(gt, vt, **bl)
    sigma = np.abs(model) / snr  # rms per real component
    vo = model + sigma * (rng.standard_normal(model.shape) + 1j * rng.standard_normal(model.shape))
    mask = cutoff_group_mask(layout, cutoff)
    t0 = time.perf_counter()
    res = lincal(vo, **bl, antpos=layout.antpos, gain0=gt, vis0=vt, weights=mask[layout.bl_group] / sigma**2)
    g, _ = fix_degeneracies(res.gain, res.vis, gain_ref=gt, antpos=layout.antpos, group_vector=layout.group_vector)
    scatter = np.std(np.log(np.abs(g / gt)), axis=0) * snr
    expected = thermal_gain_error(layout, mask)
    print(
        f"thermal MC (cutoff {cutoff:g}x, S/N {snr:g}, {n_real} realisations x {ch.size} channels, "
        f"{time.perf_counter() - t0:.1f} s, converged {res.converged.mean():.2f}): median scatter of ln|g| "
        f"{np.median(scatter):.4f} N/S; thermal_gain_error {expected:.4f}; ratio {np.median(scatter) / expected:.3f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--n-real", type=int, default=30)
    parser.add_argument("--skip-arrays", action="store_true", help="skip the half/double simulations")
    parser.add_argument("--timing-only", action="store_true", help="stop after the lincal timings")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs of each lincal case (best counts)")
    parser.add_argument("--save-solution", type=Path, help="save the full core's lincal solution (.npz)")
    parser.add_argument("--compare-solution", type=Path, help="compare the full core's solution with a saved one")
    add_record_options(parser)
    args = parser.parse_args()
    figures: list = []

    hera = build_layout(11, 14.6)
    t0 = time.perf_counter()
    data, origin = scenario(hera, FREQS, args.seed)
    print(f"data: {origin}; simulated in {time.perf_counter() - t0:.1f} s; peak RSS {peak_mb():.0f} MB")
    print(f"HERA core: {hera.n_ant} antennas, {hera.n_bl} baselines, {hera.n_group} groups, {FREQS.size} channels")

    rates = machine_rates()
    print(
        f"machine (1 core): dgemm {rates['gemm'] / 1e9:.1f} Gflop/s, dpotrf(320) {rates['chol'] / 1e9:.1f} Gflop/s, "
        f"copy {rates['bw'] / 1e9:.1f} GB/s; load average {os.getloadavg()[0]:.1f}"
    )
    full = time_lincal(hera, data, None, "full", rates, 4.0, args.repeat, figures)
    if args.save_solution:
        np.savez(
            args.save_solution,
            **{k: getattr(full, k) for k in ("gain", "vis", "chisq", "n_iter", "n_factor")},
        )
    if args.compare_solution:
        compare_solution(full, args.compare_solution, hera, data)
    time_lincal(hera, data, 6.0, "6x", rates, 1.5, args.repeat, figures)
    mincut = minimum_cutoff(hera)
    time_lincal(hera, data, mincut, "minimum", rates, 1.0, args.repeat, figures)
    write_record(
        "bench_redcal",
        "lincal to 1e-10 from the true start on the HERA core (320 antennas, 100 channels), one BLAS thread",
        figures,
        args,
    )
    if args.timing_only:
        return

    nw = northwest_antenna(hera.antpos)
    print(f"\ngain errors, HERA core, fiducial errors (north-west antenna {nw}):")
    print(
        f"{'cutoff':>8s} {'n_bl':>6s} {'rms |g/g_true-1|':>17s} {'NW rms':>9s} {'f(>200ns) med':>14s} {'iter max':>8s}"
    )
    for cut in CUTOFFS:
        cal = calibrate(
            data["vis_obs"],
            hera,
            weighting=Weighting.binary(cut),
            gain0=data["gain_true"],
            vis0=data["vis_redundant"],
            gain_ref=data["gain_true"],
            freqs=FREQS,
        )
        rms, frac, err = gain_stats(cal, data["gain_true"], FREQS)
        nw_rms = float(np.sqrt(np.mean(np.abs(err[:, nw]) ** 2)))
        name = "none" if cut is None else f"{cut:g}"
        print(
            f"{name:>8s} {cal.attrs['n_bl_used']:6d} {rms:17.3e} {nw_rms:9.2e} {frac:14.3e} "
            f"{int(cal['n_iter'].max()):8d}"
        )

    if not args.skip_arrays:
        print("\ngain errors by array size, no cutoff, fiducial errors:")
        print(f"{'array':>8s} {'sep':>5s} {'rms |g/g_true-1|':>17s} {'f(>200ns) med':>14s}")
        for name, sep in (("half", 7.3), ("hera", 14.6), ("double", 29.2)):
            lay = build_layout(11, sep)
            d = data if sep == 14.6 else scenario(lay, FREQS, args.seed)[0]
            cal = calibrate(
                d["vis_obs"],
                lay,
                weighting=Weighting.binary(None),
                gain0=d["gain_true"],
                vis0=d["vis_redundant"],
                gain_ref=d["gain_true"],
                freqs=FREQS,
            )
            rms, frac, _ = gain_stats(cal, d["gain_true"], FREQS)
            print(f"{name:>8s} {sep:5.1f} {rms:17.3e} {frac:14.3e}")

    print()
    thermal_mc(hera, data, n_real=args.n_real)
    print(f"final peak RSS {peak_mb():.0f} MB (target < 1024 MB: {'met' if peak_mb() < 1024 else 'MISSED'})")


if __name__ == "__main__":
    main()

"""Side-by-side comparison of nonred's lincal with hera_cal's redundant calibration.

Both solvers get the SAME simulated data (one file written by the pipeline),
the same baselines (the 6x-cutoff subset of the HERA core by default), the
same starting point (true gains and error-free unique visibilities) and the
same convergence criterion (``1e-10``). For each solver the script reports
wall time, iterations, the final ``chi^2 = sum_b |V_obs_b - model_b|^2`` over
the used baselines (computed here, with :func:`nonred.calibrate.redcal.model.model_visibilities`,
from each solution, so the definition is identical), and -- after moving both
solutions along the degeneracies to the true gains with
:func:`nonred.calibrate.redcal.degeneracies.fix_degeneracies` -- the largest relative difference
between the gain solutions.

hera_cal is an optional, external package: it is imported inside
:func:`_import_hera_cal` only, and the script prints a message and exits 0 if
it is missing. nonred does not depend on it. Install it in a separate
environment, e.g.::

    python3 -m venv /work/side_hc
    /work/side_hc/bin/pip install hera-calibration==3.8.1 xarray netCDF4 h5netcdf pandas pyyaml
    /work/side_hc/bin/pip install -e . --no-deps
    OPENBLAS_NUM_THREADS=1 /work/side_hc/bin/python benchmarks/compare_hera_cal.py

After the table it prints the wall-time ratios hera_cal / nonred on the same
channels of the same run (and per channel and per iteration).

Conventions. nonred models baseline ``(i, j) = (ant1, ant2)`` as
``g_i conj(g_j) V_g`` (``conj(V_g)`` for ``bl_sign = -1``), baseline vector
``x_j - x_i``. hera_cal's ``RedundantCalibrator`` models key ``(i, j, pol)``
as ``g_i conj(g_j) u`` too (its equations read ``g_i * g_j_ * u``), so a
``bl_sign = +1`` baseline maps to key ``(ant1, ant2, 'ee')`` with the data
unchanged, and a ``bl_sign = -1`` baseline to key ``(ant2, ant1, 'ee')`` with
conjugated data. Gains are keyed ``(ant, 'Jee')``; the unique visibility of a
group is keyed by the first baseline of its ``reds`` entry.

hera_cal's omnical runs on all requested channels at once (data shape
``(Ntimes=1, Nfreqs)``); its linsolve-based lincal is slow (dense
least-squares per channel), so it runs only on a few channels and with few
iterations. nonred's lincal is timed on exactly the same channel sets.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from nonred.calibrate.redcal.degeneracies import fix_degeneracies  # noqa: E402
from nonred.calibrate.redcal.lincal import lincal  # noqa: E402
from nonred.calibrate.redcal.model import model_visibilities  # noqa: E402
from nonred.instrument.layout import build_layout, cutoff_group_mask  # noqa: E402
from nonred.io import read_dataset  # noqa: E402

# A file of the pipeline (make all; the paper used the GLEAM sky: add --configfile config/sky_gleam.yaml)
DEFAULT_DATA = Path("results/vis/hera_airy_fiducial_s1.nc")
POL = "ee"
ANTPOL = "Jee"


def _import_hera_cal():
    """Return ``(hera_cal, redcal module)`` or ``None`` if hera_cal is not installed."""
    try:
        import hera_cal
        from hera_cal import redcal as hc_redcal
    except ImportError as exc:  # pragma: no cover - depends on the environment
        print(
            "hera_cal is not installed in this environment "
            f"({exc}); nothing to compare. Install 'hera-calibration' in a separate venv "
            "and run this script with that venv's python (see the module docstring)."
        )
        return None
    return hera_cal, hc_redcal


# ---------------------------------------------------------------- helpers


def _parse_channels(text: str, n_freq: int) -> np.ndarray:
    """'all', 'a:b' (half-open) or a comma list of channel indices."""
    if text == "all":
        return np.arange(n_freq)
    if ":" in text:
        a, b = text.split(":")
        return np.arange(int(a or 0), int(b or n_freq))
    return np.array([int(c) for c in text.split(",")], dtype=int)


def _chisq(vis_obs, gain, vis, *, ant1, ant2, bl_group, bl_sign) -> np.ndarray:
    """Unweighted ``sum_b |V_obs_b - g_i conj(g_j) V_g|^2`` per channel over the given baselines."""
    model = model_visibilities(gain, vis, ant1=ant1, ant2=ant2, bl_group=bl_group, bl_sign=bl_sign)
    return np.sum(np.abs(vis_obs - model) ** 2, axis=1)


def _build_hera_inputs(vis_obs, gain0, vis0, *, ant1, ant2, bl_group, bl_sign, groups):
    """hera_cal ``reds``, data dict and the pieces of a starting solution.

    ``vis_obs`` (n_ch, n_bl_used); ``groups`` the used group indices (order of
    ``reds``). Returns ``reds, data, gain0_dict, vis0_dict``.
    """
    members = {int(g): [] for g in groups}
    data = {}
    for b in range(ant1.size):
        if bl_sign[b] >= 0:
            key = (int(ant1[b]), int(ant2[b]), POL)
            d = vis_obs[:, b]
        else:
            key = (int(ant2[b]), int(ant1[b]), POL)
            d = np.conj(vis_obs[:, b])
        members[int(bl_group[b])].append(key)
        data[key] = np.ascontiguousarray(d[None, :])  # (Ntimes=1, Nfreqs)
    reds = [members[int(g)] for g in groups]
    ants = sorted({a for red in reds for bl in red for a in bl[:2]})
    gain0_dict = {(a, ANTPOL): gain0[:, a][None, :].copy() for a in ants}
    vis0_dict = {red[0]: vis0[:, int(g)][None, :].copy() for red, g in zip(reds, groups)}
    return reds, data, gain0_dict, vis0_dict


def _unpack_hera_sol(sol, reds, groups, n_ant, gain_fill, vis_fill):
    """hera_cal RedSol -> (gain (n_ch, n_ant), vis (n_ch, n_group)); unsolved entries from the fills."""
    gain = gain_fill.copy()
    vis = vis_fill.copy()
    for a in range(n_ant):
        key = (a, ANTPOL)
        if key in sol.gains:
            gain[:, a] = np.asarray(sol.gains[key])[0]
    for red, g in zip(reds, groups):
        vis[:, int(g)] = np.asarray(sol[red[0]])[0]
    return gain, vis


def _fmt_time(t):
    return "-" if t is None else f"{t:9.2f}"


# ---------------------------------------------------------------- runners


def run_nonred(vis_obs, gain0, vis0, layout, weights, tol, max_iter):
    t0 = time.perf_counter()
    res = lincal(
        vis_obs,
        ant1=layout.ant1,
        ant2=layout.ant2,
        bl_group=layout.bl_group,
        bl_sign=layout.bl_sign,
        antpos=layout.antpos,
        gain0=gain0,
        vis0=vis0,
        weights=weights,
        tol=tol,
        max_iter=max_iter,
    )
    dt = time.perf_counter() - t0
    return dict(gain=res.gain, vis=res.vis, n_iter=np.asarray(res.n_iter), converged=np.asarray(res.converged), time=dt)


def run_hera(hc_redcal, method, vis_sub, gain0, vis0, sub, groups, n_ant, tol, max_iter):
    """Run hera_cal's ``RedundantCalibrator.<method>`` on the used baselines of ``vis_sub``."""
    reds, data, g0, v0 = _build_hera_inputs(
        vis_sub,
        gain0,
        vis0,
        ant1=sub["ant1"],
        ant2=sub["ant2"],
        bl_group=sub["bl_group"],
        bl_sign=sub["bl_sign"],
        groups=groups,
    )
    # Fresh copies: hera_cal's iterative solvers update the starting arrays in place.
    sol0 = hc_redcal.RedSol(reds, gains={k: v.copy() for k, v in g0.items()}, vis={k: v.copy() for k, v in v0.items()})
    rc = hc_redcal.RedundantCalibrator(reds)
    t0 = time.perf_counter()
    if method == "omnical":
        meta, sol = rc.omnical(data, sol0, conv_crit=tol, maxiter=max_iter)
    elif method == "lincal":
        meta, sol = rc.lincal(data, sol0, conv_crit=tol, maxiter=max_iter)
    else:
        raise ValueError(method)
    dt = time.perf_counter() - t0
    gain, vis = _unpack_hera_sol(sol, reds, groups, n_ant, gain0, vis0)
    n_iter = np.asarray(meta["iter"]).reshape(-1)
    conv = np.asarray(meta["conv_crit"]).reshape(-1)
    if n_iter.size == 1 and gain.shape[0] > 1:  # linsolve lincal reports scalars
        n_iter = np.full(gain.shape[0], int(n_iter[0]))
        conv = np.full(gain.shape[0], float(conv[0]))
    return dict(gain=gain, vis=vis, n_iter=n_iter, converged=conv <= tol, conv_crit=conv, time=dt)


# ---------------------------------------------------------------- main


def compare(args) -> int:
    mods = _import_hera_cal()
    if mods is None:
        return 0
    hera_cal, hc_redcal = mods

    ds = read_dataset(args.data)
    layout = build_layout(args.hex_num, args.sep)
    for name in ("ant1", "ant2", "bl_group", "bl_sign"):
        if not np.array_equal(ds[name].values, getattr(layout, name)):
            raise SystemExit(f"{name} in {args.data} does not match build_layout({args.hex_num}, {args.sep})")
    freqs = ds["freq"].values
    vis_obs_all = ds["vis_obs"].values
    gain_true_all = ds["gain_true"].values
    vis_red_all = ds["vis_redundant"].values

    gmask = cutoff_group_mask(layout, args.cutoff)
    bmask = gmask[layout.bl_group]
    groups = np.flatnonzero(gmask)
    sub = {k: getattr(layout, k)[bmask] for k in ("ant1", "ant2", "bl_group", "bl_sign")}
    weights = bmask.astype(float)
    n_ant = layout.n_ant

    ch_omni = _parse_channels(args.omni_channels, freqs.size)
    ch_lin = _parse_channels(args.lincal_channels, freqs.size)

    print(f"hera_cal {hera_cal.__version__} ({Path(hera_cal.__file__).parent})")
    print(f"data: {args.data}")
    print(
        f"layout: build_layout({args.hex_num}, {args.sep}): {n_ant} antennas; cutoff {args.cutoff}x: "
        f"{int(bmask.sum())} baselines, {groups.size} groups, "
        f"{np.unique(np.r_[sub['ant1'], sub['ant2']]).size} antennas used"
    )
    print(
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
        f"start: true gains + vis_redundant; tol {args.tol:g}"
    )
    print()

    rows = []

    def add_rows(label, chans, results):
        vo = vis_obs_all[chans][:, bmask]
        gt = gain_true_all[chans]
        kw = dict(ant1=sub["ant1"], ant2=sub["ant2"], bl_group=sub["bl_group"], bl_sign=sub["bl_sign"])
        chi0 = _chisq(vo, gt, vis_red_all[chans], **kw)
        fixed = {}
        for name, r in results.items():
            r["chisq"] = _chisq(vo, r["gain"], r["vis"], **kw)
            g, _ = fix_degeneracies(
                r["gain"], r["vis"], gain_ref=gt, antpos=layout.antpos, group_vector=layout.group_vector
            )
            fixed[name] = g
            r["err_true"] = np.sqrt(np.mean(np.abs(g / gt - 1.0) ** 2, axis=1))  # rms relative gain error
        ref = fixed["nonred lincal"]
        for name, r in results.items():
            reldiff = np.max(np.abs(fixed[name] - ref) / np.abs(ref))
            rows.append(
                dict(
                    set=label,
                    n_ch=len(chans),
                    solver=name,
                    time=r["time"],
                    it_med=float(np.median(r["n_iter"])),
                    it_max=int(np.max(r["n_iter"])),
                    conv=float(np.mean(r["converged"])),
                    chi0=float(np.sum(chi0)),
                    chisq=float(np.sum(r["chisq"])),
                    chisq_max_ratio=float(np.max(r["chisq"] / chi0)),
                    err=float(np.median(r["err_true"])),
                    reldiff=float(reldiff),
                    crit=float(np.median(r["conv_crit"])) if "conv_crit" in r else None,
                )
            )

    # ---- set A: omnical on many channels
    print(f"[A] {ch_omni.size} channels: nonred lincal (max_iter {args.nonred_maxiter}) ...", flush=True)
    res_a = {
        "nonred lincal": run_nonred(
            vis_obs_all[ch_omni],
            gain_true_all[ch_omni],
            vis_red_all[ch_omni],
            layout,
            weights,
            args.tol,
            args.nonred_maxiter,
        )
    }
    print(f"    {res_a['nonred lincal']['time']:.2f} s", flush=True)
    print(f"[A] {ch_omni.size} channels: hera_cal omnical (maxiter {args.omni_maxiter}) ...", flush=True)
    res_a["hera_cal omnical"] = run_hera(
        hc_redcal,
        "omnical",
        vis_obs_all[ch_omni][:, bmask],
        gain_true_all[ch_omni],
        vis_red_all[ch_omni],
        sub,
        groups,
        n_ant,
        args.tol,
        args.omni_maxiter,
    )
    print(f"    {res_a['hera_cal omnical']['time']:.2f} s", flush=True)
    add_rows("A", ch_omni, res_a)

    # ---- set B: linsolve lincal on a few channels
    if ch_lin.size and args.lincal_maxiter > 0:
        print(f"[B] channels {ch_lin.tolist()}: nonred lincal ...", flush=True)
        res_b = {
            "nonred lincal": run_nonred(
                vis_obs_all[ch_lin],
                gain_true_all[ch_lin],
                vis_red_all[ch_lin],
                layout,
                weights,
                args.tol,
                args.nonred_maxiter,
            )
        }
        print(f"    {res_b['nonred lincal']['time']:.2f} s", flush=True)
        print(f"[B] channels {ch_lin.tolist()}: hera_cal lincal (maxiter {args.lincal_maxiter}) ...", flush=True)
        res_b["hera_cal lincal"] = run_hera(
            hc_redcal,
            "lincal",
            vis_obs_all[ch_lin][:, bmask],
            gain_true_all[ch_lin],
            vis_red_all[ch_lin],
            sub,
            groups,
            n_ant,
            args.tol,
            args.lincal_maxiter,
        )
        print(f"    {res_b['hera_cal lincal']['time']:.2f} s", flush=True)
        add_rows("B", ch_lin, res_b)

    _print_speed_ratios(res_a, res_b if ch_lin.size and args.lincal_maxiter > 0 else None, ch_omni.size, ch_lin.size)
    print()
    print("chi^2 = sum over used baselines and channels of |V_obs - g_i conj(g_j) V_g|^2 (Jy^2), computed")
    print("here from each solution; chi0 = same at the true gains + vis_redundant (the start).")
    print("gain err = median over channels of the rms |g/g_true - 1| after fix_degeneracies to g_true;")
    print("max rel diff = max over antennas, channels of |g - g_nonred| / |g_nonred|, both degeneracy-fixed.")
    print()
    hdr = (
        f"{'set':3s} {'nch':>3s} {'solver':17s} {'wall s':>9s} {'iter med':>8s} {'iter max':>8s} "
        f"{'conv':>5s} {'crit med':>8s} {'chi0':>12s} {'chi^2':>12s} {'max chi2/chi0':>13s} {'gain err':>9s} "
        f"{'max rel diff':>12s}"
    )
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        print(
            f"{r['set']:3s} {r['n_ch']:3d} {r['solver']:17s} {_fmt_time(r['time'])} {r['it_med']:8.1f} "
            f"{r['it_max']:8d} {r['conv']:5.2f} {'-' if r['crit'] is None else format(r['crit'], '8.1e'):>8s} "
            f"{r['chi0']:12.6e} {r['chisq']:12.6e} "
            f"{r['chisq_max_ratio']:13.6f} {r['err']:9.3e} {r['reldiff']:12.3e}"
        )
    print()
    print("iterations: nonred = accepted Gauss-Newton steps; hera_cal omnical = last iteration with a chi^2")
    print("improvement (checked every 4th step); hera_cal lincal = linsolve iterations.")
    print("conv: fraction of channels meeting tol (nonred: its own criterion; hera_cal: meta['conv_crit'] <= tol);")
    print("crit med: median of hera_cal's final meta['conv_crit'] (relative L2 change of the solution).")
    print("wall s for hera_cal includes building its solver (equation parsing) and the run.")
    return 0


def _print_speed_ratios(res_a, res_b, n_a, n_b) -> None:
    """Wall-time ratios hera_cal / nonred on the same channels (and per channel, per iteration)."""
    print()
    ta = res_a["nonred lincal"]["time"]
    print(f"load average {os.getloadavg()[0]:.1f}")
    print(
        f"speed ratio hera_cal omnical / nonred lincal, same {n_a} channels: "
        f"{res_a['hera_cal omnical']['time'] / ta:.1f}x"
    )
    if res_b is None:
        return
    tb, th = res_b["nonred lincal"]["time"], res_b["hera_cal lincal"]["time"]
    it_n = float(np.sum(res_b["nonred lincal"]["n_iter"]))
    it_h = float(np.sum(res_b["hera_cal lincal"]["n_iter"]))
    print(
        f"speed ratio hera_cal lincal / nonred lincal, same {n_b} channels (same run): {th / tb:.0f}x "
        f"(goal >= 500x at the 6x cutoff); hera_cal {th / n_b:.2f} s per channel"
    )
    print(
        f"  per channel against nonred's {n_a}-channel run ({ta / n_a * 1e3:.1f} ms per channel): "
        f"{(th / n_b) / (ta / n_a):.0f}x; per iteration ({it_h:.0f} hera_cal, {it_n:.0f} nonred on these "
        f"channels): {(th / max(it_h, 1)) / (tb / max(it_n, 1)):.0f}x"
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=DEFAULT_DATA)
    p.add_argument("--hex-num", type=int, default=11)
    p.add_argument("--sep", type=float, default=14.6)
    p.add_argument("--cutoff", type=float, default=6.0)
    p.add_argument("--tol", type=float, default=1e-10)
    p.add_argument("--nonred-maxiter", type=int, default=100)
    p.add_argument("--omni-channels", default="all", help="'all', 'a:b' or comma list (default all)")
    p.add_argument("--omni-maxiter", type=int, default=500)
    p.add_argument("--lincal-channels", default="0,50,99", help="channels for hera_cal's slow lincal (default 0,50,99)")
    p.add_argument("--lincal-maxiter", type=int, default=10, help="0 skips hera_cal lincal")
    args = p.parse_args(argv)
    if not args.data.exists():
        print(f"data file {args.data} not found; run the pipeline's simulation first.")
        return 0
    return compare(args)


if __name__ == "__main__":
    sys.exit(main())

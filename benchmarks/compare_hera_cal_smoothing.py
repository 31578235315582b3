"""Compare nonred.calibrate.smoothing / nonred.analyse.delay_filter with hera_cal and hera_filters.

Runs in a separate environment that has both (hera_cal is not a dependency of nonred)::

    python3 -m venv /work/side_hc && /work/side_hc/bin/pip install hera-calibration xarray
    OPENBLAS_NUM_THREADS=1 PYTHONPATH=src /work/side_hc/bin/python benchmarks/compare_hera_cal_smoothing.py

Cases: random smooth gains plus noise for 320 antennas, 100 channels
140-160 MHz, smoothed over frequency by hera_cal ``smooth_cal.filter_1d``
(mode ``dpss_leastsq``) and by :func:`nonred.calibrate.smoothing.smooth_gains_freq`;
a 2-h waterfall smoothed over time by hera_cal ``smooth_cal.time_filter``
(one mirror) and :func:`nonred.calibrate.smoothing.smooth_gains_time`; a few baselines
filtered by hera_filters ``dspec.dayenu_filter`` and
:func:`nonred.analyse.delay_filter.dayenu_filter`. Prints the maximum relative
difference and the timings.
"""

from __future__ import annotations

import time

import numpy as np
from hera_cal import smooth_cal
from hera_filters import dspec

from nonred.analyse.delay_filter import dayenu_filter, filter_half_width
from nonred.calibrate.smoothing import dpss_basis, smooth_gains_freq, smooth_gains_time

FREQS = np.linspace(140e6, 160e6, 101)[:-1]
N_ANT = 320


def _best(fn, repeat: int = 5) -> tuple[float, object]:
    """Best wall time (s) of ``repeat`` calls, and the last result."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _gains(rng: np.random.Generator, n_time: int = 1) -> np.ndarray:
    """Smooth random gains (amplitude ripple < 100 ns, delays of tens of ns) plus 1e-3 noise, (n_time, freq, ant)."""
    x = (FREQS - FREQS.mean()) / 10e6
    amp = 1 + sum(
        rng.normal(0, 0.05, N_ANT) * np.cos(np.pi * k * x[:, None] / 2 + rng.uniform(0, 6, N_ANT)) for k in range(3)
    )
    tau = rng.normal(0, 30e-9, N_ANT)
    g = amp * np.exp(1j * rng.uniform(0, 2 * np.pi, N_ANT) + 2j * np.pi * np.outer(FREQS, tau))
    noise = rng.normal(size=(n_time, *g.shape)) + 1j * rng.normal(size=(n_time, *g.shape))
    return g[None] + 1e-3 * noise / np.sqrt(2)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def compare_freq(freq_scale_mhz: float, cutoff: float) -> None:
    """hera_cal filter_1d (dpss_leastsq) against smooth_gains_freq, one antenna at a time against all at once."""
    g = _gains(np.random.default_rng(1))[0]
    wgts = np.ones((1, FREQS.size))
    cache: dict = {}

    def hera():
        return np.array(
            [
                smooth_cal.filter_1d(
                    g[None, :, a],
                    wgts,
                    FREQS,
                    filter_scale=freq_scale_mhz,
                    mode="dpss_leastsq",
                    tol=1e-9,
                    eigenval_cutoff=[cutoff],
                    cache=cache,
                )[0][0]
                for a in range(N_ANT)
            ]
        ).T

    t_hera, g_hera = _best(hera, repeat=2)
    opts = {"freq_scale_mhz": freq_scale_mhz, "eigenval_cutoff": cutoff}
    t_ours, ours = _best(lambda: smooth_gains_freq(g, FREQS, **opts))
    # hera_filters 0.1.7 keeps one mode fewer than have eigenvalue > cutoff: match it for a like-for-like figure
    lam = dpss_basis(FREQS, **opts)[1]
    matched = smooth_gains_freq(
        g, FREQS, freq_scale_mhz=freq_scale_mhz, eigenval_cutoff=float(np.sqrt(lam[-1] * lam[-2]))
    )
    print(
        f"freq {freq_scale_mhz:g} MHz, cutoff {cutoff:g}: K ours {ours.n_modes}, hera {ours.n_modes - 1}; "
        f"max rel diff {_rel(ours.gain, g_hera):.2e} (same K: {_rel(matched.gain, g_hera):.2e}); "
        f"time hera {t_hera * 1e3:.0f} ms, ours {t_ours * 1e3:.1f} ms ({N_ANT} ants x {FREQS.size} chans)"
    )


def compare_time(fwhm_s: float) -> None:
    """hera_cal time_filter (one mirror) against smooth_gains_time on a 2-h, 60-sample waterfall."""
    times_s = np.arange(60) * 120.0
    jd = 2459000.0 + times_s / 86400.0
    g = _gains(np.random.default_rng(2), n_time=times_s.size)  # (time, freq, ant)
    w = np.ones(g.shape[:2])

    def hera():
        return np.stack(
            [smooth_cal.time_filter(g[:, :, a], w, jd, filter_scale=fwhm_s, nMirrors=1) for a in range(N_ANT)], -1
        )

    t_hera, g_hera = _best(hera, repeat=2)
    t_ours, ours = _best(lambda: smooth_gains_time(g, times_s, fwhm_s=fwhm_s))
    print(
        f"time FWHM {fwhm_s:g} s: max rel diff {_rel(ours, g_hera):.2e}; time hera {t_hera * 1e3:.0f} ms, "
        f"ours {t_ours * 1e3:.1f} ms ({times_s.size} times x {FREQS.size} chans x {N_ANT} ants)"
    )


def compare_dayenu(tol: float, standoff_ns: float) -> None:
    """hera_filters dayenu_filter against ours on a few baselines of white noise plus a smooth foreground."""
    rng = np.random.default_rng(3)
    lengths = np.array([14.6, 29.2, 43.8, 100.0, 250.0])
    fg = (FREQS / 150e6)[:, None] ** -2.5 * np.exp(2j * np.pi * np.outer(FREQS, 0.5 * lengths / 3e8))
    vis = 100 * fg + rng.normal(size=fg.shape) + 1j * rng.normal(size=fg.shape)
    widths = filter_half_width(lengths, horizon=1.0, standoff_ns=standoff_ns)

    def hera():
        out = np.empty_like(vis)
        for b, w in enumerate(widths):
            res, _ = dspec.dayenu_filter(
                FREQS, vis[None, :, b], np.ones((1, FREQS.size)), [1], [0.0], [w], [tol], cache={}
            )
            out[:, b] = res[0]
        return out

    t_hera, v_hera = _best(hera, repeat=2)
    t_ours, ours = _best(lambda: dayenu_filter(vis, FREQS, lengths, horizon=1.0, standoff_ns=standoff_ns, tol=tol))
    fg_left = np.sum(np.abs(dayenu_filter(fg, FREQS, lengths, horizon=1.0, standoff_ns=standoff_ns, tol=tol)) ** 2)
    print(
        f"dayenu tol {tol:g}, standoff {standoff_ns:g} ns: max rel diff {_rel(ours, v_hera):.2e} "
        f"(of the filtered output; foreground power left {fg_left / np.sum(np.abs(fg) ** 2):.1e}); "
        f"time hera {t_hera * 1e3:.1f} ms, ours {t_ours * 1e3:.1f} ms ({lengths.size} baselines)"
    )


def main() -> None:
    compare_freq(10.0, 1e-9)
    compare_freq(30.0, 1e-12)
    compare_time(1800.0)
    compare_dayenu(1e-9, 15.0)
    compare_dayenu(1e-9, 150.0)


if __name__ == "__main__":
    main()

"""Figure 5: the fiducial 21 cm signal on the cylindrical (k_perp, k_par) plane."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from nonred.analyse.signal import signal_power_at
from nonred.report.plots.style import new_figure

__all__ = ["fig05_signal"]


def _check_axis(values, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size < 2:
        raise ValueError(f"{name} must be a 1-D array of at least 2 wavenumbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be finite and non-negative (h/Mpc)")
    if np.any(np.diff(arr) <= 0):
        raise ValueError(f"{name} must be strictly increasing")
    return arr


def fig05_signal(
    signal: xr.Dataset,
    *,
    kperp,
    kpar,
    vmin: float | None = None,
    vmax: float | None = None,
    width: float = 6.5,
    height: float = 3.0,
) -> Figure:
    """The 21 cm power spectrum as the pipeline sees it (paper Fig. 5).

    The left panel shows ``P(k)`` at ``k = sqrt(k_par^2 + k_perp^2)``
    (statistically isotropic signal) on the grid of a cylindrical power
    spectrum, with a logarithmic colour scale; the right panel shows the
    spherically averaged ``Delta^2(k)`` that it comes from: the tabulated
    shells as points, and as a line the log-log interpolation (solid) and
    extrapolation (dashed) of :func:`nonred.analyse.signal.signal_power_at` over
    the ``|k|`` range of the left panel.

    Parameters
    ----------
    signal : xarray.Dataset
        From :func:`nonred.analyse.signal.signal_dataset` or
        :func:`nonred.analyse.signal.read_signal_table` (``k`` in h/Mpc,
        ``delta2`` in mK^2, ``power`` in mK^2 (Mpc/h)^3).
    kperp, kpar : 1-D array_like
        Bin centres in h/Mpc, non-negative and increasing (those of a
        power-spectrum file). A cell with ``k = 0`` is left blank.
    vmin, vmax : float, optional
        Colour limits in mK^2 (Mpc/h)^3; default the range of the panel.
    width, height : float, optional
        Figure size, inches.

    Returns
    -------
    matplotlib.figure.Figure
    """
    kperp = _check_axis(kperp, "kperp")
    kpar = _check_axis(kpar, "kpar")
    kk = np.hypot(kperp[None, :], kpar[:, None])  # (kpar, kperp)
    power = np.full(kk.shape, np.nan)
    nonzero = kk > 0
    power[nonzero] = signal_power_at(signal, kk[nonzero])

    fig, (ax, ax_d) = new_figure(width=width, height=height, ncols=2, gridspec_kw={"width_ratios": [1.6, 1.0]})
    norm = LogNorm(
        vmin=vmin if vmin is not None else np.nanmin(power), vmax=vmax if vmax is not None else np.nanmax(power)
    )
    mesh = ax.pcolormesh(kperp, kpar, power, shading="nearest", norm=norm, cmap="viridis", rasterized=True)
    cbar = fig.colorbar(mesh, ax=ax)
    cbar.set_label(r"$P_{21}(k)$ [mK$^2$ ($h^{-1}$Mpc)$^3$]")
    ax.set_xlabel(r"$k_\perp$ [$h$/Mpc]")
    ax.set_ylabel(r"$k_\parallel$ [$h$/Mpc]")
    z = signal.attrs.get("redshift")
    ax.set_title(r"21 cm signal" + (f", $z = {float(z):g}$" if z is not None else ""))

    k_tab = signal["k"].values
    d2_tab = signal["delta2"].values
    k_lo = min(k_tab[0], kk[nonzero].min())
    k_hi = max(k_tab[-1], kk.max())
    k_line = np.geomspace(k_lo, k_hi, 300)
    d2_line = signal_power_at(signal, k_line) * k_line**3 / (2 * np.pi**2)
    inside = (k_line >= k_tab[0]) & (k_line <= k_tab[-1])
    ax_d.plot(k_line[inside], d2_line[inside], "-", color="C0", lw=1, label="log-log interpolation")
    ax_d.plot(np.where(inside, np.nan, k_line), d2_line, "--", color="C0", lw=1, label="extrapolation")
    ax_d.plot(k_tab, d2_tab, "o", color="C1", ms=2.5, label="21cmFAST shells")
    ax_d.set_xscale("log")
    ax_d.set_yscale("log")
    ax_d.set_xlabel(r"$k$ [$h$/Mpc]")
    ax_d.set_ylabel(r"$\Delta^2_{21}(k)$ [mK$^2$]")
    ax_d.legend(loc="lower right", frameon=False, fontsize=7)
    xhi = signal.attrs.get("neutral_fraction")
    if xhi is not None:
        ax_d.set_title(rf"$\bar{{x}}_{{\rm HI}} = {float(xhi):.2f}$")
    return fig

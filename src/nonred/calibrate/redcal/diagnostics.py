"""Diagnostics of gain solutions: relative errors, their delay spectrum, the plotted antenna."""

from __future__ import annotations

import numpy as np
from scipy.signal import windows


def relative_gain_error(gain, gain_true) -> np.ndarray:
    """Complex relative gain error ``gain / gain_true - 1``."""
    g = np.asarray(gain, dtype=np.complex128)
    gt = np.asarray(gain_true, dtype=np.complex128)
    if g.shape != gt.shape:
        raise ValueError(f"gain {g.shape} and gain_true {gt.shape} differ in shape")
    if np.any(gt == 0):
        raise ValueError("gain_true contains zeros")
    return g / gt - 1.0


def gain_error_delay_fraction(
    gain, gain_true, freqs, *, delay_min: float = 200e-9, taper: str | None = "blackmanharris"
) -> np.ndarray:
    """Fraction of the relative gain error's power at high delay, per antenna.

    The complex relative error ``gain / gain_true - 1`` of each antenna is
    multiplied by the taper (``scipy.signal.windows.get_window(taper, n,
    fftbins=False)``; ``None`` for none), Fourier transformed over frequency
    and the power ``|.|^2`` summed over delays ``|tau| > delay_min`` divided
    by the power at all delays. Nothing else is removed (no mean, no fit),
    so a constant error contributes at low delay only (through the taper's
    kernel).

    Parameters
    ----------
    gain, gain_true : array_like, shape (n_freq, n_ant)
    freqs : array_like, shape (n_freq,)
        Evenly spaced frequencies, Hz.
    delay_min : float
        Delay threshold, s.
    taper : str or None

    Returns
    -------
    ndarray, shape (n_ant,)
        NaN for an antenna whose error is exactly zero.
    """
    err = relative_gain_error(gain, gain_true)
    if err.ndim == 1:
        err = err[:, None]
    f = np.asarray(freqs, dtype=float)
    if f.ndim != 1 or f.size != err.shape[0] or f.size < 2:
        raise ValueError(f"freqs must have shape (n_freq={err.shape[0]},) with n_freq >= 2")
    df = np.diff(f)
    if not np.allclose(df, df[0], rtol=1e-6, atol=0.0) or df[0] == 0:
        raise ValueError("freqs must be evenly spaced")
    if taper is not None:
        err = err * windows.get_window(taper, f.size, fftbins=False)[:, None]
    power = np.abs(np.fft.fft(err, axis=0)) ** 2
    delay = np.fft.fftfreq(f.size, d=abs(df[0]))
    high = power[np.abs(delay) > delay_min].sum(axis=0)
    total = power.sum(axis=0)
    return np.divide(high, total, out=np.full(total.shape, np.nan), where=total > 0)


def northwest_antenna(antpos) -> int:
    """Index of the antenna in the array's north-west corner.

    The antenna maximising ``north - east`` (the projection onto the NW
    direction); ties are broken by the lower index. For HERA's hexagon this
    is the west end of the northernmost row.
    """
    pos = np.asarray(antpos, dtype=float)
    if pos.ndim != 2 or pos.shape[1] < 2 or pos.shape[0] == 0:
        raise ValueError(f"antpos must have shape (n_ant, 2 or 3), got {pos.shape}")
    score = np.round(pos[:, 1] - pos[:, 0], 9)
    return int(np.argmax(score))

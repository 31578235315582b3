"""Delay-spectrum power spectra (Orosz et al. 2019, Sec. 2.4, Eq. 14-15).

Each calibrated visibility spectrum is tapered, Fourier transformed along
frequency into a *delay spectrum*, squared, and converted to cosmological
units with the delay-spectrum approximation::

    P(k_perp, k_par) = (c^2 / (2 k_B nu0^2))^2 * X^2 Y / (Omega_pp B_pp) * |V~(tau)|^2

where ``X`` (comoving Mpc/h per radian) and ``Y`` (comoving Mpc/h per Hz)
map angles and frequencies at the band centre ``nu0`` to comoving
distances, ``Omega_pp`` is the integral of the squared power beam over the
sky and ``B_pp`` the integral of the squared frequency taper. The powers
of all baselines sharing a length are averaged (one ``k_perp`` bin per
length) and positive and negative delays are folded together.

Conventions
-----------
* Frequencies are in Hz on a uniform grid, visibilities in Jy, delays in s.
* The delay transform uses the paper's sign,
  ``V~(tau) = integral dnu exp(+2 pi i nu tau) V(nu)``, so that a term
  ``exp(-2 pi i nu tau0)`` (a source at geometric delay ``tau0`` in the
  visibility convention of docs/design.md) peaks at ``tau = +tau0``.
* Wavenumbers are in h/Mpc and powers in mK^2 (Mpc/h)^3. The cosmology is
  an astropy realisation, Planck 2018 (``astropy.cosmology.Planck18``)
  unless another one is passed; ``h`` is taken from it.
* The 21 cm rest frequency is 1420.405751768 MHz and ``z = nu21/nu0 - 1``.
"""

from __future__ import annotations

from typing import Any

import astropy.constants as const
import astropy.cosmology
import astropy.units as u
import numpy as np
import scipy.signal
import scipy.sparse as sp
import xarray as xr

__all__ = [
    "NU21",
    "resolve_cosmology",
    "channel_width",
    "taper_window",
    "delay_transform",
    "cosmo_factors",
    "k_parallel",
    "k_perp",
    "horizon_kpar",
    "power_scalar",
    "noise_power",
    "length_bins",
    "cylindrical_power",
    "fold_delays",
]

#: Rest frequency of the 21 cm hyperfine line, Hz.
NU21 = 1420.405751768e6

#: Relative tolerance on the uniformity of the frequency grid.
_GRID_RTOL = 1.0e-6

#: Baselines transformed at once in :func:`cylindrical_power` (bounds memory).
_CHUNK = 4096


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------
def resolve_cosmology(cosmology: Any = None) -> astropy.cosmology.Cosmology:
    """Turn ``None``, a realisation name or a cosmology object into a cosmology.

    Parameters
    ----------
    cosmology : None, str or astropy.cosmology.Cosmology
        ``None`` gives ``Planck18``; a string must name one of astropy's
        built-in realisations (``"Planck18"``, ``"WMAP9"``, ...).

    Returns
    -------
    astropy.cosmology.Cosmology
    """
    if cosmology is None:
        return astropy.cosmology.Planck18
    if isinstance(cosmology, astropy.cosmology.Cosmology):
        return cosmology
    if isinstance(cosmology, str):
        available = astropy.cosmology.realizations.available
        if cosmology not in available:
            raise ValueError(f"unknown cosmology {cosmology!r}; astropy provides {', '.join(available)}")
        return getattr(astropy.cosmology, cosmology)
    raise TypeError(f"cosmology must be None, a realisation name or an astropy Cosmology, got {type(cosmology)!r}")


def _check_freqs(freqs: np.ndarray) -> np.ndarray:
    freqs = np.asarray(freqs, dtype=float)
    if freqs.ndim != 1 or freqs.size < 2:
        raise ValueError(f"freqs must be a 1-D array of at least 2 channels, got shape {freqs.shape}")
    if not np.all(np.isfinite(freqs)) or np.any(freqs <= 0):
        raise ValueError("freqs must be finite and positive (Hz)")
    steps = np.diff(freqs)
    if np.any(steps <= 0):
        raise ValueError("freqs must increase strictly")
    if np.ptp(steps) > _GRID_RTOL * np.mean(steps):
        raise ValueError("freqs must be uniformly spaced for the delay transform")
    return freqs


def channel_width(freqs: np.ndarray) -> float:
    """Spacing of a uniform frequency grid, Hz (checks uniformity)."""
    freqs = _check_freqs(freqs)
    return float((freqs[-1] - freqs[0]) / (freqs.size - 1))


def _freq_center(freqs: np.ndarray) -> float:
    # Band centre: the mid-point of the uniform grid (equal to its mean).
    return float(0.5 * (freqs[0] + freqs[-1]))


def taper_window(taper: str | tuple | None, n_freq: int) -> np.ndarray:
    """The frequency taper as a *symmetric* window of ``n_freq`` samples.

    Parameters
    ----------
    taper : str, tuple or None
        Any window accepted by :func:`scipy.signal.windows.get_window`
        (e.g. ``"blackmanharris"``); ``"blackmanharris2"`` is the square of
        the Blackman-Harris window; ``None`` or ``"none"`` gives no taper
        (all ones).
    n_freq : int

    Returns
    -------
    ndarray, shape (n_freq,)

    Notes
    -----
    The symmetric form (``fftbins=False``) is used: the first and last
    channels get the same weight and the taper is centred on the band
    centre. Its main lobe is ``4 n/(n-1)`` delay bins wide each side for
    the 4-term Blackman-Harris window, i.e. a hair over 4 bins.
    """
    if taper is None or (isinstance(taper, str) and taper.lower() == "none"):
        return np.ones(n_freq)
    if isinstance(taper, str) and taper.lower() == "blackmanharris2":
        # The square of the 4-term Blackman-Harris window: twice the main
        # lobe, but far sidelobes some 8 decades lower in power, so that
        # taper leakage no longer hides the EoR window (see README).
        return taper_window("blackmanharris", n_freq) ** 2
    try:
        return np.asarray(scipy.signal.windows.get_window(taper, n_freq, fftbins=False), dtype=float)
    except ValueError as exc:
        raise ValueError(f"unknown taper {taper!r}: {exc}") from exc


def _taper_name(taper: str | tuple | None) -> str:
    if taper is None:
        return "none"
    return taper if isinstance(taper, str) else repr(taper)


# --------------------------------------------------------------------------
# Delay transform
# --------------------------------------------------------------------------
def _delay_transform_raw(vis: np.ndarray, freqs: np.ndarray, window: np.ndarray) -> np.ndarray:
    """Tapered transform with +i sign, times the channel width (no shift)."""
    n = freqs.size
    dnu = (freqs[-1] - freqs[0]) / (n - 1)
    # sum_n w_n V_n exp(+2 pi i nu_n tau_k) dnu with nu_n = nu_first + n dnu
    # and tau_k = k / (n dnu): exp(2 pi i nu_first tau_k) * n * ifft(w V).
    vt = np.fft.ifft(window[:, None] * vis, axis=0)
    delays = np.fft.fftfreq(n, d=dnu)
    phase = np.exp(2j * np.pi * freqs[0] * delays)
    vt *= (n * dnu) * phase[:, None]
    return vt


def delay_transform(
    vis: np.ndarray,
    freqs: np.ndarray,
    *,
    taper: str | tuple | None = "blackmanharris",
) -> tuple[np.ndarray, np.ndarray]:
    """Delay spectrum of visibilities along frequency.

    Approximates ``V~(tau) = integral dnu exp(+2 pi i nu tau) w(nu) V(nu)``
    by the tapered discrete sum over the channels times the channel width,
    evaluated at the ``n_freq`` DFT delays ``k / (n_freq dnu)``.

    Parameters
    ----------
    vis : array_like, shape (n_freq,) or (n_freq, n_bl)
        Visibilities, Jy; axis 0 is frequency.
    freqs : array_like, shape (n_freq,)
        Uniformly spaced channel frequencies, Hz.
    taper : str, tuple or None, optional
        Window name for :func:`scipy.signal.windows.get_window`, used in
        its symmetric form (see :func:`taper_window`). Default
        Blackman-Harris, as in the paper.

    Returns
    -------
    delays : ndarray, shape (n_freq,)
        Delays in s, increasing (fftshifted; zero at index ``n_freq // 2``).
    vt : ndarray, shape (n_freq, n_bl) (or (n_freq,) for 1-D input)
        Delay-transformed visibilities, Jy Hz, in the order of ``delays``.
    """
    freqs = _check_freqs(freqs)
    vis = np.asarray(vis)
    squeeze = vis.ndim == 1
    if squeeze:
        vis = vis[:, None]
    if vis.ndim != 2 or vis.shape[0] != freqs.size:
        raise ValueError(f"vis must have shape (n_freq={freqs.size}, n_bl), got {vis.shape}")
    window = taper_window(taper, freqs.size)
    vt = _delay_transform_raw(vis.astype(complex, copy=False), freqs, window)
    delays = np.fft.fftshift(np.fft.fftfreq(freqs.size, d=channel_width(freqs)))
    vt = np.fft.fftshift(vt, axes=0)
    return delays, (vt[:, 0] if squeeze else vt)


# --------------------------------------------------------------------------
# Cosmology
# --------------------------------------------------------------------------
def cosmo_factors(freq_center: float, *, cosmology: Any = None) -> dict[str, float]:
    """Conversion factors from interferometric to comoving coordinates.

    Parameters
    ----------
    freq_center : float
        Observed frequency of the 21 cm line at the band centre, Hz.
    cosmology : None, str or astropy Cosmology, optional
        Default Planck18.

    Returns
    -------
    dict
        ``z`` (redshift), ``h``, ``X`` (Mpc/h per radian: the comoving
        transverse distance D_M), ``Y`` (Mpc/h per Hz:
        ``c (1+z)^2 / (H(z) nu21)``), ``X2Y`` (``X^2 Y`` in
        (Mpc/h)^3 / (sr Hz)), and ``cosmology`` (its name), all plain floats
        but the name.
    """
    cosmo = resolve_cosmology(cosmology)
    freq_center = float(freq_center)
    if not np.isfinite(freq_center) or not 0 < freq_center < NU21:
        raise ValueError(f"freq_center must be between 0 and {NU21:.6e} Hz (z > 0), got {freq_center!r}")
    z = NU21 / freq_center - 1.0
    h = float(cosmo.h)
    mpc_h = u.def_unit("Mpc_h", u.Mpc / h)  # Mpc/h as a length unit
    x = cosmo.comoving_transverse_distance(z).to(mpc_h) / u.rad
    y = (const.c * (1 + z) ** 2 / (cosmo.H(z) * NU21 * u.Hz)).to(mpc_h / u.Hz)
    x2y = (x**2 * y).to(mpc_h**3 / (u.sr * u.Hz), equivalencies=u.dimensionless_angles())
    return {
        "z": float(z),
        "h": h,
        "X": float(x.to_value(mpc_h / u.rad)),
        "Y": float(y.to_value(mpc_h / u.Hz)),
        "X2Y": float(x2y.value),
        "cosmology": str(cosmo.name),
    }


def k_parallel(delays: np.ndarray, freq_center: float, *, cosmology: Any = None) -> np.ndarray:
    """Line-of-sight wavenumber of a delay, ``k_par = 2 pi tau / Y`` (h/Mpc).

    Parameters
    ----------
    delays : array_like
        Delays, s (the sign is kept).
    freq_center : float
        Band centre, Hz.
    cosmology : optional
        See :func:`cosmo_factors`.
    """
    y = cosmo_factors(freq_center, cosmology=cosmology)["Y"]
    return 2 * np.pi * np.asarray(delays, dtype=float) / y


def k_perp(bl_length: np.ndarray, freq_center: float, *, cosmology: Any = None) -> np.ndarray:
    """Transverse wavenumber of a baseline, ``2 pi |b| nu0 / (c X)`` (h/Mpc).

    Parameters
    ----------
    bl_length : array_like
        Baseline lengths, m.
    freq_center : float
        Band centre ``nu0``, Hz (the baseline in wavelengths is taken there).
    cosmology : optional
        See :func:`cosmo_factors`.
    """
    x = cosmo_factors(freq_center, cosmology=cosmology)["X"]
    c = const.c.to_value(u.m / u.s)
    return 2 * np.pi * np.abs(np.asarray(bl_length, dtype=float)) * float(freq_center) / (c * x)


def horizon_kpar(bl_length: np.ndarray, freq_center: float, *, cosmology: Any = None) -> np.ndarray:
    """``k_par`` of the horizon delay ``|b|/c`` of a baseline (h/Mpc).

    Parameters
    ----------
    bl_length : array_like
        Baseline lengths, m.
    freq_center : float
        Band centre, Hz (sets ``Y``).
    cosmology : optional
        See :func:`cosmo_factors`.
    """
    c = const.c.to_value(u.m / u.s)
    return k_parallel(np.abs(np.asarray(bl_length, dtype=float)) / c, freq_center, cosmology=cosmology)


def power_scalar(
    freqs: np.ndarray,
    *,
    omega_pp: float,
    taper: str | tuple | None = "blackmanharris",
    cosmology: Any = None,
) -> float:
    """Factor turning ``|V~|^2`` (Jy Hz)^2 into power, mK^2 (Mpc/h)^3.

    The scalar is ``(c^2 / (2 k_B nu0^2))^2 X^2 Y / (Omega_pp B_pp)`` with
    ``nu0`` the band centre, ``B_pp = sum_n w_n^2 dnu`` the integral of the
    squared taper over the band and ``Omega_pp`` the integral of the squared
    power beam. The first factor is the Rayleigh-Jeans conversion of a
    specific intensity to a brightness temperature (1 Jy = 1e-26 W m^-2
    Hz^-1), so that a delay spectrum in Jy Hz gives mK^2 (Mpc/h)^3. The
    whole calculation is carried with astropy units.

    Parameters
    ----------
    freqs : array_like, shape (n_freq,)
        Uniform channel frequencies, Hz.
    omega_pp : float
        ``integral dOmega B(r)^2`` of the nominal power beam, sr.
    taper : str, tuple or None, optional
        The taper used in :func:`delay_transform`.
    cosmology : None, str or astropy Cosmology, optional
        Default Planck18.

    Returns
    -------
    float
        In mK^2 (Mpc/h)^3 / (Jy Hz)^2.
    """
    freqs = _check_freqs(freqs)
    omega_pp = float(omega_pp)
    if not np.isfinite(omega_pp) or omega_pp <= 0:
        raise ValueError(f"omega_pp must be a positive solid angle in sr, got {omega_pp!r}")
    nu0 = _freq_center(freqs) * u.Hz
    fac = cosmo_factors(nu0.value, cosmology=cosmology)
    mpc_h = u.def_unit("Mpc_h", u.Mpc / fac["h"])
    x2y = fac["X2Y"] * mpc_h**3 / (u.sr * u.Hz)
    window = taper_window(taper, freqs.size)
    b_pp = float(np.sum(window**2)) * channel_width(freqs) * u.Hz
    # K per (Jy/sr): Rayleigh-Jeans.
    rj = (const.c**2 / (2 * const.k_B * nu0**2)).to(u.mK * u.sr / u.Jy, equivalencies=u.dimensionless_angles())
    scalar = rj**2 * x2y / (omega_pp * u.sr * b_pp)
    return float(scalar.to_value(u.mK**2 * mpc_h**3 / (u.Jy * u.Hz) ** 2))


def noise_power(
    noise_std: float | np.ndarray,
    *,
    freqs: np.ndarray,
    omega_pp: float,
    taper: str | tuple | None = "blackmanharris",
    cosmology: Any = None,
) -> float:
    """Expected power of white thermal noise, mK^2 (Mpc/h)^3.

    For noise ``n_m = N_m (a + i b)`` (``a, b`` independent standard
    normals, ``N`` the rms of each real component, the convention of
    :mod:`nonred.instrument.noise`) independent between channels, the delay transform
    of :func:`delay_transform` has, at every delay,
    ``E|n~|^2 = dnu^2 sum_m w_m^2 E|n_m|^2 = 2 dnu^2 sum_m w_m^2 N_m^2``;
    this times :func:`power_scalar` is the expected value of each cell of
    :func:`cylindrical_power` for pure-noise visibilities (averaging over
    baselines and folding +-delay keep the expectation). For a constant
    ``N`` it is ``2 N^2 dnu (c^2 / (2 k_B nu0^2))^2 X^2 Y / Omega_pp``,
    independent of the taper.

    Parameters
    ----------
    noise_std : float or array_like, shape (n_freq,)
        ``N`` of the visibilities that are transformed, Jy (of the
        calibrated data, if those are transformed), one value or one per
        channel.
    freqs : array_like, shape (n_freq,)
        Uniform channel frequencies, Hz.
    omega_pp : float
        ``integral dOmega B^2`` of the nominal power beam, sr.
    taper : str, tuple or None, optional
        The taper of the delay transform (default Blackman-Harris).
    cosmology : None, str or astropy Cosmology, optional
        Default Planck18.

    Returns
    -------
    float
        The expected noise power per cell (before subtracting any bias).
    """
    freqs = _check_freqs(freqs)
    std = np.asarray(noise_std, dtype=float)
    if std.ndim > 1 or (std.ndim == 1 and std.shape != freqs.shape):
        raise ValueError(f"noise_std must be a scalar or have shape ({freqs.size},), got {std.shape}")
    if not (np.all(np.isfinite(std)) and np.all(std >= 0)):
        raise ValueError("noise_std must be finite and non-negative")
    window = taper_window(taper, freqs.size)
    dnu = channel_width(freqs)
    expected_vt2 = 2.0 * dnu**2 * float(np.sum(window**2 * np.broadcast_to(std, freqs.shape) ** 2))
    return expected_vt2 * power_scalar(freqs, omega_pp=omega_pp, taper=taper, cosmology=cosmology)


def _b_pp(freqs: np.ndarray, taper: str | tuple | None) -> float:
    return float(np.sum(taper_window(taper, freqs.size) ** 2)) * channel_width(freqs)


# --------------------------------------------------------------------------
# Cylindrical power spectrum
# --------------------------------------------------------------------------
def length_bins(bl_length: np.ndarray, *, length_decimals: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Group baselines by length.

    Two baselines share a bin when their lengths are connected by a chain of
    gaps no larger than ``10**-length_decimals`` m (sorted-gap clustering,
    which unlike rounding never splits equal lengths that straddle a
    rounding boundary).

    Parameters
    ----------
    bl_length : array_like, shape (n_bl,)
        Baseline lengths, m (must be positive).
    length_decimals : int, optional
        Matching tolerance ``10**-length_decimals`` m; default 6 (1 um,
        i.e. ~1e-8 of the HERA baselines' lengths, far below the smallest
        difference between distinct lattice lengths).

    Returns
    -------
    bin_index : ndarray of int, shape (n_bl,)
        Index of each baseline's bin; bins are ordered by increasing length.
    bin_length : ndarray, shape (n_bin,)
        Mean length of each bin's baselines, m.
    """
    lengths = np.asarray(bl_length, dtype=float)
    if lengths.ndim != 1 or lengths.size == 0:
        raise ValueError(f"bl_length must be a non-empty 1-D array, got shape {lengths.shape}")
    if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise ValueError("bl_length must be finite and positive (auto-correlations have no k_perp)")
    tol = 10.0 ** (-int(length_decimals))
    order = np.argsort(lengths, kind="stable")
    srt = lengths[order]
    new_bin = np.concatenate([[0], (np.diff(srt) > tol).astype(int)])
    sorted_bin = np.cumsum(new_bin)
    bin_index = np.empty_like(sorted_bin)
    bin_index[order] = sorted_bin
    n_bin = int(sorted_bin[-1]) + 1
    counts = np.bincount(bin_index, minlength=n_bin)
    bin_length = np.bincount(bin_index, weights=lengths, minlength=n_bin) / counts
    return bin_index, bin_length


def fold_delays(power: np.ndarray) -> np.ndarray:
    """Average the powers at ``+tau`` and ``-tau`` along the last axis (unshifted DFT order, ``n`` delays).

    Index ``m`` is the delay ``m / (n dnu)`` for ``m < n/2`` and ``-(n - m) / (n dnu)`` beyond; the result has
    ``n // 2 + 1`` entries, ``|tau| = 0 .. n//2`` bins (``tau = 0`` once; for even ``n`` the most negative
    delay, which has no positive partner, alone at ``n/2``).
    """
    p = np.asarray(power, dtype=float)
    n = p.shape[-1]
    n_pos = n // 2 + 1
    folded = np.empty(p.shape[:-1] + (n_pos,))
    folded[..., 0] = p[..., 0]
    for m in range(1, n_pos):
        neg = n - m
        folded[..., m] = 0.5 * (p[..., m] + p[..., neg]) if neg != m else p[..., m]
    return folded


def cylindrical_power(
    vis: np.ndarray,
    freqs: np.ndarray,
    bl_length: np.ndarray,
    *,
    omega_pp: float,
    taper: str | tuple | None = "blackmanharris",
    cosmology: Any = None,
    length_decimals: int = 6,
    chunk: int = _CHUNK,
) -> xr.Dataset:
    """Cylindrically binned delay power spectrum.

    Every baseline's delay spectrum is squared and scaled to
    mK^2 (Mpc/h)^3 (:func:`power_scalar`); baselines of the same length
    (:func:`length_bins`) are averaged with equal weights, one ``k_perp``
    bin per length; then the powers at ``+tau`` and ``-tau`` are averaged
    (``tau = 0`` appears once; for an even number of channels the most
    negative delay, ``-n/2`` bins, has no positive partner and is kept alone
    at ``|tau| = n/2`` bins).

    Baselines are processed ``chunk`` at a time, so the memory needed beyond
    the input is ``O(n_freq * chunk)``.

    Parameters
    ----------
    vis : array_like, shape (n_freq, n_bl)
        Calibrated visibilities, Jy.
    freqs : array_like, shape (n_freq,)
        Uniform channel frequencies, Hz.
    bl_length : array_like, shape (n_bl,)
        Length of each baseline, m.
    omega_pp : float
        Integral of the squared power beam, sr.
    taper : str, tuple or None, optional
        Frequency taper (default Blackman-Harris, symmetric).
    cosmology : None, str or astropy Cosmology, optional
        Default Planck18.
    length_decimals : int, optional
        Lengths closer than ``10**-length_decimals`` m share a bin.
    chunk : int, optional
        Baselines per transform block.

    Returns
    -------
    xarray.Dataset
        Dims ``kperp`` and ``kpar`` (h/Mpc, coordinates). Variables
        ``power`` (kperp, kpar; mK^2 (Mpc/h)^3), ``horizon`` (kperp; h/Mpc),
        ``n_bl`` (kperp), ``bl_length`` (kperp; m), ``delay`` (kpar; s).
        Attributes ``X2Y``, ``Omega_pp``, ``B_pp``, ``z``, ``cosmology``,
        ``taper``, ``freq_center``.
    """
    freqs = _check_freqs(freqs)
    vis = np.asarray(vis)
    if vis.ndim != 2 or vis.shape[0] != freqs.size:
        raise ValueError(f"vis must have shape (n_freq={freqs.size}, n_bl), got {vis.shape}")
    lengths = np.asarray(bl_length, dtype=float)
    if lengths.shape != (vis.shape[1],):
        raise ValueError(f"bl_length must have shape ({vis.shape[1]},) to match vis, got {lengths.shape}")
    if not np.all(np.isfinite(vis)):
        raise ValueError("vis contains non-finite values")
    chunk = int(chunk)
    if chunk < 1:
        raise ValueError("chunk must be a positive integer")

    cosmo = resolve_cosmology(cosmology)
    nu0 = _freq_center(freqs)
    fac = cosmo_factors(nu0, cosmology=cosmo)
    scalar = power_scalar(freqs, omega_pp=omega_pp, taper=taper, cosmology=cosmo)
    window = taper_window(taper, freqs.size)
    bin_index, bin_length = length_bins(lengths, length_decimals=length_decimals)
    n_bin = bin_length.size
    n_freq, n_bl = vis.shape

    # Accumulate sum over baselines of |V~|^2 per length bin (unshifted delays).
    acc = np.zeros((n_bin, n_freq))
    for start in range(0, n_bl, chunk):
        stop = min(start + chunk, n_bl)
        vt = _delay_transform_raw(vis[:, start:stop].astype(complex, copy=False), freqs, window)
        pw = vt.real**2 + vt.imag**2  # (n_freq, nb)
        nb = stop - start
        member = sp.csr_matrix((np.ones(nb), (bin_index[start:stop], np.arange(nb))), shape=(n_bin, nb))
        acc += member @ pw.T
    counts = np.bincount(bin_index, minlength=n_bin)
    mean = acc / counts[:, None] * scalar

    folded = fold_delays(mean)
    n_pos = folded.shape[-1]
    dnu = channel_width(freqs)
    abs_delay = np.arange(n_pos) / (n_freq * dnu)

    kpar = 2 * np.pi * abs_delay / fac["Y"]
    c = const.c.to_value(u.m / u.s)
    kperp = 2 * np.pi * bin_length * nu0 / (c * fac["X"])
    horizon = 2 * np.pi * (bin_length / c) / fac["Y"]

    ds = xr.Dataset(
        data_vars={
            "power": (
                ("kperp", "kpar"),
                folded,
                {"units": "mK^2 (Mpc/h)^3", "long_name": "cylindrical delay power spectrum"},
            ),
            "horizon": (("kperp",), horizon, {"units": "h/Mpc", "long_name": "k_par of the horizon delay |b|/c"}),
            "n_bl": (("kperp",), counts.astype(np.int64), {"units": "1", "long_name": "baselines averaged"}),
            "bl_length": (("kperp",), bin_length, {"units": "m", "long_name": "baseline length"}),
            "delay": (("kpar",), abs_delay, {"units": "s", "long_name": "|delay|"}),
        },
        coords={
            "kperp": ("kperp", kperp, {"units": "h/Mpc", "long_name": "k_perp"}),
            "kpar": ("kpar", kpar, {"units": "h/Mpc", "long_name": "k_par"}),
        },
        attrs={
            "X2Y": fac["X2Y"],
            "X2Y_units": "(Mpc/h)^3 / (sr Hz)",
            "Omega_pp": float(omega_pp),
            "Omega_pp_units": "sr",
            "B_pp": _b_pp(freqs, taper),
            "B_pp_units": "Hz",
            "z": fac["z"],
            "h": fac["h"],
            "cosmology": fac["cosmology"],
            "taper": _taper_name(taper),
            "freq_center": nu0,
            "freq_center_units": "Hz",
            "n_freq": int(freqs.size),
            "channel_width_hz": float(dnu),
            "power_scalar": scalar,
            "power_scalar_units": "mK^2 (Mpc/h)^3 / (Jy Hz)^2",
        },
    )
    return ds

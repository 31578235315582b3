"""Spectra and geometry of the simulated field: per-channel fluxes, direction cosines, the horizon cut.

Direction cosines are ``(l, m, n)`` = (east, north, up) components of the unit
vector towards a source in the local horizon frame of a zenith-pointed
drift-scan array; :func:`source_lmn` uses exact spherical trigonometry on the
catalogue (J2000) coordinates, and :mod:`nonred.sky.astrometry` cross-checks
it with astropy.coordinates.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from nonred.sky.constants import FIELD_RA_DEG, HERA_LAT_DEG, REF_FREQ


def spectral_flux(
    flux151: np.ndarray,
    alpha: np.ndarray,
    freqs: np.ndarray,
    *,
    ref_freq: float = REF_FREQ,
) -> np.ndarray:
    """Power-law flux of each source in each channel.

    Parameters
    ----------
    flux151 : array_like, shape (n_src,)
        Flux at ``ref_freq``, Jy.
    alpha : array_like, shape (n_src,)
        Spectral indices, ``S ∝ nu**alpha``.
    freqs : array_like, shape (n_freq,)
        Frequencies, Hz (positive).
    ref_freq : float, optional
        Reference frequency of ``flux151``, Hz.

    Returns
    -------
    ndarray, shape (n_freq, n_src)
        ``flux151 * (freqs / ref_freq)**alpha``, Jy.
    """
    flux151 = np.atleast_1d(np.asarray(flux151, float))
    alpha = np.atleast_1d(np.asarray(alpha, float))
    freqs = np.atleast_1d(np.asarray(freqs, float))
    if flux151.ndim != 1 or alpha.shape != flux151.shape:
        raise ValueError(f"flux151 and alpha must be 1-D of equal length, got {flux151.shape} and {alpha.shape}")
    if freqs.ndim != 1:
        raise ValueError(f"freqs must be 1-D, got shape {freqs.shape}")
    if not (np.all(np.isfinite(freqs)) and np.all(freqs > 0)):
        raise ValueError("freqs must be finite and positive (Hz)")
    if not ref_freq > 0:
        raise ValueError(f"ref_freq must be positive, got {ref_freq}")
    return flux151[None, :] * (freqs[:, None] / ref_freq) ** alpha[None, :]


def check_radec(ra_deg, dec_deg) -> tuple[np.ndarray, np.ndarray]:
    """Positions as 1-D float arrays of equal length, finite, with Dec in [-90, 90]."""
    ra = np.atleast_1d(np.asarray(ra_deg, float))
    dec = np.atleast_1d(np.asarray(dec_deg, float))
    if ra.shape != dec.shape or ra.ndim != 1:
        raise ValueError(f"ra_deg and dec_deg must be 1-D of equal length, got {ra.shape} and {dec.shape}")
    if not (np.all(np.isfinite(ra)) and np.all(np.isfinite(dec))):
        raise ValueError("ra_deg and dec_deg must be finite")
    if np.any(np.abs(dec) > 90.0):
        raise ValueError("dec_deg must lie in [-90, 90]")
    return ra, dec


def check_latitude(lat_deg: float) -> None:
    """Reject a latitude that is not finite or outside [-90, 90] deg."""
    if not (np.isfinite(lat_deg) and abs(lat_deg) <= 90.0):
        raise ValueError(f"lat_deg must lie in [-90, 90], got {lat_deg}")


def source_lmn(
    ra_deg: np.ndarray,
    dec_deg: np.ndarray,
    *,
    ra0_deg: float = FIELD_RA_DEG,
    lat_deg: float = HERA_LAT_DEG,
) -> np.ndarray:
    """Direction cosines of sources for a zenith pointing at LST = ``ra0_deg``.

    With hour angle ``H = LST - RA`` (so a source with RA > LST has not yet
    transited and lies to the east), latitude ``phi`` and declination
    ``delta``::

        l = -cos(delta) sin(H)                                  (east)
        m =  sin(delta) cos(phi) - cos(delta) sin(phi) cos(H)   (north)
        n =  sin(delta) sin(phi) + cos(delta) cos(phi) cos(H)   (up)

    The catalogue (J2000) coordinates are used as they are: precession,
    nutation and aberration are ignored (see
    :func:`~nonred.sky.source_lmn_astropy`).

    Parameters
    ----------
    ra_deg, dec_deg : array_like, shape (n,)
        Source positions, deg.
    ra0_deg : float, optional
        Local sidereal time expressed as the RA at zenith, deg.
    lat_deg : float, optional
        Observer latitude, deg.

    Returns
    -------
    ndarray, shape (n, 3)
        Unit vectors (l, m, n); ``n < 0`` below the horizon.
    """
    ra, dec = check_radec(ra_deg, dec_deg)
    check_latitude(lat_deg)
    if not np.isfinite(ra0_deg):
        raise ValueError(f"ra0_deg must be finite, got {ra0_deg}")
    ha = np.radians(ra0_deg - ra)
    d = np.radians(dec)
    phi = np.radians(lat_deg)
    cd, sd = np.cos(d), np.sin(d)
    l = -cd * np.sin(ha)  # noqa: E741 (the conventional name of the east direction cosine)
    m = sd * np.cos(phi) - cd * np.sin(phi) * np.cos(ha)
    n = sd * np.sin(phi) + cd * np.cos(phi) * np.cos(ha)
    return np.stack([l, m, n], axis=-1)


def above_horizon(lmn: np.ndarray) -> np.ndarray:
    """Boolean mask of the directions with ``n > 0`` (above the horizon)."""
    lmn = np.asarray(lmn, float)
    if lmn.ndim != 2 or lmn.shape[1] != 3:
        raise ValueError(f"lmn must have shape (n, 3), got {lmn.shape}")
    return lmn[:, 2] > 0.0


def field_sources(
    catalog: xr.Dataset,
    *,
    freqs: np.ndarray,
    ra0_deg: float = FIELD_RA_DEG,
    lat_deg: float = HERA_LAT_DEG,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the sources above the horizon, their directions and channel fluxes.

    Parameters
    ----------
    catalog : xarray.Dataset
        Catalogue as returned by :func:`~nonred.sky.readers.read_catalog` or
        :func:`~nonred.sky.synthetic_catalog` (its ``ref_freq`` attribute is
        honoured, 151 MHz if absent).
    freqs : array_like, shape (n_freq,)
        Channel frequencies, Hz.
    ra0_deg, lat_deg : float, optional
        Zenith RA (the LST) and latitude, deg.

    Returns
    -------
    lmn : ndarray, shape (n_above, 3)
        Direction cosines (east, north, up) of the sources with ``n > 0``.
    flux : ndarray, shape (n_freq, n_above)
        ``S151 (nu / ref_freq)**alpha``, Jy.
    names : ndarray of str, shape (n_above,)
        Their names, in catalogue order.
    """
    for var in ("ra", "dec", "flux", "spectral_index"):
        if var not in catalog:
            raise ValueError(f"catalog lacks the variable {var!r}")
    ref_freq = float(catalog.attrs.get("ref_freq", REF_FREQ))
    lmn_all = source_lmn(catalog["ra"].values, catalog["dec"].values, ra0_deg=ra0_deg, lat_deg=lat_deg)
    up = above_horizon(lmn_all)
    flux = spectral_flux(catalog["flux"].values[up], catalog["spectral_index"].values[up], freqs, ref_freq=ref_freq)
    if "name" in catalog:
        names = np.asarray(catalog["name"].values, dtype=str)[up]
    else:
        names = np.array([f"source_{i}" for i in np.flatnonzero(up)], dtype=str)
    return lmn_all[up], flux, names

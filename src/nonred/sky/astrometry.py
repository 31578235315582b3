"""The field geometry through astropy.coordinates, to cross-check :func:`~nonred.sky.source_lmn`."""

from __future__ import annotations

import numpy as np
from astropy import units as u
from astropy.coordinates import AltAz, EarthLocation, SkyCoord
from astropy.time import Time
from astropy.utils import iers

from nonred.sky.constants import FIELD_RA_DEG, HERA_HEIGHT_M, HERA_LAT_DEG, HERA_LON_DEG
from nonred.sky.geometry import check_latitude, check_radec

#: Length of a mean sidereal day, in days of UT.
_SIDEREAL_DAY = 0.99726958


def lst_time(
    ra0_deg: float = FIELD_RA_DEG,
    *,
    lon_deg: float = HERA_LON_DEG,
    start: str = "2000-01-01T12:00:00",
    kind: str = "mean",
):
    """First UTC time at or after ``start`` when the local sidereal time is ``ra0_deg``.

    Parameters
    ----------
    ra0_deg : float
        Wanted local sidereal time, deg.
    lon_deg : float, optional
        East longitude, deg.
    start : str, optional
        ISO time (UTC) from which to search; near J2000 keeps precession small.
    kind : {"mean", "apparent"}, optional
        Mean or apparent sidereal time (astropy IAU 2006 models).

    Returns
    -------
    astropy.time.Time
        The time, accurate to well below a microsecond of sidereal time.
    """
    if kind not in ("mean", "apparent"):
        raise ValueError(f"kind must be 'mean' or 'apparent', got {kind!r}")
    sidereal_day = _SIDEREAL_DAY * u.day
    with iers.conf.set_temp("auto_download", False):
        t = Time(start, scale="utc")
        for iteration in range(4):
            lst = t.sidereal_time(kind, longitude=lon_deg * u.deg).deg
            delta = (ra0_deg - lst) % 360.0
            if delta > 180.0 and iteration > 0:  # refinements: smallest step
                delta -= 360.0
            t = t + (delta / 360.0) * sidereal_day
    return t


def source_lmn_astropy(
    ra_deg: np.ndarray,
    dec_deg: np.ndarray,
    *,
    ra0_deg: float = FIELD_RA_DEG,
    lat_deg: float = HERA_LAT_DEG,
    lon_deg: float = HERA_LON_DEG,
    height_m: float = HERA_HEIGHT_M,
    start: str = "2000-01-01T12:00:00",
    kind: str = "mean",
) -> np.ndarray:
    """Direction cosines through astropy.coordinates, for cross-checking.

    The sources (taken as ICRS, which J2000 catalogue positions match to
    ~20 mas) are transformed to the AltAz frame (no refraction) of an
    observer at ``lat_deg``, ``lon_deg``, ``height_m`` at the first time
    after ``start`` when the local sidereal time (``kind``) equals
    ``ra0_deg`` (:func:`lst_time`), and ``l = cos(alt) sin(az)``,
    ``m = cos(alt) cos(az)``, ``n = sin(alt)`` (azimuth east of north).

    Compared with :func:`~nonred.sky.source_lmn`, astropy also applies
    precession and nutation to the epoch of date, annual and diurnal
    aberration, light deflection and polar motion. With the mean sidereal
    time and a date in 2000 these move sources by at most ~30 arcsec
    (aberration, <= 20.5 arcsec, dominates).

    Parameters and returns are as for :func:`~nonred.sky.source_lmn`, plus
    the observer longitude and height and the search start / sidereal-time
    kind of :func:`lst_time`.
    """
    ra, dec = check_radec(ra_deg, dec_deg)
    check_latitude(lat_deg)
    t = lst_time(ra0_deg, lon_deg=lon_deg, start=start, kind=kind)
    location = EarthLocation.from_geodetic(lon=lon_deg * u.deg, lat=lat_deg * u.deg, height=height_m * u.m)
    with iers.conf.set_temp("auto_download", False):
        coords = SkyCoord(ra=ra * u.deg, dec=dec * u.deg, frame="icrs")
        altaz = coords.transform_to(AltAz(obstime=t, location=location, pressure=0 * u.hPa))
        alt = altaz.alt.rad
        az = altaz.az.rad
    return np.stack([np.cos(alt) * np.sin(az), np.cos(alt) * np.cos(az), np.sin(alt)], axis=-1)

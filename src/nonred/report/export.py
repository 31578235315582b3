"""Export simulations and calibration solutions to pyuvdata formats (uvh5, calfits).

HERA's analysis tools (hera_cal, hera_pspec) read visibilities with
pyuvdata's :class:`~pyuvdata.UVData` and gains with :class:`~pyuvdata.UVCal`.
This module writes one pipeline scenario as

- ``{stem}.uvh5``: the observed visibilities ``vis_obs``, one time, every
  channel, one linear polarisation, the nominal antenna positions at HERA's
  site;
- ``{stem}_true.calfits``: the true gains ``gain_true``;
- ``{stem}_{cut}.calfits``: a solution ``gain`` of the ``calibrate`` rule
  (degeneracies fixed to the true gains by the pipeline).

Conventions and the conversion
------------------------------
nonred (``docs/design.md``): baseline ``(i, j)``, ``i < j``, has the vector
``b_ij = x_j - x_i`` and measures ``V_ij = sum_n B S_n exp(-2 pi i nu b_ij . r_n / c)``;
the gains enter as ``V_obs_ij = g_i conj(g_j) V_ij``.

pyuvdata: ``uvw = xyz(ant2) - xyz(ant1)`` (its ``uvw_array`` description),
and a source in direction ``s`` contributes ``exp(+2 pi i uvw . s / lambda)``
(the sign pyuvdata's phasing removes, ``UVData._apply_w_proj`` multiplies by
``exp(-2 pi i delta_w / lambda)``, and the one pyuvsim, its companion
simulator, puts in). The two phase conventions are complex conjugates of
each other, so the export keeps ``ant_1 = i``, ``ant_2 = j`` and
``uvw = b_ij`` (the same vector) and stores

- ``data_array = conj(V_obs_ij)``,
- ``gain_array = conj(g_i)`` (calfits ``gain_convention = "divide"``).

Then hera_cal's model of key ``(i, j, pol)``, ``d_ij = G_i conj(G_j) M_ij``,
holds with ``G = conj(g)`` and ``M_ij = conj(V_ij)``: the exported data,
divided by the exported true gains, are the exported sky; lincal on the
exported data started from the exported true gains converges to the
exported solution. Reading back (:func:`read_uvh5`, :func:`read_calfits`)
undoes the conjugation and returns the pipeline's arrays exactly.

Time and site
-------------
The simulation is a snapshot with the field centre (RA ``ra0_deg``, Dec =
the latitude ``lat_deg``) at zenith. The export places the array at HERA's
longitude and altitude (pyuvdata's known "HERA" location) and at the
configured latitude (-30.722 deg, 0.0005 deg from pyuvdata's HERA value, so
that the zenith is exactly the field centre), and picks the time, on the
night of :data:`REFERENCE_DATE`, whose local apparent sidereal time equals
the field's RA (:func:`time_at_lst`). The data are "unprojected" (drift
scan, phase centre at zenith), as HERA's raw files are.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import xarray as xr
from astropy import units
from astropy.coordinates import EarthLocation
from astropy.time import Time
from pyuvdata import Telescope, UVCal, UVData
from pyuvdata import __version__ as pyuvdata_version
from pyuvdata import utils as uvutils
from pyuvdata.telescopes import KNOWN_TELESCOPES

from nonred import __version__
from nonred.io import atomic_path, package_versions

__all__ = [
    "POL",
    "JONES",
    "X_ORIENTATION",
    "INTEGRATION_TIME",
    "REFERENCE_DATE",
    "ExportContext",
    "site_location",
    "time_at_lst",
    "export_context",
    "enu_to_ecef_rel",
    "make_telescope",
    "vis_to_uvdata",
    "gain_to_uvcal",
    "write_uvh5",
    "write_calfits",
    "read_uvh5",
    "read_calfits",
    "provenance_history",
]

#: Polarisation of the export: pyuvdata's "xx" (-5), read as "ee" by hera_cal
#: because the dipole x axis points east (:data:`X_ORIENTATION`).
POL = -5
#: Jones term of the gains: pyuvdata's "Jxx" (-5), hera_cal's "Jee".
JONES = -5
X_ORIENTATION = "east"
#: Nominal integration time of the snapshot, s (HERA's 10.7 s correlator dumps).
INTEGRATION_TIME = 10.737418240
#: The night (UTC date of the evening) on which the snapshot is placed: the
#: field at RA 10 h transits near local midnight in late February, with
#: the sun far below the horizon (hera_cal's redcal flags daytime data).
REFERENCE_DATE = "2019-02-20"
_SIDEREAL_DAY = 0.99726956633  # solar days per sidereal day


@dataclass(frozen=True)
class ExportContext:
    """Where and when the exported snapshot was taken.

    Attributes
    ----------
    location : astropy.coordinates.EarthLocation
        The array centre (the origin of the pipeline's ENU positions).
    jd : float
        Julian date (UTC) of the snapshot.
    lst : float
        Local apparent sidereal time at ``jd``, rad.
    """

    location: EarthLocation
    jd: float
    lst: float


def site_location(*, lat_deg: float, site: str = "HERA") -> EarthLocation:
    """HERA's longitude and altitude at the configured latitude.

    Parameters
    ----------
    lat_deg : float
        Geodetic latitude, deg (the field's declination).
    site : str
        A telescope pyuvdata knows; its longitude and altitude are used.

    Returns
    -------
    astropy.coordinates.EarthLocation
    """
    # pyuvdata's own table (known_telescope_location() would first ask
    # astropy's online site registry).
    known = KNOWN_TELESCOPES[site]["location"]
    return EarthLocation.from_geodetic(lon=known.lon, lat=lat_deg * units.deg, height=known.height)


def _lst(jd: float, location: EarthLocation) -> float:
    return float(uvutils.get_lst_for_time(np.array([jd]), telescope_loc=location)[0])


def time_at_lst(lst_deg: float, location: EarthLocation, *, date: str = REFERENCE_DATE, tol: float = 1.0e-8) -> float:
    """The Julian date, within 24 sidereal hours after noon UTC of ``date``, whose LST is ``lst_deg``.

    Parameters
    ----------
    lst_deg : float
        Wanted local apparent sidereal time, deg.
    location : astropy.coordinates.EarthLocation
    date : str
        ISO date (UTC); the search starts at 12:00 UTC of that day.
    tol : float
        Tolerance on the LST, rad (a float64 Julian date resolves ~4e-9 rad).

    Returns
    -------
    float
        Julian date (UTC).
    """
    target = np.deg2rad(lst_deg) % (2 * np.pi)
    jd = Time(f"{date}T12:00:00", scale="utc").jd
    ahead = (target - _lst(jd, location)) % (2 * np.pi)
    jd += ahead / (2 * np.pi) * _SIDEREAL_DAY
    for _ in range(10):
        diff = (target - _lst(jd, location) + np.pi) % (2 * np.pi) - np.pi
        if abs(diff) < tol:
            return float(jd)
        jd += diff / (2 * np.pi) * _SIDEREAL_DAY
    raise RuntimeError(f"LST iteration did not converge (last difference {diff:.3g} rad)")


def export_context(*, ra0_deg: float, lat_deg: float, date: str = REFERENCE_DATE) -> ExportContext:
    """Site and time of the export of a field centred at (``ra0_deg``, ``lat_deg``) at zenith."""
    location = site_location(lat_deg=lat_deg)
    jd = time_at_lst(ra0_deg, location, date=date)
    return ExportContext(location=location, jd=jd, lst=_lst(jd, location))


def enu_to_ecef_rel(antpos: np.ndarray, location: EarthLocation) -> np.ndarray:
    """ENU positions (m) to pyuvdata's ``antenna_positions``: ECEF relative to ``location`` (m)."""
    ecef = uvutils.ECEF_from_ENU(np.asarray(antpos, float), center_loc=location)
    return ecef - np.array(location.itrs.cartesian.xyz.to_value("m"))


def make_telescope(antpos: np.ndarray, location: EarthLocation, *, name: str = "HERA") -> Telescope:
    """A pyuvdata Telescope with antennas numbered like the pipeline's (0 ... n_ant-1), names ``HH{n}``."""
    n_ant = np.asarray(antpos).shape[0]
    return Telescope.new(
        name=name,
        location=location,
        antenna_positions=enu_to_ecef_rel(antpos, location),
        antenna_numbers=np.arange(n_ant),
        antenna_names=[f"HH{n}" for n in range(n_ant)],
        instrument=name,
        x_orientation=X_ORIENTATION,
        feeds=["x", "y"],
        mount_type="fixed",
        update_from_known=False,
    )


def provenance_history(what: str, attrs: Mapping[str, object]) -> str:
    """History text of an export: what it is, the pipeline attributes and the package versions."""
    keys = ("array", "beam", "errors", "seed", "cut", "config_sha256", "nonred_version", "export_config_sha256")
    parts = [f"{k}={attrs[k]}" for k in keys if k in attrs]
    versions = {"nonred": __version__, **package_versions(), "pyuvdata": pyuvdata_version}
    return (
        f"nonred export: {what}. Pipeline attributes: {' '.join(parts)}. "
        f"Written with {' '.join(f'{k}={v}' for k, v in versions.items())}. "
        "Conventions: uvw = x(ant2) - x(ant1) = the pipeline's b_ij (ant1 = i < ant2 = j); "
        "data = conj(pipeline vis_obs) and gains = conj(pipeline gain), because pyuvdata's "
        "fringe is exp(+2 pi i uvw.s/lambda) and the pipeline's exp(-2 pi i b.s/lambda)."
    )


def vis_to_uvdata(
    vis: xr.Dataset,
    antpos: np.ndarray,
    context: ExportContext,
    *,
    history: str = "",
) -> UVData:
    """The observed visibilities of a vis file as a pyuvdata UVData object.

    Parameters
    ----------
    vis : xarray.Dataset
        A pipeline vis file: ``vis_obs`` (freq, bl), ``ant1``, ``ant2``, ``freq`` (Hz).
    antpos : ndarray, shape (n_ant, 3)
        Nominal ENU positions, m (the layout file's ``antpos``).
    context : ExportContext
    history : str
        History string of the object.

    Returns
    -------
    pyuvdata.UVData
        One time, ``n_bl`` baselines ordered as in the pipeline, unprojected,
        ``data_array = conj(vis_obs)`` (see the module docstring),
        ``uvw_array = antpos[ant2] - antpos[ant1]``, units "uncalib".
    """
    antpos = np.asarray(antpos, float)
    ant1 = np.asarray(vis["ant1"].values, dtype=int)
    ant2 = np.asarray(vis["ant2"].values, dtype=int)
    if np.any(ant1 >= ant2):
        raise ValueError("the pipeline's baselines must have ant1 < ant2")
    freqs = np.asarray(vis["freq"].values, float)
    vis_obs = np.asarray(vis["vis_obs"].transpose("freq", "bl").values)
    data = np.conj(vis_obs).T[:, :, None]
    uvd = UVData.new(
        freq_array=freqs,
        polarization_array=np.array([POL]),
        times=np.array([context.jd]),
        telescope=make_telescope(antpos, context.location),
        antpairs=np.stack([ant1, ant2], axis=1),
        do_blt_outer=True,
        integration_time=INTEGRATION_TIME,
        channel_width=_channel_width(freqs),
        update_telescope_from_known=False,
        data_array=data,
        flag_array=np.zeros(data.shape, bool),
        nsample_array=np.ones(data.shape, np.float32),
        vis_units="uncalib",
    )
    uvd.history = history  # without pyuvdata's creation time stamp: reruns give the same content
    # pyuvdata derives uvw from the ECEF positions (round-off ~1e-9 m); keep
    # the pipeline's vectors, which agree with them far inside its 1 m check.
    uvd.uvw_array = antpos[ant2] - antpos[ant1]
    uvd.check()
    return uvd


def _channel_width(freqs: np.ndarray) -> np.ndarray:
    if freqs.size == 1:
        return np.array([1.0])
    step = np.diff(freqs)
    return np.append(step, step[-1])


def gain_to_uvcal(
    gain: np.ndarray,
    freqs: np.ndarray,
    antpos: np.ndarray,
    context: ExportContext,
    *,
    chisq: np.ndarray | None = None,
    history: str = "",
) -> UVCal:
    """Per-antenna, per-channel gains as a pyuvdata UVCal object.

    Parameters
    ----------
    gain : ndarray, shape (n_freq, n_ant), complex
        Gains in the pipeline's convention.
    freqs : ndarray, shape (n_freq,)
        Frequencies, Hz.
    antpos : ndarray, shape (n_ant, 3)
        Nominal ENU positions, m.
    context : ExportContext
    chisq : ndarray, shape (n_freq,), optional
        The solution's chi^2 per channel (Jy^2), stored as ``total_quality_array``.
    history : str

    Returns
    -------
    pyuvdata.UVCal
        ``cal_style = "redundant"``, ``gain_convention = "divide"``,
        ``gain_array = conj(gain)`` with shape (n_ant, n_freq, 1, 1).
    """
    gain = np.asarray(gain)
    freqs = np.asarray(freqs, float)
    n_freq, n_ant = gain.shape
    data = {
        "gain_array": np.conj(gain).T[:, :, None, None],
        "flag_array": np.zeros((n_ant, n_freq, 1, 1), bool),
        "quality_array": np.zeros((n_ant, n_freq, 1, 1)),
    }
    if chisq is not None:
        data["total_quality_array"] = np.asarray(chisq, float).reshape(n_freq, 1, 1)
    uvc = UVCal.new(
        cal_style="redundant",
        gain_convention="divide",
        jones_array=np.array([JONES]),
        telescope=make_telescope(antpos, context.location),
        time_array=np.array([context.jd]),
        freq_array=freqs,
        channel_width=_channel_width(freqs),
        integration_time=INTEGRATION_TIME,
        update_telescope_from_known=False,
        ant_array=np.arange(n_ant),
        data=data,
    )
    uvc.history = history
    uvc.check()
    return uvc


def write_uvh5(uvd: UVData, path: str | os.PathLike) -> None:
    """Write a UVData object to uvh5 atomically."""
    with atomic_path(path) as tmp:
        uvd.write_uvh5(str(tmp), clobber=True)


def write_calfits(uvc: UVCal, path: str | os.PathLike) -> None:
    """Write a UVCal object to calfits atomically."""
    with atomic_path(path) as tmp:
        uvc.write_calfits(str(tmp), clobber=True)


def read_uvh5(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read an exported uvh5 file back into the pipeline's convention.

    Returns
    -------
    dict
        ``vis_obs`` (freq, bl) complex (conjugated back), ``ant1``, ``ant2``
        (bl), ``bl_vector`` (bl, 3; ``uvw_array``, m), ``freq`` (Hz),
        ``antpos`` (ant, 3; ENU m, recomputed from ECEF), ``jd``, ``lst``
        (rad), ``pol`` (the polarisation numbers).
    """
    uvd = UVData.from_file(str(path), file_type="uvh5")
    if uvd.Ntimes != 1 or uvd.Npols != 1:
        raise ValueError(f"{path}: expected one time and one polarisation")
    antpos = uvd.telescope.get_enu_antpos()
    order = np.argsort(uvd.telescope.antenna_numbers)
    return {
        "vis_obs": np.conj(uvd.data_array[:, :, 0]).T,
        "ant1": uvd.ant_1_array.astype(np.int64),
        "ant2": uvd.ant_2_array.astype(np.int64),
        "bl_vector": np.asarray(uvd.uvw_array),
        "freq": np.asarray(uvd.freq_array),
        "antpos": antpos[order],
        "jd": float(uvd.time_array[0]),
        "lst": float(uvd.lst_array[0]),
        "pol": np.asarray(uvd.polarization_array),
    }


def read_calfits(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read an exported calfits file back into the pipeline's convention.

    Returns
    -------
    dict
        ``gain`` (freq, ant) complex (conjugated back, antennas in number
        order), ``freq`` (Hz), ``ant`` (antenna numbers), ``chisq`` (freq)
        or ``None``.
    """
    uvc = UVCal.from_file(str(path), file_type="calfits")
    order = np.argsort(uvc.ant_array)
    gain = np.conj(uvc.gain_array[order, :, 0, 0]).T
    tq = uvc.total_quality_array
    return {
        "gain": gain,
        "freq": np.asarray(uvc.freq_array),
        "ant": np.asarray(uvc.ant_array)[order],
        "chisq": None if tq is None else np.asarray(tq[:, 0, 0]),
        "gain_convention": uvc.gain_convention,
    }

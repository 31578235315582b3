"""Point-source sky model and the geometry of the simulated field.

The sky of Orosz et al. (2019, Sec. 2.1) is a set of GLEAM point sources
brighter than 15 Jy at 151 MHz, each with a power-law spectrum
``S(nu) = S151 (nu / 151 MHz)**alpha``. The field is observed at zenith by a
drift-scan array at HERA's latitude when the local sidereal time equals
RA = 10 h; only sources above the horizon contribute to the visibilities.

This module provides

* readers for the catalogue tables a user may have (the project's CSV layout,
  VizieR's GLEAM extragalactic catalogue VIII/100/gleamegc as VOTable or
  FITS, and the G4Jy FITS catalogue), all behind :func:`read_catalog`;
* an optional VizieR download (:func:`fetch_vizier_gleam`, needs astroquery);
* an offline default, :func:`synthetic_catalog`, drawn from published GLEAM
  statistics;
* the field geometry: direction cosines of each source for a zenith pointing
  (:func:`source_lmn`, exact spherical trigonometry, and
  :func:`source_lmn_astropy`, the same through astropy.coordinates), the
  horizon cut and the per-channel fluxes (:func:`field_sources`).

Catalogues are :class:`xarray.Dataset` objects with dimension ``source`` and
variables ``ra``, ``dec`` (deg, J2000), ``flux`` (Jy at the reference
frequency), ``spectral_index`` and ``name``; attributes ``ref_freq`` (Hz),
``ref_freq_units`` and ``origin`` (a sentence on where the sources came
from).

Direction cosines are ``(l, m, n)`` = (east, north, up) components of the unit
vector towards the source in the local horizon frame.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

__all__ = [
    "REF_FREQ",
    "HERA_LAT_DEG",
    "HERA_LON_DEG",
    "HERA_HEIGHT_M",
    "FIELD_RA_DEG",
    "GLEAM_N_ABOVE_15JY",
    "GLEAM_AREA_SR",
    "read_catalog",
    "fetch_vizier_gleam",
    "synthetic_catalog",
    "gleam_mask",
    "spectral_flux",
    "source_lmn",
    "source_lmn_astropy",
    "lst_time",
    "above_horizon",
    "field_sources",
]

#: Reference frequency of the catalogue fluxes, Hz.
REF_FREQ = 151.0e6
#: Latitude of the simulated field centre (HERA), deg (Orosz et al. 2019).
HERA_LAT_DEG = -30.722
#: HERA's geodetic longitude (east) and height, used by the astropy check.
HERA_LON_DEG = 21.4283
HERA_HEIGHT_M = 1051.0
#: RA of the zenith at the simulated time (LST = 10 h), deg.
FIELD_RA_DEG = 150.0
#: Number of GLEAM components above 15 Jy at 151 MHz (G4Jy/GLEAM EGC;
#: 126 of them have a fitted spectral index).
GLEAM_N_ABOVE_15JY = 157
#: Survey area quoted for these counts, sr.
GLEAM_AREA_SR = 7.56

# Columns of each recognised table layout: (ra, dec, flux, alpha) and the
# candidate name columns, first match wins.
_SCHEMAS: dict[str, dict[str, object]] = {
    "csv": {
        "columns": ("ra_deg", "dec_deg", "flux_151mhz_jy", "spectral_index"),
        "names": ("name",),
        "label": "project CSV layout",
    },
    "gleamegc": {
        "columns": ("RAJ2000", "DEJ2000", "Fint151", "alpha"),
        "names": ("GLEAM", "Name", "name"),
        "label": "VizieR GLEAM EGC (VIII/100/gleamegc)",
    },
    "g4jy": {
        "columns": ("GLEAM_RAJ2000", "GLEAM_DEJ2000", "int_flux_151", "GLEAM_alpha"),
        "names": ("GLEAM_name", "G4Jy_name", "Name", "name"),
        "label": "G4Jy catalogue (VIII/105)",
    },
}

_SUFFIX_FORMAT = {
    ".csv": "csv",
    ".txt": "csv",
    ".xml": "votable",
    ".vot": "votable",
    ".votable": "votable",
    ".fits": "fits",
    ".fit": "fits",
    ".fts": "fits",
}


# ---------------------------------------------------------------------------
# catalogue readers
# ---------------------------------------------------------------------------


def _detect_format(path: Path, fmt: str | None) -> str:
    """Return ``"csv"``, ``"votable"`` or ``"fits"`` for a catalogue file."""
    if fmt is not None:
        key = fmt.lower()
        if key not in ("csv", "votable", "fits"):
            raise ValueError(
                f"unknown catalogue format {fmt!r}; use 'csv', 'votable' or 'fits'"
            )
        return key
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] == ".gz" and len(suffixes) > 1:
        suffixes = suffixes[:-1]
    if suffixes and suffixes[-1] in _SUFFIX_FORMAT:
        return _SUFFIX_FORMAT[suffixes[-1]]
    # Unknown suffix: sniff the first bytes.
    try:
        with open(path, "rb") as fh:
            head = fh.read(512)
    except OSError as exc:
        raise ValueError(f"cannot read catalogue file {path}: {exc}") from exc
    if head.startswith(b"SIMPLE  ="):
        return "fits"
    if b"<VOTABLE" in head.upper() or head.lstrip().startswith(b"<?xml"):
        return "votable"
    return "csv"


def _read_columns(path: Path, fmt: str) -> dict[str, np.ndarray]:
    """Read a table file into a dict of 1-D numpy arrays (masked -> NaN/'')."""
    if not path.is_file():
        raise ValueError(f"cannot read catalogue file {path}: no such file")
    try:
        if fmt == "csv":
            frame = pd.read_csv(path, comment="#", skipinitialspace=True)
            return {str(c).strip(): frame[c].to_numpy() for c in frame.columns}
        from astropy.table import Table

        table = Table.read(path, format=fmt)
    except Exception as exc:  # any parser or I/O error of pandas/astropy
        raise ValueError(f"cannot read catalogue file {path} as {fmt}: {exc}") from exc
    out: dict[str, np.ndarray] = {}
    for col in table.colnames:
        data = table[col]
        if data.ndim != 1:
            continue
        mask = np.ma.getmaskarray(data)
        values = np.asarray(np.ma.getdata(data))
        if values.dtype.kind == "S":
            values = np.char.decode(values, "utf-8")
        if mask.any():
            values = values.copy()
            if values.dtype.kind in "fc":
                values[mask] = np.nan
            elif values.dtype.kind in "iu":
                values = values.astype(float)
                values[mask] = np.nan
            elif values.dtype.kind in "UO":
                values = values.astype(object)
                values[mask] = ""
        out[col] = values
    return out


def _match_schema(columns: dict[str, np.ndarray], path: Path) -> str:
    """Pick the table layout whose columns are all present."""
    present = set(columns)
    best, best_missing = None, None
    for key, schema in _SCHEMAS.items():
        missing = [c for c in schema["columns"] if c not in present]
        if not missing:
            return key
        if best_missing is None or len(missing) < len(best_missing):
            best, best_missing = key, missing
    label = _SCHEMAS[best]["label"]
    raise ValueError(
        f"catalogue {path} is missing column(s) {', '.join(map(repr, best_missing))} "
        f"(closest layout: {label}; columns found: {sorted(present)})"
    )


def _as_float(values: np.ndarray, column: str, path: Path) -> np.ndarray:
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"column {column!r} of catalogue {path} is not numeric: {exc}"
        ) from exc


def _as_degrees(values: np.ndarray, column: str, path: Path, *, is_ra: bool) -> np.ndarray:
    """Numeric degrees, or sexagesimal strings (RA in hours) parsed by astropy."""
    if np.asarray(values).dtype.kind in "fiu":
        return np.asarray(values, dtype=float)
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        pass
    from astropy.coordinates import Angle

    try:
        unit = "hourangle" if is_ra else "deg"
        return Angle(np.asarray(values, dtype=str), unit=unit).deg
    except Exception as exc:
        raise ValueError(
            f"column {column!r} of catalogue {path} is neither degrees nor "
            f"sexagesimal: {exc}"
        ) from exc


def _row_label(i: int, names: np.ndarray) -> str:
    name = str(names[i]).strip()
    return f"row {i}" + (f" ({name})" if name else "")


def _catalog_dataset(
    ra: np.ndarray,
    dec: np.ndarray,
    flux: np.ndarray,
    alpha: np.ndarray,
    names: Sequence[str],
    *,
    origin: str,
    ref_freq: float = REF_FREQ,
    **attrs: object,
) -> xr.Dataset:
    """Assemble the catalogue Dataset of the data contract."""
    names = np.asarray([str(n) for n in names], dtype=str)

    def var(values, units, long_name):
        return ("source", values, {"units": units, "long_name": long_name})

    ds = xr.Dataset(
        {
            "ra": var(np.asarray(ra, float), "deg", "right ascension (J2000)"),
            "dec": var(np.asarray(dec, float), "deg", "declination (J2000)"),
            "flux": var(np.asarray(flux, float), "Jy", "flux density at ref_freq"),
            "spectral_index": var(np.asarray(alpha, float), "1", "power-law spectral index"),
            "name": var(names, "1", "source name"),
        },
        attrs={"ref_freq": float(ref_freq), "ref_freq_units": "Hz", "origin": origin},
    )
    for key, value in attrs.items():
        ds.attrs[key] = value
    return ds


def read_catalog(
    path: str | os.PathLike,
    *,
    min_flux: float = 15.0,
    fmt: str | None = None,
    bad_flux: str = "raise",
) -> xr.Dataset:
    """Read a point-source catalogue and keep the bright sources.

    Recognised table layouts (decided from the columns, whatever the file
    format):

    * the project CSV: ``name, ra_deg, dec_deg, flux_151mhz_jy,
      spectral_index``;
    * VizieR GLEAM EGC (VIII/100/gleamegc): ``RAJ2000, DEJ2000, Fint151,
      alpha`` (and ``GLEAM`` for the name);
    * G4Jy (VIII/105 FITS): ``GLEAM_RAJ2000, GLEAM_DEJ2000, int_flux_151,
      GLEAM_alpha`` (and ``GLEAM_name``).

    Parameters
    ----------
    path : path-like
        CSV, VOTable or FITS table.
    min_flux : float, optional
        Keep sources with 151 MHz flux strictly above this, Jy.
    fmt : {"csv", "votable", "fits"}, optional
        File format; by default taken from the suffix, or sniffed.
    bad_flux : {"raise", "drop"}, optional
        What to do with rows whose flux is NaN or not positive. ``"raise"``
        (default) treats them as a malformed catalogue; ``"drop"`` discards
        them (the full GLEAM EGC has non-positive sub-band fluxes for faint
        sources) and records how many in the attribute ``n_bad_flux``.

    Returns
    -------
    xarray.Dataset
        Catalogue with dim ``source`` (see the module docstring), in file
        order, restricted to ``flux > min_flux`` and a finite spectral index.

    Raises
    ------
    ValueError
        Unreadable file, missing column (named, with the file), non-numeric
        column, NaN or non-positive flux, RA outside [0, 360) or Dec outside
        [-90, 90] (the row is named), or no source left after selection.
    """
    path = Path(path)
    if bad_flux not in ("raise", "drop"):
        raise ValueError(f"bad_flux must be 'raise' or 'drop', got {bad_flux!r}")
    if not np.isfinite(min_flux):
        raise ValueError(f"min_flux must be finite, got {min_flux!r}")
    file_format = _detect_format(path, fmt)
    columns = _read_columns(path, file_format)
    schema_key = _match_schema(columns, path)
    schema = _SCHEMAS[schema_key]
    ra_col, dec_col, flux_col, alpha_col = schema["columns"]

    ra = _as_degrees(columns[ra_col], ra_col, path, is_ra=True)
    dec = _as_degrees(columns[dec_col], dec_col, path, is_ra=False)
    flux = _as_float(columns[flux_col], flux_col, path)
    alpha = _as_float(columns[alpha_col], alpha_col, path)
    name_col = next((c for c in schema["names"] if c in columns), None)
    if name_col is None:
        names = np.array([f"{path.stem}_{i}" for i in range(ra.size)], dtype=object)
    else:
        names = np.array([str(v).strip() for v in columns[name_col]], dtype=object)
        if schema_key == "gleamegc":
            names = np.array(
                [n if n.upper().startswith("GLEAM") or not n else f"GLEAM {n}" for n in names],
                dtype=object,
            )
    if ra.size == 0:
        raise ValueError(f"catalogue {path} has no rows")

    bad_pos = ~np.isfinite(ra) | (ra < 0.0) | (ra >= 360.0)
    if bad_pos.any():
        i = int(np.flatnonzero(bad_pos)[0])
        raise ValueError(
            f"catalogue {path}: {_row_label(i, names)} has {ra_col} = {float(ra[i])!r}, "
            f"outside [0, 360) deg ({int(bad_pos.sum())} bad row(s))"
        )
    bad_pos = ~np.isfinite(dec) | (dec < -90.0) | (dec > 90.0)
    if bad_pos.any():
        i = int(np.flatnonzero(bad_pos)[0])
        raise ValueError(
            f"catalogue {path}: {_row_label(i, names)} has {dec_col} = {float(dec[i])!r}, "
            f"outside [-90, 90] deg ({int(bad_pos.sum())} bad row(s))"
        )
    bad = ~np.isfinite(flux) | (flux <= 0.0)
    n_bad = int(bad.sum())
    if n_bad and bad_flux == "raise":
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"catalogue {path}: {_row_label(i, names)} has {flux_col} = {float(flux[i])!r}; "
            f"fluxes must be finite and positive ({n_bad} bad row(s); "
            "pass bad_flux='drop' to discard them)"
        )

    keep = ~bad & (flux > min_flux) & np.isfinite(alpha)
    n_no_alpha = int((~bad & (flux > min_flux) & ~np.isfinite(alpha)).sum())
    if not keep.any():
        raise ValueError(
            f"catalogue {path}: no source has {flux_col} > {min_flux} Jy and a finite "
            f"{alpha_col} ({ra.size} rows read)"
        )
    origin = (
        f"{schema['label']} read from {path.name} ({file_format}): "
        f"{int(keep.sum())} of {ra.size} sources with {flux_col} > {min_flux:g} Jy "
        f"and a finite {alpha_col} ({n_no_alpha} above the flux limit lack a "
        "spectral index"
        + (f"; {n_bad} rows with non-positive or NaN flux dropped" if n_bad else "")
        + ")."
    )
    return _catalog_dataset(
        ra[keep],
        dec[keep],
        flux[keep],
        alpha[keep],
        names[keep],
        origin=origin,
        min_flux=float(min_flux),
        n_bad_flux=n_bad,
        source_file=str(path),
    )


def _write_csv_atomic(frame: pd.DataFrame, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            frame.to_csv(fh, index=False, float_format="%.6f")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def fetch_vizier_gleam(
    cache_path: str | os.PathLike,
    *,
    min_flux: float = 15.0,
    timeout: float = 60.0,
) -> xr.Dataset:
    """Download the bright GLEAM EGC sources from VizieR, cached as CSV.

    If ``cache_path`` exists it is read and nothing is downloaded. Otherwise
    VIII/100/gleamegc is queried through astroquery for ``Fint151 >
    min_flux`` (all rows), and the result is written to ``cache_path`` in the
    project CSV layout (``name, ra_deg, dec_deg, flux_151mhz_jy,
    spectral_index``; sources without a spectral index are kept in the file
    with an empty value and dropped on reading).

    Parameters
    ----------
    cache_path : path-like
        CSV file to read, or to create.
    min_flux : float, optional
        Flux limit at 151 MHz, Jy (used both for the query and the reading).
    timeout : float, optional
        Network timeout for the query, s.

    Returns
    -------
    xarray.Dataset
        The catalogue, as returned by :func:`read_catalog` on the cache.

    Raises
    ------
    ImportError
        astroquery is not installed (``pip install nonred[vizier]``).
    ValueError
        The query returned no table or missed a needed column.
    """
    cache_path = Path(cache_path)
    if not cache_path.exists():
        try:
            from astroquery.vizier import Vizier
        except ImportError as exc:
            raise ImportError(
                "fetch_vizier_gleam needs astroquery (the optional 'vizier' extra: "
                "pip install 'nonred[vizier]' or pip install astroquery); "
                "alternatively point the pipeline at a local GLEAM table"
            ) from exc
        columns = ["GLEAM", "RAJ2000", "DEJ2000", "Fint151", "alpha"]
        vizier = Vizier(
            columns=columns,
            column_filters={"Fint151": f">{min_flux}"},
            row_limit=-1,
        )
        vizier.TIMEOUT = timeout
        result = vizier.get_catalogs("VIII/100/gleamegc")
        if len(result) == 0:
            raise ValueError("VizieR returned no table for VIII/100/gleamegc")
        table = result[0]
        missing = [c for c in columns[1:] if c not in table.colnames]
        if missing:
            raise ValueError(
                f"VizieR table VIII/100/gleamegc lacks column(s) {missing}"
            )

        def _col(name: str) -> np.ndarray:
            return np.asarray(np.ma.filled(np.ma.asarray(table[name], dtype=float), np.nan))

        if "GLEAM" in table.colnames:
            names = [str(n).strip() for n in np.ma.filled(table["GLEAM"].astype(str), "")]
            names = [n if n.upper().startswith("GLEAM") else f"GLEAM {n}" for n in names]
        else:
            names = [f"gleamegc_{i}" for i in range(len(table))]
        frame = pd.DataFrame(
            {
                "name": names,
                "ra_deg": _col("RAJ2000"),
                "dec_deg": _col("DEJ2000"),
                "flux_151mhz_jy": _col("Fint151"),
                "spectral_index": _col("alpha"),
            }
        )
        _write_csv_atomic(frame, cache_path)
    ds = read_catalog(cache_path, min_flux=min_flux, fmt="csv")
    ds.attrs["origin"] = (
        "VizieR VIII/100/gleamegc (Hurley-Walker et al. 2017) via astroquery, "
        f"cached in {cache_path.name}; " + ds.attrs["origin"]
    )
    return ds


# ---------------------------------------------------------------------------
# synthetic catalogue
# ---------------------------------------------------------------------------


def gleam_mask(
    ra_deg: np.ndarray,
    dec_deg: np.ndarray,
    *,
    dec_max: float = 30.0,
    b_min: float = 10.0,
) -> np.ndarray:
    """True where a J2000 position lies in the GLEAM extragalactic footprint.

    The footprint is approximated as ``Dec < dec_max`` and Galactic
    ``|b| > b_min`` (the Galactic latitude from astropy.coordinates).
    """
    from astropy import units as u
    from astropy.coordinates import SkyCoord

    ra_deg = np.asarray(ra_deg, float)
    dec_deg = np.asarray(dec_deg, float)
    b = SkyCoord(ra=ra_deg * u.deg, dec=dec_deg * u.deg, frame="icrs").galactic.b.deg
    return (dec_deg < dec_max) & (np.abs(b) > b_min)


def _synthetic_name(ra: float, dec: float) -> str:
    from astropy import units as u
    from astropy.coordinates import Angle

    hms = Angle(ra, u.deg).to_string(unit=u.hourangle, sep="", precision=0, pad=True)
    dms = Angle(dec, u.deg).to_string(unit=u.deg, sep="", precision=0, pad=True, alwayssign=True)
    return f"SYN J{hms}{dms}"


def synthetic_catalog(
    *,
    rng: np.random.Generator,
    min_flux: float = 15.0,
    max_flux: float | None = None,
    n_ref: float = GLEAM_N_ABOVE_15JY,
    s_ref: float = 15.0,
    slope: float = 3.1,
    alpha_mean: float = -0.80,
    alpha_std: float = 0.17,
    count: str = "poisson",
    dec_max: float = 30.0,
    b_min: float = 10.0,
    seed_label: str | int | None = None,
) -> xr.Dataset:
    """Draw a GLEAM-like catalogue of bright point sources.

    Sources are placed uniformly on the sphere within the GLEAM
    extragalactic footprint (Dec < +30 deg, Galactic |b| > 10 deg, see
    :func:`gleam_mask`); their 151 MHz fluxes follow the differential counts
    ``dN/dS ∝ S**-slope`` (GLEAM, valid above ~10 Jy), sampled by inverting
    the cumulative distribution above ``min_flux``; the spectral indices
    are normal, ``N(alpha_mean, alpha_std)``.

    The number of sources is tied to the catalogue, not to the exact area of
    the footprint: the expected count above ``min_flux`` is
    ``n_ref (min_flux / s_ref)**(1 - slope)`` with ``n_ref = 157`` components
    above 15 Jy in GLEAM's 7.56 sr survey area (the footprint used here is
    slightly larger, ~7.9 sr, as it ignores GLEAM's smaller excised
    regions). With ``count="poisson"`` (default) the number is a Poisson
    draw with that mean, as for a random patch of a real sky; with
    ``count="expected"`` it is fixed at the rounded expectation.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of all randomness; the result is a deterministic function of
        its state.
    min_flux : float, optional
        Lower flux limit at 151 MHz, Jy (must be >= 10 Jy, where the counts
        law applies, unless ``s_ref`` is lowered accordingly).
    max_flux : float, optional
        Upper flux limit, Jy (the power law is truncated there; default none).
    n_ref, s_ref : float, optional
        Expected number of sources above ``s_ref`` Jy.
    slope : float, optional
        Index of the differential counts, ``dN/dS ∝ S**-slope`` (> 1).
    alpha_mean, alpha_std : float, optional
        Mean and standard deviation of the spectral indices.
    count : {"poisson", "expected"}, optional
        How the number of sources is chosen (see above).
    dec_max, b_min : float, optional
        Footprint limits, deg.
    seed_label : str or int, optional
        Seed (or other label) to name in the ``origin`` attribute; the
        caller passes the seed it used to build ``rng``.

    Returns
    -------
    xarray.Dataset
        Catalogue with dim ``source`` sorted by decreasing flux, attribute
        ``origin`` stating that it is synthetic and naming ``seed_label``.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator")
    if slope <= 1.0:
        raise ValueError(f"slope must exceed 1 for a normalisable power law, got {slope}")
    if not (min_flux > 0 and np.isfinite(min_flux)):
        raise ValueError(f"min_flux must be positive and finite, got {min_flux}")
    if min_flux < 10.0 and s_ref >= 10.0:
        raise ValueError(
            f"min_flux = {min_flux} Jy is below 10 Jy, where the S^-{slope} counts of "
            "bright GLEAM sources no longer apply"
        )
    if max_flux is not None and not max_flux > min_flux:
        raise ValueError(f"max_flux ({max_flux}) must exceed min_flux ({min_flux})")
    if alpha_std < 0:
        raise ValueError(f"alpha_std must be non-negative, got {alpha_std}")
    if count not in ("poisson", "expected"):
        raise ValueError(f"count must be 'poisson' or 'expected', got {count!r}")
    if n_ref <= 0:
        raise ValueError(f"n_ref must be positive, got {n_ref}")

    gamma = slope - 1.0
    expected = n_ref * (min_flux / s_ref) ** (-gamma)
    if max_flux is not None:
        expected -= n_ref * (max_flux / s_ref) ** (-gamma)
    n_src = int(rng.poisson(expected)) if count == "poisson" else int(round(expected))

    # Positions: uniform on the sphere below dec_max, rejecting the plane.
    ra = np.empty(0)
    dec = np.empty(0)
    z_max = np.sin(np.radians(dec_max))
    while ra.size < n_src:
        n_try = max(64, int(1.3 * (n_src - ra.size)) + 16)
        z = rng.uniform(-1.0, z_max, n_try)
        ra_try = rng.uniform(0.0, 360.0, n_try)
        dec_try = np.degrees(np.arcsin(z))
        ok = gleam_mask(ra_try, dec_try, dec_max=dec_max, b_min=b_min)
        ra = np.concatenate([ra, ra_try[ok]])
        dec = np.concatenate([dec, dec_try[ok]])
    ra, dec = ra[:n_src], dec[:n_src]

    # Fluxes by inverse CDF of the (possibly truncated) power law.
    u = rng.uniform(0.0, 1.0, n_src)
    if max_flux is None:
        flux = min_flux * (1.0 - u) ** (-1.0 / gamma)
    else:
        lo, hi = min_flux ** (-gamma), max_flux ** (-gamma)
        flux = (lo - u * (lo - hi)) ** (-1.0 / gamma)
    alpha = rng.normal(alpha_mean, alpha_std, n_src)

    order = np.argsort(-flux, kind="stable")
    ra, dec, flux, alpha = ra[order], dec[order], flux[order], alpha[order]
    names = [_synthetic_name(r, d) for r, d in zip(ra, dec)]
    seed_text = "unspecified seed" if seed_label is None else f"seed {seed_label}"
    origin = (
        f"Synthetic GLEAM-like catalogue ({seed_text}): {n_src} point sources "
        f"above {min_flux:g} Jy at 151 MHz, uniform over Dec < {dec_max:g} deg and "
        f"|b| > {b_min:g} deg, dN/dS ∝ S^-{slope:g}, "
        f"{'Poisson' if count == 'poisson' else 'fixed'} count with mean "
        f"{expected:.1f} ({n_ref:g} above {s_ref:g} Jy), spectral index "
        f"N({alpha_mean:g}, {alpha_std:g}). Not real sources."
    )
    return _catalog_dataset(
        ra,
        dec,
        flux,
        alpha,
        names,
        origin=origin,
        min_flux=float(min_flux),
        synthetic=1,
        expected_count=float(expected),
    )


# ---------------------------------------------------------------------------
# spectra and field geometry
# ---------------------------------------------------------------------------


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
        raise ValueError(
            f"flux151 and alpha must be 1-D of equal length, got {flux151.shape} and {alpha.shape}"
        )
    if freqs.ndim != 1:
        raise ValueError(f"freqs must be 1-D, got shape {freqs.shape}")
    if not (np.all(np.isfinite(freqs)) and np.all(freqs > 0)):
        raise ValueError("freqs must be finite and positive (Hz)")
    if not ref_freq > 0:
        raise ValueError(f"ref_freq must be positive, got {ref_freq}")
    return flux151[None, :] * (freqs[:, None] / ref_freq) ** alpha[None, :]


def _check_radec(ra_deg, dec_deg) -> tuple[np.ndarray, np.ndarray]:
    ra = np.atleast_1d(np.asarray(ra_deg, float))
    dec = np.atleast_1d(np.asarray(dec_deg, float))
    if ra.shape != dec.shape or ra.ndim != 1:
        raise ValueError(
            f"ra_deg and dec_deg must be 1-D of equal length, got {ra.shape} and {dec.shape}"
        )
    if not (np.all(np.isfinite(ra)) and np.all(np.isfinite(dec))):
        raise ValueError("ra_deg and dec_deg must be finite")
    if np.any(np.abs(dec) > 90.0):
        raise ValueError("dec_deg must lie in [-90, 90]")
    return ra, dec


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
    nutation and aberration are ignored (see :func:`source_lmn_astropy`).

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
    ra, dec = _check_radec(ra_deg, dec_deg)
    if not (np.isfinite(lat_deg) and abs(lat_deg) <= 90.0):
        raise ValueError(f"lat_deg must lie in [-90, 90], got {lat_deg}")
    if not np.isfinite(ra0_deg):
        raise ValueError(f"ra0_deg must be finite, got {ra0_deg}")
    ha = np.radians(ra0_deg - ra)
    d = np.radians(dec)
    phi = np.radians(lat_deg)
    cd, sd = np.cos(d), np.sin(d)
    l = -cd * np.sin(ha)
    m = sd * np.cos(phi) - cd * np.sin(phi) * np.cos(ha)
    n = sd * np.sin(phi) + cd * np.cos(phi) * np.cos(ha)
    return np.stack([l, m, n], axis=-1)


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
    from astropy import units as u
    from astropy.time import Time
    from astropy.utils import iers

    if kind not in ("mean", "apparent"):
        raise ValueError(f"kind must be 'mean' or 'apparent', got {kind!r}")
    sidereal_day = 0.99726958 * u.day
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

    Compared with :func:`source_lmn`, astropy also applies precession and
    nutation to the epoch of date, annual and diurnal aberration, light
    deflection and polar motion. With the mean sidereal time and a date in
    2000 these move sources by at most ~30 arcsec (aberration, <= 20.5
    arcsec, dominates).

    Parameters and returns are as for :func:`source_lmn`, plus the observer
    longitude and height and the search start / sidereal-time kind of
    :func:`lst_time`.
    """
    from astropy import units as u
    from astropy.coordinates import AltAz, EarthLocation, SkyCoord
    from astropy.utils import iers

    ra, dec = _check_radec(ra_deg, dec_deg)
    if not (np.isfinite(lat_deg) and abs(lat_deg) <= 90.0):
        raise ValueError(f"lat_deg must lie in [-90, 90], got {lat_deg}")
    t = lst_time(ra0_deg, lon_deg=lon_deg, start=start, kind=kind)
    location = EarthLocation.from_geodetic(
        lon=lon_deg * u.deg, lat=lat_deg * u.deg, height=height_m * u.m
    )
    with iers.conf.set_temp("auto_download", False):
        coords = SkyCoord(ra=ra * u.deg, dec=dec * u.deg, frame="icrs")
        altaz = coords.transform_to(AltAz(obstime=t, location=location, pressure=0 * u.hPa))
        alt = altaz.alt.rad
        az = altaz.az.rad
    return np.stack(
        [np.cos(alt) * np.sin(az), np.cos(alt) * np.cos(az), np.sin(alt)], axis=-1
    )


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
    """The sources above the horizon, their directions and channel fluxes.

    Parameters
    ----------
    catalog : xarray.Dataset
        Catalogue as returned by :func:`read_catalog` or
        :func:`synthetic_catalog` (its ``ref_freq`` attribute is honoured,
        151 MHz if absent).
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
    lmn_all = source_lmn(
        catalog["ra"].values, catalog["dec"].values, ra0_deg=ra0_deg, lat_deg=lat_deg
    )
    up = above_horizon(lmn_all)
    flux = spectral_flux(
        catalog["flux"].values[up],
        catalog["spectral_index"].values[up],
        freqs,
        ref_freq=ref_freq,
    )
    if "name" in catalog:
        names = np.asarray(catalog["name"].values, dtype=str)[up]
    else:
        names = np.array([f"source_{i}" for i in np.flatnonzero(up)], dtype=str)
    return lmn_all[up], flux, names

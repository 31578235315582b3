"""Readers for the catalogue tables a user may have, behind :func:`read_catalog`.

Recognised table layouts, decided from the columns whatever the file format
(CSV, VOTable or FITS, taken from the suffix or sniffed from the first bytes):

* the project CSV: ``name, ra_deg, dec_deg, flux_151mhz_jy, spectral_index``
  (the layout of ``resources/gleam_bright.csv``);
* VizieR GLEAM EGC (VIII/100/gleamegc): ``RAJ2000, DEJ2000, Fint151, alpha``
  (and ``GLEAM`` for the name);
* G4Jy (VIII/105 FITS): ``GLEAM_RAJ2000, GLEAM_DEJ2000, int_flux_151,
  GLEAM_alpha`` (and ``GLEAM_name``).

Every failure (unreadable or empty file, missing or non-numeric column, bad
row) is a :class:`ValueError` whose message names the file, and the column or
row at fault.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr
from astropy.coordinates import Angle
from astropy.table import Table
from scipy.spatial import cKDTree

from nonred.sky.catalog import catalog_dataset, describe_selection

# Columns of each recognised table layout: (ra, dec, flux, alpha), the
# candidate name columns (first match wins) and a label for messages.
SCHEMAS: dict[str, dict[str, object]] = {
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
#: Layouts that are GLEAM tables whatever their source names.
GLEAM_SCHEMAS = ("gleamegc", "g4jy")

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
_EXPECTED = "expected a table with columns " + ", ".join(("name",) + SCHEMAS["csv"]["columns"])


@dataclass(frozen=True)
class _Table:
    """The four physical columns of a catalogue, its names and where they came from."""

    ra: np.ndarray
    dec: np.ndarray
    flux: np.ndarray
    alpha: np.ndarray
    names: np.ndarray
    schema: str
    columns: tuple[str, str, str, str]


# ---------------------------------------------------------------------------
# file format and raw columns
# ---------------------------------------------------------------------------


def detect_format(path: Path, fmt: str | None) -> str:
    """Return ``"csv"``, ``"votable"`` or ``"fits"`` for a catalogue file.

    An explicit ``fmt`` wins; otherwise the suffix (``.gz`` ignored) decides,
    and a file with an unknown suffix is sniffed (FITS and XML signatures,
    else CSV).
    """
    if fmt is not None:
        key = fmt.lower()
        if key not in ("csv", "votable", "fits"):
            raise ValueError(f"unknown catalogue format {fmt!r}; use 'csv', 'votable' or 'fits'")
        return key
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] == ".gz" and len(suffixes) > 1:
        suffixes = suffixes[:-1]
    if suffixes and suffixes[-1] in _SUFFIX_FORMAT:
        return _SUFFIX_FORMAT[suffixes[-1]]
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


def read_columns(path: Path, fmt: str) -> dict[str, np.ndarray]:
    """Read a table file into a dict of 1-D numpy arrays (masked values become NaN or ``""``)."""
    if not path.is_file():
        raise ValueError(f"cannot read catalogue file {path}: no such file")
    if path.stat().st_size == 0:
        raise ValueError(f"catalogue file {path} is empty (0 bytes); {_EXPECTED}")
    if fmt == "csv":
        return _read_csv_columns(path)
    try:
        table = Table.read(path, format=fmt)
    except Exception as exc:  # any parser or I/O error of astropy
        raise ValueError(f"cannot read catalogue file {path} as {fmt}: {exc}") from exc
    return {col: _unmask(table[col]) for col in table.colnames if table[col].ndim == 1}


def _read_csv_columns(path: Path) -> dict[str, np.ndarray]:
    """Columns of a CSV file (``#`` starts a comment)."""
    try:
        frame = pd.read_csv(path, comment="#", skipinitialspace=True)
    except pd.errors.EmptyDataError as exc:
        raise ValueError(
            f"catalogue file {path} has no header line (only blank or comment lines); {_EXPECTED}"
        ) from exc
    except Exception as exc:  # any parser or I/O error of pandas
        raise ValueError(f"cannot read catalogue file {path} as csv: {exc}") from exc
    return {str(c).strip(): frame[c].to_numpy() for c in frame.columns}


def _unmask(data) -> np.ndarray:
    """Return a table column as a plain array: bytes decoded, masked entries NaN (numbers) or ``""`` (text)."""
    mask = np.ma.getmaskarray(data)
    values = np.asarray(np.ma.getdata(data))
    if values.dtype.kind == "S":
        values = np.char.decode(values, "utf-8")
    if not mask.any():
        return values
    values = values.copy()
    if values.dtype.kind in "iu":
        values = values.astype(float)
    if values.dtype.kind in "fc":
        values[mask] = np.nan
    elif values.dtype.kind in "UO":
        values = values.astype(object)
        values[mask] = ""
    return values


# ---------------------------------------------------------------------------
# layout and column conversion
# ---------------------------------------------------------------------------


def match_schema(columns: dict[str, np.ndarray], path: Path) -> str:
    """Pick the table layout whose columns are all present, or name the missing ones of the closest."""
    present = set(columns)
    best, best_missing = None, None
    for key, schema in SCHEMAS.items():
        missing = [c for c in schema["columns"] if c not in present]
        if not missing:
            return key
        if best_missing is None or len(missing) < len(best_missing):
            best, best_missing = key, missing
    label = SCHEMAS[best]["label"]
    raise ValueError(
        f"catalogue {path} is missing column(s) {', '.join(map(repr, best_missing))} "
        f"(closest layout: {label}; columns found: {sorted(present)})"
    )


def _as_float(values: np.ndarray, column: str, path: Path) -> np.ndarray:
    """Return a column as floats, or raise an error naming it."""
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"column {column!r} of catalogue {path} is not numeric: {exc}") from exc


def _as_degrees(values: np.ndarray, column: str, path: Path, *, is_ra: bool) -> np.ndarray:
    """Numeric degrees, or sexagesimal strings (RA in hours) parsed by astropy."""
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        pass
    try:
        return Angle(np.asarray(values, dtype=str), unit="hourangle" if is_ra else "deg").deg
    except Exception as exc:
        raise ValueError(f"column {column!r} of catalogue {path} is neither degrees nor sexagesimal: {exc}") from exc


def _source_names(columns: dict[str, np.ndarray], schema: str, path: Path, n_rows: int) -> np.ndarray:
    """Source names from the layout's name column (GLEAM EGC names get their ``GLEAM`` prefix), else numbered."""
    name_col = next((c for c in SCHEMAS[schema]["names"] if c in columns), None)
    if name_col is None:
        return np.array([f"{path.stem}_{i}" for i in range(n_rows)], dtype=object)
    names = [str(v).strip() for v in columns[name_col]]
    if schema == "gleamegc":
        names = [n if n.upper().startswith("GLEAM") or not n else f"GLEAM {n}" for n in names]
    return np.array(names, dtype=object)


def _load_table(path: Path, fmt: str | None) -> tuple[_Table, str]:
    """Read a file into a :class:`_Table` of the layout it matches; also return the file format."""
    file_format = detect_format(path, fmt)
    columns = read_columns(path, file_format)
    schema = match_schema(columns, path)
    ra_col, dec_col, flux_col, alpha_col = SCHEMAS[schema]["columns"]
    ra = _as_degrees(columns[ra_col], ra_col, path, is_ra=True)
    table = _Table(
        ra=ra,
        dec=_as_degrees(columns[dec_col], dec_col, path, is_ra=False),
        flux=_as_float(columns[flux_col], flux_col, path),
        alpha=_as_float(columns[alpha_col], alpha_col, path),
        names=_source_names(columns, schema, path, ra.size),
        schema=schema,
        columns=(ra_col, dec_col, flux_col, alpha_col),
    )
    return table, file_format


# ---------------------------------------------------------------------------
# row checks and selection
# ---------------------------------------------------------------------------


def _row_label(i: int, names: np.ndarray) -> str:
    """``"row i (name)"``, for messages."""
    name = str(names[i]).strip()
    return f"row {i}" + (f" ({name})" if name else "")


def _check_positions(table: _Table, path: Path) -> None:
    """Require rows, RA in [0, 360) and Dec in [-90, 90]; a bad row is named."""
    if table.ra.size == 0:
        raise ValueError(f"catalogue {path} has column names but no rows of data")
    ra_col, dec_col = table.columns[:2]
    checks = (
        (table.ra, ra_col, ~np.isfinite(table.ra) | (table.ra < 0.0) | (table.ra >= 360.0), "[0, 360)"),
        (table.dec, dec_col, ~np.isfinite(table.dec) | (np.abs(table.dec) > 90.0), "[-90, 90]"),
    )
    for values, column, bad, interval in checks:
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"catalogue {path}: {_row_label(i, table.names)} has {column} = {float(values[i])!r}, "
                f"outside {interval} deg ({int(bad.sum())} bad row(s))"
            )


#: Two catalogue rows closer than this on the sky are the same source, arcsec.
DUPLICATE_ARCSEC = 1.0


def _bad_fluxes(table: _Table, path: Path, *, bad_flux: str) -> np.ndarray:
    """Mask of NaN or non-positive fluxes; an error naming the first one unless ``bad_flux="drop"``."""
    bad = ~np.isfinite(table.flux) | (table.flux <= 0.0)
    if bad.any() and bad_flux != "drop":
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"catalogue {path}: {_row_label(i, table.names)} has {table.columns[2]} = {float(table.flux[i])!r}; "
            f"fluxes must be finite and positive ({int(bad.sum())} bad row(s); set sky.bad_flux: drop in the "
            "config to discard them)"
        )
    return bad


def _check_duplicates(table: _Table, keep: np.ndarray, path: Path, *, arcsec: float = DUPLICATE_ARCSEC) -> None:
    """Refuse a source listed twice among the rows kept: the same name, or positions within ``arcsec``.

    A duplicate would be summed twice, doubling that source's flux; the
    message names the first few pairs of rows (0-based data rows of the file).
    """
    rows = np.flatnonzero(keep)
    pairs: list[tuple[int, int, str]] = []
    first: dict[str, int] = {}
    for i in rows:
        name = str(table.names[i]).strip()
        if name and name in first:
            pairs.append((first[name], int(i), "same name"))
        elif name:
            first[name] = int(i)
    ra, dec = np.radians(table.ra[rows]), np.radians(table.dec[rows])
    xyz = np.column_stack([np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra), np.sin(dec)])
    chord = 2.0 * np.sin(np.radians(arcsec / 3600.0) / 2.0)
    for a, b in sorted(cKDTree(xyz).query_pairs(chord)):
        i, j = int(rows[a]), int(rows[b])
        if not any({i, j} == {p, q} for p, q, _ in pairs):
            pairs.append((i, j, f"within {arcsec:g} arcsec"))
    if pairs:
        shown = "; ".join(
            f"{_row_label(i, table.names)} and {_row_label(j, table.names)}: {why}" for i, j, why in pairs[:5]
        )
        more = f" and {len(pairs) - 5} more" if len(pairs) > 5 else ""
        raise ValueError(
            f"catalogue {path} lists a source twice ({shown}{more}); its flux would be counted twice. "
            "Remove the duplicate rows from the file"
        )


def _select(table: _Table, bad: np.ndarray, path: Path, *, min_flux: float) -> tuple[np.ndarray, int]:
    """Rows kept (good flux above ``min_flux``, finite index) and the number lacking only the index."""
    bright = ~bad & (table.flux > min_flux)
    keep = bright & np.isfinite(table.alpha)
    if not keep.any():
        raise ValueError(
            f"catalogue {path}: no source has {table.columns[2]} > {min_flux} Jy and a finite "
            f"{table.columns[3]} ({table.ra.size} rows read)"
        )
    return keep, int((bright & ~keep).sum())


# ---------------------------------------------------------------------------
# descriptions
# ---------------------------------------------------------------------------


def _origin(
    table: _Table, path: Path, file_format: str, *, n_keep: int, n_no_alpha: int, n_bad: int, min_flux: float
) -> str:
    """Describe the technical provenance: layout, file, columns and counts."""
    flux_col, alpha_col = table.columns[2:]
    dropped = f"; {n_bad} rows with non-positive or NaN flux dropped" if n_bad else ""
    return (
        f"{SCHEMAS[table.schema]['label']} read from {path.name} ({file_format}): "
        f"{n_keep} of {table.ra.size} sources with {flux_col} > {min_flux:g} Jy "
        f"and a finite {alpha_col} ({n_no_alpha} above the flux limit lack a spectral index{dropped})."
    )


def is_gleam(schema: str, names: np.ndarray) -> bool:
    """Whether a table is GLEAM: a GLEAM VizieR layout, or every source named ``GLEAM J...``."""
    if schema in GLEAM_SCHEMAS:
        return True
    names = [str(n).strip().upper() for n in names]
    return bool(names) and all(n.startswith("GLEAM J") for n in names)


def _label(table: _Table, keep: np.ndarray, path: Path, *, min_flux: float) -> str:
    """Say what the sky is, in words: ``"GLEAM, 126 sources > 15 Jy at 151 MHz"`` (else the file's name)."""
    sky = "GLEAM" if is_gleam(table.schema, table.names[keep]) else path.name
    return f"{sky}, {describe_selection(int(keep.sum()), min_flux=min_flux)}"


# ---------------------------------------------------------------------------
# the reader
# ---------------------------------------------------------------------------


def read_catalog(
    path: str | os.PathLike,
    *,
    min_flux: float = 15.0,
    fmt: str | None = None,
    bad_flux: str = "raise",
) -> xr.Dataset:
    """Read a point-source catalogue (any layout of the module docstring) and keep the bright sources.

    Parameters
    ----------
    path : path-like
        CSV, VOTable or FITS table.
    min_flux : float, optional
        Keep sources with 151 MHz flux strictly above this, Jy.
    fmt : {"csv", "votable", "fits"}, optional
        File format; by default taken from the suffix, or sniffed.
    bad_flux : {"raise", "error", "drop"}, optional
        Rows whose flux is NaN or not positive: ``"raise"`` (default; or its
        synonym ``"error"``, the config's spelling) treats them as a
        malformed catalogue; ``"drop"`` discards them (the full GLEAM EGC has
        such sub-band fluxes for faint sources) and records how many in the
        attribute ``n_bad_flux``. The pipeline passes config ``sky.bad_flux``.

    Returns
    -------
    xarray.Dataset
        Catalogue with dim ``source`` (see :mod:`nonred.sky`), in file order,
        restricted to ``flux > min_flux`` and a finite spectral index;
        attributes ``origin`` (provenance) and ``label`` (plain words, GLEAM
        recognised from the layout or the source names, else the file name).

    Raises
    ------
    ValueError
        Unreadable, empty or header-only file (named), missing column (named,
        with the file), non-numeric column, NaN or non-positive flux, RA
        outside [0, 360) or Dec outside [-90, 90] (the row is named), no
        source left after selection, or a source kept twice (the same name,
        or two positions within :data:`DUPLICATE_ARCSEC`; both rows named).
    """
    path = Path(path)
    if bad_flux not in ("raise", "error", "drop"):
        raise ValueError(f"bad_flux must be 'error' (or 'raise') or 'drop', got {bad_flux!r}")
    if not np.isfinite(min_flux):
        raise ValueError(f"min_flux must be finite, got {min_flux!r}")
    table, file_format = _load_table(path, fmt)
    _check_positions(table, path)
    bad = _bad_fluxes(table, path, bad_flux=bad_flux)
    keep, n_no_alpha = _select(table, bad, path, min_flux=min_flux)
    _check_duplicates(table, keep, path)
    n_bad = int(bad.sum())
    origin = _origin(
        table, path, file_format, n_keep=int(keep.sum()), n_no_alpha=n_no_alpha, n_bad=n_bad, min_flux=min_flux
    )
    return catalog_dataset(
        table.ra[keep],
        table.dec[keep],
        table.flux[keep],
        table.alpha[keep],
        table.names[keep],
        origin=origin,
        label=_label(table, keep, path, min_flux=min_flux),
        min_flux=float(min_flux),
        n_bad_flux=n_bad,
        source_file=str(path),
    )

"""Optional download of the bright GLEAM EGC sources from VizieR (needs astroquery)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from nonred.sky.catalog import describe_selection
from nonred.sky.readers import read_catalog

#: VizieR table of the GLEAM extragalactic catalogue (Hurley-Walker et al. 2017).
GLEAMEGC = "VIII/100/gleamegc"
_QUERY_COLUMNS = ["GLEAM", "RAJ2000", "DEJ2000", "Fint151", "alpha"]


def _write_csv_atomic(frame: pd.DataFrame, path: Path) -> None:
    """Write ``frame`` as CSV through a temporary file, so ``path`` is complete or absent."""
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


def _query_gleamegc(*, min_flux: float, timeout: float):
    """All VIII/100/gleamegc rows with ``Fint151 > min_flux`` as an astropy Table."""
    try:
        from astroquery.vizier import Vizier
    except ImportError as exc:
        raise ImportError(
            "fetch_vizier_gleam needs astroquery (the optional 'vizier' extra: "
            "pip install 'nonred[vizier]' or pip install astroquery); "
            "alternatively point the pipeline at a local GLEAM table"
        ) from exc
    vizier = Vizier(columns=_QUERY_COLUMNS, column_filters={"Fint151": f">{min_flux}"}, row_limit=-1)
    vizier.TIMEOUT = timeout
    result = vizier.get_catalogs(GLEAMEGC)
    if len(result) == 0:
        raise ValueError(f"VizieR returned no table for {GLEAMEGC}")
    table = result[0]
    missing = [c for c in _QUERY_COLUMNS[1:] if c not in table.colnames]
    if missing:
        raise ValueError(f"VizieR table {GLEAMEGC} lacks column(s) {missing}")
    return table


def _project_frame(table) -> pd.DataFrame:
    """Convert a gleamegc table to the project CSV layout (names prefixed ``GLEAM``, masked values NaN)."""

    def column(name: str) -> np.ndarray:
        return np.asarray(np.ma.filled(np.ma.asarray(table[name], dtype=float), np.nan))

    if "GLEAM" in table.colnames:
        names = [str(n).strip() for n in np.ma.filled(table["GLEAM"].astype(str), "")]
        names = [n if n.upper().startswith("GLEAM") else f"GLEAM {n}" for n in names]
    else:
        names = [f"gleamegc_{i}" for i in range(len(table))]
    return pd.DataFrame(
        {
            "name": names,
            "ra_deg": column("RAJ2000"),
            "dec_deg": column("DEJ2000"),
            "flux_151mhz_jy": column("Fint151"),
            "spectral_index": column("alpha"),
        }
    )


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
        The catalogue, as returned by :func:`~nonred.sky.readers.read_catalog` on the
        cache, with ``label`` "GLEAM, ...".

    Raises
    ------
    ImportError
        astroquery is not installed (``pip install nonred[vizier]``).
    ValueError
        The query returned no table or missed a needed column.
    """
    cache_path = Path(cache_path)
    if not cache_path.exists():
        table = _query_gleamegc(min_flux=min_flux, timeout=timeout)
        _write_csv_atomic(_project_frame(table), cache_path)
    ds = read_catalog(cache_path, min_flux=min_flux, fmt="csv")
    ds.attrs["origin"] = (
        f"VizieR {GLEAMEGC} (Hurley-Walker et al. 2017) via astroquery, cached in {cache_path.name}; "
        + ds.attrs["origin"]
    )
    ds.attrs["label"] = f"GLEAM, {describe_selection(ds.sizes['source'], min_flux=min_flux)}"
    return ds

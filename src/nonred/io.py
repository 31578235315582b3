"""Reading and writing the pipeline's netCDF and CSV files.

Every file is written to a temporary name in its destination folder and
renamed into place, so an interrupted rule never leaves a half-written
output behind. Files are written with the h5netcdf engine (byte-for-byte
reproducible) and read with the netCDF4 engine and ``auto_complex=True``,
which is also how any user reads them. Every netCDF file carries the attributes
``config_sha256`` (of the resolved configuration) and ``nonred_version``,
and every variable a ``units`` attribute; besides, the versions of the key
packages (``numpy_version``, ``scipy_version``, ``numba_version``, ``astropy_version``,
``xarray_version``, ``snakemake_version``). CSV files get the same
provenance in a JSON side file ``{name}.provenance.json``.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import os
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from nonred import __version__

__all__ = [
    "CorruptFileError",
    "config_sha256",
    "file_sha256",
    "KEY_PACKAGES",
    "package_versions",
    "version_attrs",
    "write_dataset",
    "read_dataset",
    "write_csv",
    "provenance_path",
    "write_text",
    "atomic_path",
    "MissingUnitsError",
]


#: Packages whose versions every output records (besides ``nonred_version``).
KEY_PACKAGES = ("numpy", "scipy", "numba", "astropy", "xarray", "snakemake")


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes, hex (read in 1 MiB blocks): a beam file's, a fetched archive's."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@functools.cache
def package_versions(packages: tuple[str, ...] = KEY_PACKAGES) -> dict[str, str]:
    """Installed versions of the key packages.

    Parameters
    ----------
    packages : tuple of str
        Distribution names.

    Returns
    -------
    dict
        Name -> version string (``"not installed"`` for a missing one).
    """
    out = {}
    for name in packages:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def version_attrs() -> dict[str, str]:
    """Provenance attributes: ``nonred_version`` and ``{package}_version`` of each key package."""
    return {"nonred_version": __version__, **{f"{k}_version": v for k, v in package_versions().items()}}


class MissingUnitsError(ValueError):
    """A variable or coordinate to be written has no ``units`` attribute."""


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def config_sha256(config: Mapping[str, Any]) -> str:
    """SHA-256 of a configuration, independent of key order.

    Parameters
    ----------
    config : mapping
        The resolved configuration (nested dicts, lists and scalars).

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    text = json.dumps(_jsonable(config), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def current_umask() -> int:
    """The process's file-creation mask (read without changing it for longer than a call)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class atomic_path:
    """Context manager giving a temporary path that is renamed on success.

    Examples
    --------
    >>> with atomic_path("out.csv") as tmp:  # doctest: +SKIP
    ...     frame.to_csv(tmp)
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.tmp: Path | None = None

    def __enter__(self) -> Path:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp")
        # mkstemp creates the file 0600; give it the mode an ordinary open() would.
        os.fchmod(fd, 0o666 & ~current_umask())
        os.close(fd)
        self.tmp = Path(tmp)
        return self.tmp

    def __exit__(self, exc_type, exc, tb) -> None:
        assert self.tmp is not None
        if exc_type is None:
            os.replace(self.tmp, self.path)
        else:
            self.tmp.unlink(missing_ok=True)


def _check_units(ds: xr.Dataset) -> None:
    missing = [str(n) for n, v in ds.variables.items() if "units" not in v.attrs and v.dtype.kind not in "USO"]
    if missing:
        raise MissingUnitsError(f"variables without a 'units' attribute: {', '.join(sorted(missing))}")


def write_dataset(
    ds: xr.Dataset, path: str | os.PathLike, *, config: Mapping[str, Any] | None = None, config_hash: str | None = None
) -> None:
    """Write a dataset to netCDF atomically, stamped with provenance.

    Parameters
    ----------
    ds : xarray.Dataset
        Every numeric variable and coordinate must carry ``units``.
    path : path-like
        Destination ``.nc`` file.
    config : mapping, optional
        Resolved configuration; its hash becomes ``config_sha256``.
    config_hash : str, optional
        The hash itself, if already computed (takes precedence).

    Raises
    ------
    MissingUnitsError
        If a numeric variable has no ``units`` attribute.
    """
    _check_units(ds)
    out = ds.copy()
    if config_hash is None:
        config_hash = config_sha256(config) if config is not None else "unknown"
    out.attrs = {**ds.attrs, "config_sha256": config_hash, **version_attrs()}
    # netCDF cannot store None or bool attributes: make them explicit strings.
    for key, value in list(out.attrs.items()):
        if value is None:
            out.attrs[key] = "none"
        elif isinstance(value, (bool, np.bool_)):
            out.attrs[key] = int(value)
    for name, var in out.variables.items():
        if var.dtype == bool:
            out[name] = var.astype(np.int8)
            out[name].attrs = {**var.attrs, "flag_meaning": "boolean stored as int8"}
    with atomic_path(path) as tmp:
        # h5netcdf (on h5py) stores complex values as the same two-field
        # compound type that the netCDF4 engine reads with auto_complex=True,
        # but, unlike the netCDF-C library, without HDF5 object timestamps:
        # the same dataset always gives the same bytes.
        out.to_netcdf(tmp, engine="h5netcdf")


class CorruptFileError(OSError):
    """A pipeline file exists but cannot be read; the message names it and says what to do."""


def read_dataset(
    path: str | os.PathLike, *, variables: Iterable[str] | None = None, drop: Iterable[str] = ()
) -> xr.Dataset:
    """Read a pipeline netCDF file into memory (complex-aware).

    Variables written as booleans (int8 with a ``flag_meaning``) come back
    as booleans.

    Parameters
    ----------
    path : str or path
    variables : iterable of str, optional
        Read only these data variables (those absent from the file are
        skipped), with the coordinates and all attributes; default every
        variable. A rule that needs a few arrays of a large file reads only
        those.
    drop : iterable of str, optional
        Data variables not to read (those absent from the file are ignored).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    CorruptFileError
        If the file cannot be read as netCDF (truncated by a killed job, a
        full disk, a partial copy): the message names it and says to delete
        it and rerun Snakemake, which rebuilds it.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such pipeline file: {path}")
    try:
        with xr.open_dataset(path, engine="netcdf4", auto_complex=True) as ds:
            wanted = (set(ds.data_vars) if variables is None else set(variables)) - set(drop)
            ds = ds.drop_vars([v for v in ds.data_vars if v not in wanted])
            ds = ds.load()
    except (OSError, RuntimeError, ValueError) as err:
        if isinstance(err, FileNotFoundError):
            raise
        raise CorruptFileError(
            f"cannot read {path} as netCDF ({type(err).__name__}: {err}); the file is truncated or corrupt "
            f"(a job killed while writing, a full disk, a partial copy). Delete it (rm {path}) and rerun "
            "Snakemake, which rebuilds it"
        ) from err
    for name, var in ds.variables.items():
        if var.attrs.get("flag_meaning") == "boolean stored as int8":
            attrs = {k: v for k, v in var.attrs.items() if k != "flag_meaning"}
            ds[name] = var.astype(bool)
            ds[name].attrs = attrs
    return ds


def provenance_path(path: str | os.PathLike) -> Path:
    """The provenance side file of a CSV file: ``{name}.provenance.json`` beside it."""
    path = Path(path)
    return path.with_name(path.name + ".provenance.json")


def write_csv(
    frame: pd.DataFrame,
    path: str | os.PathLike,
    *,
    float_format: str | None = None,
    config_hash: str | None = None,
) -> None:
    """Write a table to CSV atomically (no index column), with a provenance side file.

    A CSV file has no place for attributes, so the versions (:func:`version_attrs`)
    and ``config_sha256`` (``"unknown"`` if not given) go to the JSON file
    :func:`provenance_path` beside it; the CSV itself stays a plain table.
    """
    meta = {"config_sha256": config_hash or "unknown", **version_attrs()}
    with atomic_path(provenance_path(path)) as tmp:
        tmp.write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False, float_format=float_format, lineterminator="\n")


def write_text(text: str, path: str | os.PathLike) -> None:
    """Write a text file atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)

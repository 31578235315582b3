"""The fiducial 21 cm signal: a 21cmFAST coeval box and its power spectrum.

The paper (Sec. 2.4, Fig. 5) compares foreground leakage with a fiducial
reionisation signal from 21cmFAST: the three-parameter model with
ionising efficiency ``zeta = 20``, mean free path ``R_mfp = 15 Mpc`` and
minimum virial temperature ``T_vir = 2e4 K``, at ``z ~ 8.5`` where the box
is about half neutral. This module

* measures the spherically averaged power of a brightness-temperature box
  (:func:`spherical_power`);
* runs 21cmFAST (an optional dependency) and returns the measured spectrum
  with its provenance (:func:`run_21cmfast`);
* writes and reads the committed table ``resources/eor21cmfast_z8.5.csv``
  (:func:`write_signal_table`, :func:`read_signal_table`), a CSV whose
  commented header carries the metadata;
* turns the table into the pipeline's ``results/signal/eor21.nc`` dataset
  (:func:`signal_dataset`) and evaluates ``P(k)`` anywhere
  (:func:`signal_power_at`).

Conventions
-----------
The box is in comoving Mpc (21cmFAST's unit, no ``h``); the outputs are
in ``h/Mpc`` for ``k``, ``mK^2`` for the dimensionless spectrum
``Delta^2(k) = k^3 P(k) / (2 pi^2)`` (which does not depend on the unit of
length), and ``mK^2 (Mpc/h)^3`` for ``P(k)``. The Fourier convention is
``T~(k) = dV sum_x T(x) exp(-i k.x)`` and ``P(k) = <|T~(k)|^2> / V``, so a
white-noise box of variance ``s^2`` with ``N`` cells of total volume ``V``
has ``P = s^2 V / N``. The brightness temperature is the real-space box of
the coeval run: no redshift-space distortions are applied, in keeping with
the paper's assumption that the signal is statistically isotropic.
"""

from __future__ import annotations

import io
import json
import math
import os
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from nonred import __version__

__all__ = [
    "spherical_power",
    "run_21cmfast",
    "write_signal_table",
    "read_signal_table",
    "signal_dataset",
    "signal_power_at",
    "TABLE_COLUMNS",
    "TABLE_UNITS",
    "INSTALL_HINT",
]

#: Columns of the committed signal table, in order.
TABLE_COLUMNS = ("k", "delta2", "n_modes")
#: Units of the table's columns.
TABLE_UNITS = {"k": "h/Mpc", "delta2": "mK^2", "n_modes": "1"}
#: Columns a table must have (``n_modes`` is optional).
_REQUIRED_COLUMNS = ("k", "delta2")

#: How to get the optional 21cmFAST dependency (also used in the ImportError).
INSTALL_HINT = (
    "21cmFAST is an optional dependency of nonred: install it with "
    "`pip install 'nonred[signal]'` (or `pip install 21cmFAST==4.1.1`) on "
    "Python 3.11, after installing the C libraries it builds against "
    "(Debian/Ubuntu: `apt-get install -y libfftw3-dev libgsl-dev pkg-config`)."
)

_POWER_UNITS = "mK^2 (Mpc/h)^3"
#: Fourier modes binned at a time by :func:`spherical_power` (bounds its temporaries).
_BIN_CHUNK_MODES = 1 << 21


# ---------------------------------------------------------------------------
# Power spectrum of a box
# ---------------------------------------------------------------------------


def _box_lengths(box_length_mpc: float | Any, ndim: int) -> np.ndarray:
    lengths = np.atleast_1d(np.asarray(box_length_mpc, dtype=float))
    if lengths.size == 1:
        lengths = np.repeat(lengths, ndim)
    if lengths.shape != (ndim,):
        raise ValueError(f"box_length_mpc must be a scalar or one length per axis ({ndim}), got shape {lengths.shape}")
    if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise ValueError(f"box_length_mpc must be positive and finite, got {lengths.tolist()}")
    return lengths


def spherical_power(
    box: np.ndarray,
    box_length_mpc: float | Any,
    *,
    n_bins: int = 30,
    h: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Spherically averaged dimensionless power spectrum of a 3-D box.

    The mean is removed, the box is Fourier transformed with
    :func:`numpy.fft.rfftn`, and ``|T~|^2 / V`` is averaged over the modes
    in each of ``n_bins`` logarithmic shells spanning the fundamental mode
    ``2 pi / L`` (of the longest side) to the Nyquist wavenumber
    ``pi / dx`` (of the coarsest axis); modes beyond the Nyquist (the
    corners of the cube) are not used, and shells with no mode are
    dropped. Each rfft mode is counted with its multiplicity (2 for
    modes whose conjugate is not stored, 1 on the ``k_last = 0`` and
    Nyquist planes), so the averages equal those over the full FFT.

    Parameters
    ----------
    box : ndarray, shape (n_x, n_y, n_z)
        Real brightness-temperature box (mK); must be finite.
    box_length_mpc : float or sequence of 3 floats
        Comoving side length(s) in Mpc (no ``h``).
    n_bins : int, optional
        Number of logarithmic shells before empty ones are dropped.
    h : float
        Dimensionless Hubble parameter used to express ``k`` in ``h/Mpc``
        (``k[h/Mpc] = k[1/Mpc] / h``). ``Delta^2`` does not depend on it.

    Returns
    -------
    k_h : ndarray
        Mean ``|k|`` of the modes in each non-empty shell, h/Mpc, increasing.
    delta2 : ndarray
        ``Delta^2 = k^3 P / (2 pi^2)`` in mK^2 (box units squared), with
        ``k`` and ``P`` the shell means (so ``2 pi^2 delta2 / k^3`` gives
        back the mean power of the shell).
    n_modes : ndarray of int
        Number of Fourier modes (full-FFT count) in each shell.

    Raises
    ------
    ValueError
        If the box is not a finite real 3-D array with at least 4 cells
        per axis, if a length or ``h`` is not positive, or ``n_bins < 1``.
    """
    box = np.asarray(box)
    if box.ndim != 3:
        raise ValueError(f"box must be a 3-D array, got {box.ndim} dimensions")
    if np.iscomplexobj(box):
        raise ValueError("box must be real (a brightness temperature), got a complex array")
    if min(box.shape) < 4:
        raise ValueError(f"box needs at least 4 cells per axis, got shape {box.shape}")
    if not np.all(np.isfinite(box)):
        raise ValueError("box contains NaN or infinite values")
    if not (isinstance(n_bins, (int, np.integer)) and n_bins >= 1):
        raise ValueError(f"n_bins must be a positive integer, got {n_bins!r}")
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"h must be positive and finite, got {h!r}")
    lengths = _box_lengths(box_length_mpc, 3)
    shape = np.array(box.shape)
    cell = lengths / shape
    volume = float(np.prod(lengths))
    cell_volume = float(np.prod(cell))

    field = box.astype(np.float64) - box.mean(dtype=np.float64)
    power = np.abs(np.fft.rfftn(field)) ** 2 * (cell_volume**2 / volume)

    kx = 2 * np.pi * np.fft.fftfreq(box.shape[0], d=cell[0])
    ky = 2 * np.pi * np.fft.fftfreq(box.shape[1], d=cell[1])
    kz = 2 * np.pi * np.fft.rfftfreq(box.shape[2], d=cell[2])
    # rfftn keeps k_z >= 0 only: every other mode stands for itself and its conjugate
    weight = np.full(kz.shape, 2.0)
    weight[0] = 1.0
    if box.shape[2] % 2 == 0:
        weight[-1] = 1.0

    k_fund = 2 * np.pi / lengths.max()
    k_nyq = np.pi / cell.max()
    edges = np.geomspace(k_fund, k_nyq, n_bins + 1)
    edges[0] *= 1 - 1e-9  # keep the fundamental and Nyquist modes despite round-off
    edges[-1] *= 1 + 1e-9
    n_modes = np.zeros(n_bins)
    k_sum = np.zeros(n_bins)
    p_sum = np.zeros(n_bins)
    kyz2 = ky[:, None] ** 2 + kz[None, :] ** 2
    w_yz = np.broadcast_to(weight[None, :], kyz2.shape)
    # bin slab by slab along the first axis to bound the memory of the temporaries
    step = max(1, _BIN_CHUNK_MODES // kyz2.size)
    for i0 in range(0, kx.size, step):
        sl = slice(i0, i0 + step)
        kmag = np.sqrt(kx[sl, None, None] ** 2 + kyz2[None, :, :]).ravel()
        w = np.broadcast_to(w_yz, (kx[sl].size, *kyz2.shape)).ravel()
        idx = np.digitize(kmag, edges) - 1  # -1 below, n_bins above the range
        inside = (idx >= 0) & (idx < n_bins) & (kmag > 0)
        idx, w = idx[inside], w[inside]
        n_modes += np.bincount(idx, weights=w, minlength=n_bins)
        k_sum += np.bincount(idx, weights=w * kmag[inside], minlength=n_bins)
        p_sum += np.bincount(idx, weights=w * power[sl].ravel()[inside], minlength=n_bins)

    filled = n_modes > 0
    k_mean = k_sum[filled] / n_modes[filled]
    p_mean = p_sum[filled] / n_modes[filled]
    delta2 = k_mean**3 * p_mean / (2 * np.pi**2)
    return k_mean / h, delta2, np.rint(n_modes[filled]).astype(np.int64)


# ---------------------------------------------------------------------------
# 21cmFAST
# ---------------------------------------------------------------------------


def _import_py21cmfast():
    try:
        import py21cmfast  # noqa: PLC0415
    except ImportError as err:
        raise ImportError(
            f"run_21cmfast needs the py21cmfast package, which is not importable ({err}). " + INSTALL_HINT
        ) from err
    return py21cmfast


def run_21cmfast(
    *,
    redshift: float = 8.5,
    box_len: float = 256.0,
    hii_dim: int = 128,
    seed: int = 20190101,
    zeta: float = 20.0,
    r_mfp: float = 15.0,
    tvir: float = 2.0e4,
    n_bins: int = 30,
    n_threads: int = 1,
    cache_dir: str | os.PathLike | None = None,
    return_box: bool = False,
) -> dict[str, Any]:
    """Run a 21cmFAST coeval box and measure its 21 cm power spectrum.

    Uses 21cmFAST v4 (tested with 4.1.1) with its ``"const-zeta"``
    template: a constant ionising efficiency, no spin-temperature
    fluctuations, no mini-haloes, no inhomogeneous recombinations and no
    photon-conservation correction; the minimum halo mass of the sources
    is set by the virial temperature (``M_MIN_in_Mass=False``). Cosmology
    and all other settings are the package defaults (Planck 2018).

    Parameters
    ----------
    redshift : float, optional
        Redshift of the coeval box.
    box_len : float, optional
        Comoving box side in Mpc (no ``h``).
    hii_dim : int, optional
        Cells per side of the ionisation/brightness boxes (the initial
        conditions use 21cmFAST's default of three times as many).
    seed : int, optional
        Random seed of the initial conditions.
    zeta : float, optional
        Ionising efficiency (``HII_EFF_FACTOR``).
    r_mfp : float, optional
        Mean free path of ionising photons in HII regions, Mpc
        (``R_BUBBLE_MAX``).
    tvir : float, optional
        Minimum virial temperature of star-forming haloes, K
        (``ION_Tvir_MIN`` is its log10).
    n_bins : int, optional
        Logarithmic k shells passed to :func:`spherical_power`.
    n_threads : int, optional
        Threads used by 21cmFAST (``N_THREADS``).
    cache_dir : path-like, optional
        Where 21cmFAST may cache its boxes. By default a temporary
        directory is used and nothing is cached.
    return_box : bool, optional
        Also return the brightness-temperature box (``"box"``, mK).

    Returns
    -------
    dict
        ``k`` (h/Mpc), ``delta2`` (mK^2), ``n_modes``, and the metadata
        written into the table's header: ``generator``, ``code``,
        ``version`` (of 21cmFAST), ``redshift``, ``box_len_mpc``,
        ``hii_dim``, ``seed``, ``zeta``, ``r_mfp_mpc``, ``tvir_k``,
        ``neutral_fraction`` (volume-weighted mean of the neutral-fraction
        box), ``mean_brightness_temp_mk``, ``h`` and the other cosmological
        parameters, ``template``, ``rsd``; plus ``runtime_s`` (not stored
        in the table, as it is not reproducible) and, on request, ``box``.

    Raises
    ------
    ImportError
        If py21cmfast is not installed (the message says how to install it).
    ValueError
        If a parameter is out of range.
    """
    for name, value in (("redshift", redshift), ("box_len", box_len), ("zeta", zeta), ("r_mfp", r_mfp), ("tvir", tvir)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be positive and finite, got {value!r}")
    if not (isinstance(hii_dim, (int, np.integer)) and hii_dim >= 8):
        raise ValueError(f"hii_dim must be an integer >= 8, got {hii_dim!r}")
    if r_mfp > box_len / 3:
        raise ValueError(f"r_mfp ({r_mfp} Mpc) must not exceed a third of box_len ({box_len} Mpc)")
    p21c = _import_py21cmfast()
    template = "const-zeta"
    inputs = p21c.InputParameters.from_template(template, random_seed=int(seed)).evolve_input_structs(
        BOX_LEN=float(box_len),
        HII_DIM=int(hii_dim),
        N_THREADS=int(n_threads),
        HII_EFF_FACTOR=float(zeta),
        R_BUBBLE_MAX=float(r_mfp),
        ION_Tvir_MIN=math.log10(tvir),
        M_MIN_in_Mass=False,
        USE_TS_FLUCT=False,
        USE_MINI_HALOS=False,
        INHOMO_RECO=False,
        PHOTON_CONS_TYPE="no-photoncons",
    )
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="nonred21_") as tmp:
        cache = p21c.OutputCache(str(cache_dir) if cache_dir is not None else tmp)
        coevals = p21c.run_coeval(
            out_redshifts=float(redshift),
            inputs=inputs,
            write=cache_dir is not None,
            cache=cache,
        )
    runtime = time.perf_counter() - start
    if len(coevals) != 1:
        raise RuntimeError(f"21cmFAST returned {len(coevals)} coeval boxes, expected 1")
    coeval = coevals[0]
    box = np.array(coeval.brightness_temp, dtype=np.float64)
    neutral = float(np.mean(coeval.neutral_fraction, dtype=np.float64))
    cosmo = inputs.cosmo_params
    h = float(cosmo.hlittle)
    k_h, delta2, n_modes = spherical_power(box, float(box_len), n_bins=n_bins, h=h)
    out: dict[str, Any] = {
        "k": k_h,
        "delta2": delta2,
        "n_modes": n_modes,
        "generator": f"nonred.analyse.signal.run_21cmfast (nonred {__version__})",
        "code": "21cmFAST",
        "version": str(p21c.__version__),
        "template": template,
        "redshift": float(redshift),
        "box_len_mpc": float(box_len),
        "hii_dim": int(hii_dim),
        "seed": int(seed),
        "zeta": float(zeta),
        "r_mfp_mpc": float(r_mfp),
        "tvir_k": float(tvir),
        "neutral_fraction": neutral,
        "mean_brightness_temp_mk": float(box.mean()),
        "h": h,
        "omega_m": float(cosmo.OMm),
        "omega_b": float(cosmo.OMb),
        "sigma_8": float(cosmo.SIGMA_8),
        "n_s": float(cosmo.POWER_INDEX),
        "rsd": "none (real-space brightness temperature)",
        "k_binning": f"{n_bins} log shells from 2 pi/L to the Nyquist pi/dx; empty shells dropped",
        "runtime_s": runtime,
    }
    if return_box:
        out["box"] = box
    return out


# ---------------------------------------------------------------------------
# The committed table
# ---------------------------------------------------------------------------

#: Keys of a run's dict that are not written into a table header.
_NOT_IN_HEADER = {"k", "delta2", "n_modes", "box", "runtime_s", "units"}


def _check_columns(k, delta2, n_modes, where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    k = np.asarray(k, dtype=float)
    delta2 = np.asarray(delta2, dtype=float)
    if k.ndim != 1 or delta2.shape != k.shape:
        raise ValueError(f"{where}: k and delta2 must be 1-D of equal length, got shapes {k.shape} and {delta2.shape}")
    if k.size < 2:
        raise ValueError(f"{where}: needs at least 2 rows, got {k.size}")
    if not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise ValueError(f"{where}: k must be positive and finite")
    if np.any(np.diff(k) <= 0):
        raise ValueError(f"{where}: k must be strictly increasing")
    if not np.all(np.isfinite(delta2)):
        raise ValueError(f"{where}: delta2 has NaN or infinite values")
    if np.any(delta2 <= 0):
        raise ValueError(f"{where}: delta2 must be positive")
    if n_modes is not None:
        n_modes = np.asarray(n_modes, dtype=float)
        if n_modes.shape != k.shape:
            raise ValueError(f"{where}: n_modes has shape {n_modes.shape}, expected {k.shape}")
        if not np.all(np.isfinite(n_modes)) or np.any(n_modes < 1) or np.any(n_modes != np.rint(n_modes)):
            raise ValueError(f"{where}: n_modes must be positive integers")
        n_modes = n_modes.astype(np.int64)
    return k, delta2, n_modes


def write_signal_table(path: str | os.PathLike, table: Mapping[str, Any]) -> None:
    """Write a signal spectrum as a CSV with a commented metadata header.

    Each header line is ``# key: value`` with the value in JSON; the
    header ends with the column units. The data are columns ``k`` (h/Mpc),
    ``delta2`` (mK^2) and, if given, ``n_modes``, written with enough
    digits to read back exactly. The file is written atomically.

    Parameters
    ----------
    path : path-like
        Output CSV.
    table : mapping
        Must have ``k`` and ``delta2`` (1-D arrays); may have ``n_modes``;
        every other JSON-serialisable entry (as returned by
        :func:`run_21cmfast`, except ``box`` and ``runtime_s``) goes into
        the header.

    Raises
    ------
    ValueError
        If the columns are missing or invalid (see :func:`read_signal_table`)
        or a metadata value is not JSON-serialisable.
    """
    path = Path(path)
    missing = [c for c in _REQUIRED_COLUMNS if c not in table]
    if missing:
        raise ValueError(f"signal table for {path}: missing column(s) {missing}")
    k, delta2, n_modes = _check_columns(table["k"], table["delta2"], table.get("n_modes"), f"signal table for {path}")
    lines = ["# nonred 21 cm signal table: spherically averaged power of a 21cmFAST brightness box"]
    for key, value in table.items():
        if key in _NOT_IN_HEADER:
            continue
        if isinstance(value, np.generic):
            value = value.item()
        try:
            text = json.dumps(value)
        except TypeError as err:
            raise ValueError(f"signal table for {path}: metadata {key!r} is not JSON-serialisable") from err
        if "\n" in text:
            raise ValueError(f"signal table for {path}: metadata {key!r} spans lines")
        lines.append(f"# {key}: {text}")
    columns = list(TABLE_COLUMNS if n_modes is not None else _REQUIRED_COLUMNS)
    lines.append(f"# units: {json.dumps({c: TABLE_UNITS[c] for c in columns})}")
    lines.append(",".join(columns))
    for i in range(k.size):
        row = [repr(float(k[i])), repr(float(delta2[i]))]
        if n_modes is not None:
            row.append(str(int(n_modes[i])))
        lines.append(",".join(row))
    text = "\n".join(lines) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_signal_table(path: str | os.PathLike) -> xr.Dataset:
    """Read and validate a signal table written by :func:`write_signal_table`.

    Parameters
    ----------
    path : path-like
        The CSV.

    Returns
    -------
    xarray.Dataset
        As :func:`signal_dataset`, with the header's metadata as attributes
        (and ``n_modes`` if the table has it).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If a header line cannot be parsed, the units differ from
        ``TABLE_UNITS``, a column is missing, ``k`` is not positive and
        strictly increasing, or ``delta2`` is not positive and finite; the
        message names the file.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    meta: dict[str, Any] = {}
    body: list[str] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            content = stripped[1:].strip()
            if lineno == 1 or ":" not in content:
                continue  # the title line, or a free comment
            key, _, value = content.partition(":")
            key = key.strip()
            if not key.isidentifier():
                continue  # a free comment that happens to contain a colon
            try:
                meta[key] = json.loads(value)
            except json.JSONDecodeError as err:
                raise ValueError(f"{path}: line {lineno}: metadata {key!r} is not valid JSON ({err.msg})") from err
            continue
        body.append(line)
    if not body:
        raise ValueError(f"{path}: no data (expected a header row {','.join(TABLE_COLUMNS)} and rows)")
    try:
        frame = pd.read_csv(io.StringIO("\n".join(body)), skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as err:
        raise ValueError(f"{path}: cannot parse the data rows ({err})") from err
    frame.columns = [str(c).strip() for c in frame.columns]
    missing = [c for c in _REQUIRED_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}; found {list(frame.columns)}")
    units = meta.pop("units", None)
    if units is not None:
        if not isinstance(units, dict):
            raise ValueError(f"{path}: 'units' header must be a JSON object, got {units!r}")
        for col, unit in units.items():
            if col in TABLE_UNITS and unit != TABLE_UNITS[col]:
                raise ValueError(f"{path}: column {col!r} is in {unit!r}, expected {TABLE_UNITS[col]!r}")
    for col in frame.columns:
        if col in TABLE_COLUMNS and not pd.api.types.is_numeric_dtype(frame[col]):
            raise ValueError(f"{path}: column {col!r} is not numeric")
    n_modes = frame["n_modes"].to_numpy() if "n_modes" in frame.columns else None
    k, delta2, n_modes = _check_columns(frame["k"].to_numpy(), frame["delta2"].to_numpy(), n_modes, str(path))
    meta["source_file"] = path.name
    return signal_dataset(k, delta2, attrs=meta, n_modes=n_modes)


# ---------------------------------------------------------------------------
# Pipeline dataset and evaluation
# ---------------------------------------------------------------------------


def _netcdf_attr(value: Any) -> Any:
    """A value netCDF can store as an attribute (others become JSON text)."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, (int, float, str)):
        return value
    return json.dumps(value)


def signal_dataset(
    k_h: Any,
    delta2: Any,
    *,
    attrs: Mapping[str, Any] | None = None,
    n_modes: Any | None = None,
) -> xr.Dataset:
    """The 21 cm signal as the pipeline's ``eor21`` dataset.

    Parameters
    ----------
    k_h : array_like
        Wavenumbers, h/Mpc, positive and strictly increasing.
    delta2 : array_like
        ``Delta^2(k)``, mK^2, positive and finite.
    attrs : mapping, optional
        Provenance (the table's metadata); values that netCDF cannot hold
        (bools, None, lists, dicts) are stored as JSON text.
    n_modes : array_like of int, optional
        Fourier modes per shell, stored as a variable if given.

    Returns
    -------
    xarray.Dataset
        Dim ``k`` (coordinate, h/Mpc); ``delta2`` (mK^2) and ``power``
        ``= 2 pi^2 Delta^2 / k^3`` (mK^2 (Mpc/h)^3); optionally ``n_modes``.

    Raises
    ------
    ValueError
        If the arrays are invalid.
    """
    k, d2, n_modes = _check_columns(k_h, delta2, n_modes, "signal_dataset")
    data_vars = {
        "delta2": ("k", d2, {"units": "mK^2", "long_name": "dimensionless 21 cm power Delta^2(k)"}),
        "power": (
            "k",
            2 * np.pi**2 * d2 / k**3,
            {"units": _POWER_UNITS, "long_name": "21 cm power spectrum P(k) = 2 pi^2 Delta^2 / k^3"},
        ),
    }
    if n_modes is not None:
        data_vars["n_modes"] = ("k", n_modes, {"units": "1", "long_name": "Fourier modes in the k shell"})
    ds = xr.Dataset(
        data_vars,
        coords={"k": ("k", k, {"units": "h/Mpc", "long_name": "wavenumber |k|"})},
    )
    ds.attrs = {str(key): _netcdf_attr(v) for key, v in (attrs or {}).items()}
    return ds


def signal_power_at(signal_ds: xr.Dataset, k: Any, *, n_tail: int = 2) -> np.ndarray:
    """The 21 cm power ``P(k)`` at arbitrary wavenumbers.

    ``log P`` is interpolated linearly in ``log k`` between the tabulated
    shells, which is exact at the nodes and equivalent to interpolating
    ``Delta^2`` in log-log. Outside the table, ``log P`` is continued as a
    straight line in ``log k`` whose slope is the least-squares slope of
    the ``n_tail`` outermost nodes at that end (``n_tail = 2``, the
    default, continues the last segment), anchored at the end node so
    the result is continuous.

    Parameters
    ----------
    signal_ds : xarray.Dataset
        From :func:`signal_dataset` or :func:`read_signal_table` (needs
        ``power`` on dim ``k``, in mK^2 (Mpc/h)^3 and h/Mpc).
    k : array_like
        Wavenumbers, h/Mpc, positive and finite (any shape).
    n_tail : int, optional
        Nodes used for the slope of each extrapolated end (>= 2).

    Returns
    -------
    ndarray
        ``P(k)`` in mK^2 (Mpc/h)^3, same shape as ``k``.

    Raises
    ------
    ValueError
        If ``k`` has non-positive or non-finite values, the dataset lacks
        ``power`` or has the wrong units, or ``n_tail`` is out of range.
    """
    if "power" not in signal_ds or "k" not in signal_ds.coords:
        raise ValueError("signal dataset needs a 'power' variable on a 'k' coordinate")
    if signal_ds["power"].attrs.get("units", _POWER_UNITS) != _POWER_UNITS:
        raise ValueError(f"signal power must be in {_POWER_UNITS}, got {signal_ds['power'].attrs['units']!r}")
    if signal_ds["k"].attrs.get("units", "h/Mpc") != "h/Mpc":
        raise ValueError(f"signal k must be in h/Mpc, got {signal_ds['k'].attrs['units']!r}")
    lk = np.log(np.asarray(signal_ds["k"].values, dtype=float))
    lp = np.log(np.asarray(signal_ds["power"].values, dtype=float))
    if lk.size < 2 or np.any(np.diff(lk) <= 0) or not np.all(np.isfinite(lp)):
        raise ValueError("signal dataset needs >= 2 increasing k nodes with positive finite power")
    if not (isinstance(n_tail, (int, np.integer)) and 2 <= n_tail <= lk.size):
        raise ValueError(f"n_tail must be an integer between 2 and {lk.size}, got {n_tail!r}")
    k = np.asarray(k, dtype=float)
    if not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise ValueError("k must be positive and finite (P(k) is undefined at k = 0)")
    x = np.log(k).ravel()
    out = np.interp(x, lk, lp)
    slope_lo = np.polyfit(lk[:n_tail], lp[:n_tail], 1)[0]
    slope_hi = np.polyfit(lk[-n_tail:], lp[-n_tail:], 1)[0]
    lo = x < lk[0]
    hi = x > lk[-1]
    out[lo] = lp[0] + slope_lo * (x[lo] - lk[0])
    out[hi] = lp[-1] + slope_hi * (x[hi] - lk[-1])
    return np.exp(out).reshape(k.shape)

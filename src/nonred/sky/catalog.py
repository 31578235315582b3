"""The catalogue Dataset of the data contract and its plain-words label.

A catalogue carries two descriptions of its sky: ``origin``, the technical
provenance (file layout, columns, selection counts), and ``label``, a short
phrase a reader of a figure understands, e.g. ``"GLEAM, 126 sources > 15 Jy
at 151 MHz"``. :func:`sky_label` adds the number of sources above the horizon.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr

from nonred.sky.constants import REF_FREQ


def catalog_dataset(
    ra: np.ndarray,
    dec: np.ndarray,
    flux: np.ndarray,
    alpha: np.ndarray,
    names: Sequence[str],
    *,
    origin: str,
    label: str,
    ref_freq: float = REF_FREQ,
    **attrs: object,
) -> xr.Dataset:
    """Assemble the catalogue Dataset (dimension ``source``) of the data contract.

    Parameters
    ----------
    ra, dec : array_like, shape (n,)
        J2000 position, deg.
    flux : array_like, shape (n,)
        Flux density at ``ref_freq``, Jy.
    alpha : array_like, shape (n,)
        Power-law spectral index.
    names : sequence of str, length n
        Source names.
    origin : str
        Technical provenance (attribute ``origin``).
    label : str
        Plain-words description (attribute ``label``).
    ref_freq : float, optional
        Reference frequency of ``flux``, Hz.
    **attrs
        Further attributes.

    Returns
    -------
    xarray.Dataset
        Variables ``ra``, ``dec``, ``flux``, ``spectral_index``, ``name``.
    """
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
        attrs={"ref_freq": float(ref_freq), "ref_freq_units": "Hz", "origin": origin, "label": label},
    )
    ds.attrs.update(attrs)
    return ds


def describe_selection(
    n_sources: int,
    *,
    min_flux: float,
    ref_freq: float = REF_FREQ,
    max_flux: float | None = None,
) -> str:
    """Say in words how many sources were kept above which flux, e.g. ``"126 sources > 15 Jy at 151 MHz"``.

    Parameters
    ----------
    n_sources : int
        Number of sources.
    min_flux : float
        Lower flux limit, Jy.
    ref_freq : float, optional
        Frequency of the flux limit, Hz.
    max_flux : float, optional
        Upper flux limit, Jy (then the range is given, ``"15-40 Jy"``).

    Returns
    -------
    str
        The phrase.
    """
    noun = "source" if n_sources == 1 else "sources"
    limit = f"> {min_flux:g} Jy" if max_flux is None else f"of {min_flux:g}-{max_flux:g} Jy"
    return f"{n_sources} {noun} {limit} at {ref_freq / 1e6:g} MHz"


def sky_label(catalog: xr.Dataset, *, n_above: int | None = None) -> str:
    """Return the catalogue's plain-words label, with the number of sources above the horizon.

    Parameters
    ----------
    catalog : xarray.Dataset
        Catalogue from :func:`~nonred.sky.readers.read_catalog`,
        :func:`~nonred.sky.synthetic_catalog` or
        :func:`~nonred.sky.fetch_vizier_gleam`. One without a ``label``
        attribute (written by an older version) is described as a
        point-source catalogue with its number of sources.
    n_above : int, optional
        Number of its sources above the horizon; appended as
        ``", N above the horizon"``.

    Returns
    -------
    str
        E.g. ``"GLEAM, 126 sources > 15 Jy at 151 MHz, 66 above the horizon"``.

    Raises
    ------
    ValueError
        ``n_above`` is negative or exceeds the number of sources.
    """
    n_src = int(catalog.sizes.get("source", 0))
    label = str(catalog.attrs.get("label", "")) or _fallback_label(catalog, n_src)
    if n_above is None:
        return label
    if int(n_above) != n_above or not 0 <= n_above <= n_src:
        raise ValueError(f"n_above must be an integer in [0, {n_src}] (the catalogue's sources), got {n_above!r}")
    return f"{label}, {int(n_above)} above the horizon"


def _fallback_label(catalog: xr.Dataset, n_src: int) -> str:
    """Label of a catalogue that has none: its source count (and flux limit, if recorded)."""
    if "min_flux" in catalog.attrs:
        ref_freq = float(catalog.attrs.get("ref_freq", REF_FREQ))
        count = describe_selection(n_src, min_flux=float(catalog.attrs["min_flux"]), ref_freq=ref_freq)
    else:
        count = f"{n_src} source" + ("" if n_src == 1 else "s")
    return f"point-source catalogue, {count}"

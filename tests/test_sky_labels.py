"""The plain-words sky description: catalogue attribute ``label`` and :func:`nonred.sky.catalog.sky_label`."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from astropy.table import Table

from nonred.sky.catalog import sky_label
from nonred.sky.geometry import above_horizon, field_sources, source_lmn
from nonred.sky.readers import read_catalog
from nonred.sky.synthetic import synthetic_catalog
from nonred.sky.vizier import fetch_vizier_gleam

GLEAM_CSV = Path(__file__).resolve().parents[1] / "resources" / "gleam_bright.csv"


def _n_up(cat: xr.Dataset, *, ra0_deg: float = 150.0, lat_deg: float = -30.722) -> int:
    """Number of sources with a positive altitude, from the exact geometry."""
    return int(above_horizon(source_lmn(cat["ra"].values, cat["dec"].values, ra0_deg=ra0_deg, lat_deg=lat_deg)).sum())


def _frame(names: list[str]) -> pd.DataFrame:
    n = len(names)
    return pd.DataFrame(
        {
            "name": names,
            "ra_deg": np.linspace(10.0, 300.0, n),
            "dec_deg": np.linspace(-60.0, 20.0, n),
            "flux_151mhz_jy": np.linspace(16.0, 60.0, n),
            "spectral_index": np.full(n, -0.8),
        }
    )


def test_shipped_gleam_label():
    cat = read_catalog(GLEAM_CSV)
    assert cat.attrs["label"] == "GLEAM, 126 sources > 15 Jy at 151 MHz"
    assert sky_label(cat) == cat.attrs["label"]
    assert sky_label(cat, n_above=66) == "GLEAM, 126 sources > 15 Jy at 151 MHz, 66 above the horizon"
    assert _n_up(cat) == 66
    # the technical provenance is kept, separately
    assert cat.attrs["origin"].startswith("project CSV layout read from gleam_bright.csv (csv)")
    assert "flux_151mhz_jy > 15 Jy" in cat.attrs["origin"]
    assert "csv" not in cat.attrs["label"] and "flux_151mhz_jy" not in cat.attrs["label"]
    # a higher flux limit is reflected in the count and the limit
    cat30 = read_catalog(GLEAM_CSV, min_flux=30.0)
    n30 = int((pd.read_csv(GLEAM_CSV)["flux_151mhz_jy"] > 30.0).sum())
    assert cat30.attrs["label"] == f"GLEAM, {n30} sources > 30 Jy at 151 MHz"


def test_synthetic_label_names_seed_count_and_horizon():
    cat = synthetic_catalog(rng=np.random.default_rng(0), seed_label=0)
    n, up = cat.sizes["source"], _n_up(cat)
    lmn, _, _ = field_sources(cat, freqs=[151e6])
    assert lmn.shape[0] == up
    assert sky_label(cat, n_above=up) == (
        f"synthetic GLEAM-like sky (seed 0), {n} sources > 15 Jy at 151 MHz, {up} above the horizon"
    )
    assert cat.attrs["origin"].startswith("Synthetic GLEAM-like catalogue (seed 0)")
    unseeded = synthetic_catalog(rng=np.random.default_rng(0), count="expected", min_flux=30.0)
    n30 = round(157 * 2.0**-2.1)
    assert unseeded.attrs["label"] == f"synthetic GLEAM-like sky (unspecified seed), {n30} sources > 30 Jy at 151 MHz"
    capped = synthetic_catalog(rng=np.random.default_rng(1), max_flux=40.0, seed_label="a")
    assert capped.attrs["label"].endswith(f"{capped.sizes['source']} sources of 15-40 Jy at 151 MHz")


def test_gleam_recognised_from_names_else_file_name(tmp_path):
    gleam = tmp_path / "my_gleam_subset.csv"
    _frame(["GLEAM J000100-100000", "gleam J010000-200000"]).to_csv(gleam, index=False)
    assert read_catalog(gleam).attrs["label"] == "GLEAM, 2 sources > 15 Jy at 151 MHz"
    mixed = tmp_path / "mixed.csv"
    _frame(["GLEAM J000100-100000", "3C 444"]).to_csv(mixed, index=False)
    assert read_catalog(mixed).attrs["label"] == "mixed.csv, 2 sources > 15 Jy at 151 MHz"
    one = tmp_path / "bright_one.csv"
    _frame(["Pictor A"]).to_csv(one, index=False)
    assert read_catalog(one).attrs["label"] == "bright_one.csv, 1 source > 15 Jy at 151 MHz"
    # only the kept sources count: a faint non-GLEAM row does not spoil the recognition
    faint = _frame(["GLEAM J000100-100000", "faint thing"])
    faint.loc[1, "flux_151mhz_jy"] = 2.0
    faint.to_csv(tmp_path / "faint.csv", index=False)
    assert read_catalog(tmp_path / "faint.csv").attrs["label"] == "GLEAM, 1 source > 15 Jy at 151 MHz"


@pytest.mark.parametrize(
    ("columns", "names_col"),
    [
        (("RAJ2000", "DEJ2000", "Fint151", "alpha"), None),
        (("GLEAM_RAJ2000", "GLEAM_DEJ2000", "int_flux_151", "GLEAM_alpha"), "G4Jy_name"),
    ],
)
def test_gleam_recognised_from_the_vizier_layout(tmp_path, columns, names_col):
    """VIII/100 and VIII/105 tables are GLEAM whatever their names (here: none, or G4Jy names)."""
    table = Table({c: v for c, v in zip(columns, ([150.0, 10.0], [-30.0, -40.0], [20.0, 30.0], [-0.7, -0.9]))})
    if names_col:
        table[names_col] = ["G4Jy 1", "G4Jy 2"]
    path = tmp_path / "table.fits"
    table.write(path, format="fits")
    assert read_catalog(path).attrs["label"] == "GLEAM, 2 sources > 15 Jy at 151 MHz"


def test_fetch_vizier_label_is_gleam(tmp_path, monkeypatch):
    class FakeVizier:
        def __init__(self, **_):
            pass

        def get_catalogs(self, name):
            table = Table()
            table["RAJ2000"], table["DEJ2000"] = [149.99, 0.5], [-30.0, 10.0]
            table["Fint151"], table["alpha"] = [40.0, 20.0], [-0.75, -0.7]
            return [table]  # no GLEAM name column: names are numbered

    fake = types.ModuleType("astroquery.vizier")
    fake.Vizier = FakeVizier
    monkeypatch.setitem(sys.modules, "astroquery", types.ModuleType("astroquery"))
    monkeypatch.setitem(sys.modules, "astroquery.vizier", fake)
    cat = fetch_vizier_gleam(tmp_path / "cache.csv")
    assert list(cat["name"].values) == ["gleamegc_0", "gleamegc_1"]
    assert cat.attrs["label"] == "GLEAM, 2 sources > 15 Jy at 151 MHz"
    assert "VizieR VIII/100/gleamegc" in cat.attrs["origin"]


def test_label_survives_netcdf(tmp_path):
    cat = read_catalog(GLEAM_CSV)
    cat.to_netcdf(tmp_path / "catalog.nc")
    with xr.open_dataset(tmp_path / "catalog.nc") as back:
        assert sky_label(back, n_above=0) == "GLEAM, 126 sources > 15 Jy at 151 MHz, 0 above the horizon"


def test_sky_label_without_label_attribute_and_bad_counts():
    cat = read_catalog(GLEAM_CSV)
    old = cat.copy()
    del old.attrs["label"]
    assert sky_label(old, n_above=66) == "point-source catalogue, 126 sources > 15 Jy at 151 MHz, 66 above the horizon"
    del old.attrs["min_flux"]
    assert sky_label(old) == "point-source catalogue, 126 sources"
    assert sky_label(cat, n_above=np.int64(126)).endswith(", 126 above the horizon")
    for bad in (-1, 127, 2.5):
        with pytest.raises(ValueError, match=r"n_above must be an integer in \[0, 126\]"):
            sky_label(cat, n_above=bad)

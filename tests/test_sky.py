"""Tests of nonred.sky: catalogue readers, synthetic sky, field geometry."""

from __future__ import annotations

import csv
import hashlib
import sys
import types
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from astropy import units as u
from astropy.coordinates import SkyCoord
from astropy.table import MaskedColumn, Table

from nonred.sky.astrometry import lst_time, source_lmn_astropy
from nonred.sky.constants import HERA_LON_DEG
from nonred.sky.geometry import above_horizon, field_sources, source_lmn, spectral_flux
from nonred.sky.readers import read_catalog
from nonred.sky.synthetic import synthetic_catalog
from nonred.sky.vizier import fetch_vizier_gleam

#: The bright-source list shipped with the project (resources/README.md).
GLEAM_CSV = Path(__file__).resolve().parents[1] / "resources" / "gleam_bright.csv"
GLEAM_SHA256 = "883dfe243f6983edf9488b1acf20a4fb53c70bed20f23ec3e2be4234a34a5b22"
FREQS = np.linspace(140e6, 160e6, 100)


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def _csv_frame() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "name": ["GLEAM A", "GLEAM B", "GLEAM C", "GLEAM D"],
            "ra_deg": [10.0, 150.0, 359.5, 0.0],
            "dec_deg": [-30.0, -89.0, 29.0, 0.0],
            "flux_151mhz_jy": [20.0, 16.0, 14.0, 30.0],
            "spectral_index": [-0.7, -0.9, -0.8, np.nan],
        }
    )


def _write_csv(tmp_path: Path, frame: pd.DataFrame, name: str = "cat.csv") -> Path:
    path = tmp_path / name
    frame.to_csv(path, index=False)
    return path


def _ang_sep_arcsec(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    dot = np.sum(a * b, axis=1)
    return np.degrees(np.arctan2(cross, dot)) * 3600.0


# ---------------------------------------------------------------------------
# readers
# ---------------------------------------------------------------------------


def test_read_csv_selects_bright_with_index(tmp_path):
    path = _write_csv(tmp_path, _csv_frame())
    cat = read_catalog(path, min_flux=15.0)
    # C is too faint, D has no spectral index.
    assert list(cat["name"].values) == ["GLEAM A", "GLEAM B"]
    np.testing.assert_array_equal(cat["ra"].values, [10.0, 150.0])
    np.testing.assert_array_equal(cat["dec"].values, [-30.0, -89.0])
    np.testing.assert_array_equal(cat["flux"].values, [20.0, 16.0])
    np.testing.assert_array_equal(cat["spectral_index"].values, [-0.7, -0.9])
    assert cat.sizes == {"source": 2}
    assert cat.attrs["ref_freq"] == 151e6 and cat.attrs["ref_freq_units"] == "Hz"
    assert "cat.csv" in cat.attrs["origin"] and "15 Jy" in cat.attrs["origin"]
    units = {v: cat[v].attrs["units"] for v in cat.data_vars}
    assert units == {"ra": "deg", "dec": "deg", "flux": "Jy", "spectral_index": "1", "name": "1"}
    # a lower limit keeps C as well; flux exactly at the limit is excluded
    assert read_catalog(path, min_flux=13.0).sizes["source"] == 3
    assert read_catalog(path, min_flux=16.0).sizes["source"] == 1


def test_catalog_roundtrips_through_netcdf(tmp_path):
    cat = read_catalog(_write_csv(tmp_path, _csv_frame()))
    out = tmp_path / "catalog.nc"
    cat.to_netcdf(out)
    back = xr.open_dataset(out)
    try:
        xr.testing.assert_identical(back.load(), cat)
    finally:
        back.close()


def test_read_votable_gleamegc(tmp_path):
    table = Table()
    table["GLEAM"] = ["J000001-300000", "J100000-300000", "J200000-100000"]
    table["RAJ2000"] = [0.004, 150.0, 300.0] * u.deg
    table["DEJ2000"] = [-30.0, -30.0, -10.0] * u.deg
    table["Fint151"] = [50.0, 25.0, 18.0] * u.Jy
    table["alpha"] = MaskedColumn([-0.5, -1.0, 0.0], mask=[False, False, True])
    path = tmp_path / "gleamegc.vot"
    table.write(path, format="votable")
    cat = read_catalog(path)
    assert list(cat["name"].values) == ["GLEAM J000001-300000", "GLEAM J100000-300000"]
    np.testing.assert_allclose(cat["flux"].values, [50.0, 25.0])
    np.testing.assert_allclose(cat["spectral_index"].values, [-0.5, -1.0])
    assert "VIII/100" in cat.attrs["origin"]
    # the same table as FITS, found by sniffing a suffix-less file
    fits_path = tmp_path / "gleamegc_table"
    table.write(fits_path, format="fits")
    cat2 = read_catalog(fits_path)
    np.testing.assert_allclose(cat2["ra"].values, cat["ra"].values)
    # and with an explicit format
    cat3 = read_catalog(fits_path, fmt="fits")
    np.testing.assert_allclose(cat3["dec"].values, cat["dec"].values)


def test_read_fits_g4jy(tmp_path):
    table = Table()
    table["GLEAM_name"] = np.array([b"GLEAM J172031-005845", b"GLEAM J043704+294009", b"GLEAM J0"])
    table["GLEAM_RAJ2000"] = [260.130005, 69.269493, 1.0]
    table["GLEAM_DEJ2000"] = [-0.979246, 29.669428, -50.0]
    table["int_flux_151"] = [232.3442, 223.9460, 5.0]
    table["GLEAM_alpha"] = [-0.6366, -0.6614, -0.7]
    table["other"] = [1, 2, 3]
    path = tmp_path / "G4Jy.fits"
    table.write(path, format="fits")
    cat = read_catalog(path)
    assert list(cat["name"].values) == ["GLEAM J172031-005845", "GLEAM J043704+294009"]
    np.testing.assert_allclose(cat["flux"].values, [232.3442, 223.9460])
    np.testing.assert_allclose(cat["spectral_index"].values, [-0.6366, -0.6614])
    assert "G4Jy" in cat.attrs["origin"]


def test_missing_column_names_column_and_file(tmp_path):
    frame = _csv_frame().drop(columns="spectral_index")
    path = _write_csv(tmp_path, frame, "nocol.csv")
    with pytest.raises(ValueError, match=r"nocol\.csv.*'spectral_index'"):
        read_catalog(path)


@pytest.mark.parametrize(
    ("column", "row", "value", "pattern"),
    [
        ("flux_151mhz_jy", 1, np.nan, r"row 1 \(GLEAM B\).*flux_151mhz_jy = nan"),
        ("flux_151mhz_jy", 2, -3.0, r"row 2 \(GLEAM C\).*flux_151mhz_jy = -3\.0"),
        ("flux_151mhz_jy", 0, 0.0, r"row 0 \(GLEAM A\).*positive"),
        ("ra_deg", 3, 360.0, r"row 3 \(GLEAM D\).*ra_deg = 360\.0.*\[0, 360\)"),
        ("ra_deg", 0, -0.5, r"row 0 \(GLEAM A\).*ra_deg"),
        ("dec_deg", 2, 90.5, r"row 2 \(GLEAM C\).*dec_deg = 90\.5.*\[-90, 90\]"),
        ("dec_deg", 1, np.nan, r"row 1 \(GLEAM B\).*dec_deg"),
    ],
)
def test_malformed_values_name_the_row(tmp_path, column, row, value, pattern):
    frame = _csv_frame()
    frame.loc[row, column] = value
    path = _write_csv(tmp_path, frame)
    with pytest.raises(ValueError, match=pattern):
        read_catalog(path)


def test_bad_flux_can_be_dropped(tmp_path):
    frame = _csv_frame()
    frame.loc[1, "flux_151mhz_jy"] = -1.0
    cat = read_catalog(_write_csv(tmp_path, frame), bad_flux="drop")
    assert list(cat["name"].values) == ["GLEAM A"]
    assert cat.attrs["n_bad_flux"] == 1
    with pytest.raises(ValueError, match="bad_flux"):
        read_catalog(_write_csv(tmp_path, frame), bad_flux="ignore")


def test_bad_flux_message_names_the_config_key(tmp_path):
    frame = _csv_frame()
    frame.loc[1, "flux_151mhz_jy"] = -1.0
    with pytest.raises(ValueError, match="sky.bad_flux: drop"):
        read_catalog(_write_csv(tmp_path, frame), bad_flux="error")


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        ({"name": "GLEAM A"}, r"row 0 \(GLEAM A\) and row 1 \(GLEAM A\): same name"),
        ({"ra_deg": 10.0 + 0.5 / 3600, "dec_deg": -30.0}, r"row 0 \(GLEAM A\) and row 1 \(GLEAM B\): within 1 arcsec"),
    ],
)
def test_duplicated_source_is_refused(tmp_path, change, pattern):
    frame = _csv_frame()
    for column, value in change.items():
        frame.loc[1, column] = value
    with pytest.raises(ValueError, match=pattern):
        read_catalog(_write_csv(tmp_path, frame))
    # 2 arcsec apart and differently named: two sources
    frame.loc[1, ["name", "ra_deg", "dec_deg"]] = ["GLEAM B", 10.0, -30.0 + 2.0 / 3600]
    assert read_catalog(_write_csv(tmp_path, frame)).sizes["source"] == 2


def test_shipped_catalogue_has_no_duplicates():
    cat = read_catalog(Path(__file__).resolve().parents[1] / "resources" / "gleam_bright.csv")
    assert cat.sizes["source"] == 126


def test_unreadable_and_empty_catalogues(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        read_catalog(tmp_path / "absent.csv")
    garbage = tmp_path / "garbage.fits"
    garbage.write_bytes(b"this is not a FITS file at all" * 20)
    with pytest.raises(ValueError, match=r"cannot read catalogue file .*garbage\.fits"):
        read_catalog(garbage)
    with pytest.raises(ValueError, match="unknown catalogue format"):
        read_catalog(garbage, fmt="hdf5")
    path = _write_csv(tmp_path, _csv_frame())
    with pytest.raises(ValueError, match=r"no source has flux_151mhz_jy > 100"):
        read_catalog(path, min_flux=100.0)
    empty = _write_csv(tmp_path, _csv_frame().iloc[:0], "empty.csv")
    with pytest.raises(ValueError, match="no rows"):
        read_catalog(empty)
    text = _csv_frame().astype({"flux_151mhz_jy": object})
    text.loc[0, "flux_151mhz_jy"] = "bright"
    with pytest.raises(ValueError, match="'flux_151mhz_jy'.*not numeric"):
        read_catalog(_write_csv(tmp_path, text, "text.csv"))


def test_shipped_gleam_file_is_pinned():
    """resources/gleam_bright.csv is the documented file: its checksum, 126 data rows, the project layout."""
    assert hashlib.sha256(GLEAM_CSV.read_bytes()).hexdigest() == GLEAM_SHA256
    with open(GLEAM_CSV, newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].startswith("#")]
    assert rows[0] == ["name", "ra_deg", "dec_deg", "flux_151mhz_jy", "spectral_index"]
    assert len(rows) - 1 == 126
    assert all(r[0].startswith("GLEAM J") for r in rows[1:])


def test_real_gleam_list_66_above_horizon():
    cat = read_catalog(GLEAM_CSV)
    assert cat.sizes["source"] == 126
    # every row of the file is brighter than 15 Jy and has an index: nothing dropped
    frame = pd.read_csv(GLEAM_CSV, comment="#")
    np.testing.assert_array_equal(cat["flux"].values, frame["flux_151mhz_jy"].to_numpy())
    assert frame["flux_151mhz_jy"].min() > 15.0
    lmn, flux, names = field_sources(cat, freqs=FREQS, ra0_deg=150.0, lat_deg=-30.722)
    assert lmn.shape == (66, 3)
    assert flux.shape == (100, 66)
    assert len(set(names)) == 66
    # the astropy geometry puts the same sources above the horizon
    lmn_ap = source_lmn_astropy(cat["ra"].values, cat["dec"].values)
    assert int(above_horizon(lmn_ap).sum()) == 66
    exact = source_lmn(cat["ra"].values, cat["dec"].values)
    np.testing.assert_array_equal(above_horizon(lmn_ap), above_horizon(exact))


# ---------------------------------------------------------------------------
# VizieR download (never touches the network)
# ---------------------------------------------------------------------------


def test_fetch_vizier_needs_astroquery(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "astroquery", None)
    monkeypatch.setitem(sys.modules, "astroquery.vizier", None)
    with pytest.raises(ImportError, match="astroquery"):
        fetch_vizier_gleam(tmp_path / "gleam.csv")


def test_fetch_vizier_with_mock_and_cache(tmp_path, monkeypatch):
    calls = []

    class FakeVizier:
        def __init__(self, *, columns, column_filters, row_limit):
            calls.append((tuple(columns), dict(column_filters), row_limit))

        def get_catalogs(self, name):
            assert name == "VIII/100/gleamegc"
            table = Table()
            table["GLEAM"] = ["J095959-300000", "J000000+100000"]
            table["RAJ2000"] = [149.99, 0.5]
            table["DEJ2000"] = [-30.0, 10.0]
            table["Fint151"] = [40.0, 20.0]
            table["alpha"] = MaskedColumn([-0.75, 0.0], mask=[False, True])
            return [table]

    fake = types.ModuleType("astroquery.vizier")
    fake.Vizier = FakeVizier
    monkeypatch.setitem(sys.modules, "astroquery", types.ModuleType("astroquery"))
    monkeypatch.setitem(sys.modules, "astroquery.vizier", fake)
    cache = tmp_path / "sub" / "gleam_vizier.csv"
    cat = fetch_vizier_gleam(cache, min_flux=15.0)
    assert calls == [(("GLEAM", "RAJ2000", "DEJ2000", "Fint151", "alpha"), {"Fint151": ">15.0"}, -1)]
    assert list(cat["name"].values) == ["GLEAM J095959-300000"]
    assert "VizieR" in cat.attrs["origin"]
    written = pd.read_csv(cache)
    assert list(written.columns) == ["name", "ra_deg", "dec_deg", "flux_151mhz_jy", "spectral_index"]
    assert len(written) == 2
    # second call reads the cache and never queries
    cat2 = fetch_vizier_gleam(cache, min_flux=15.0)
    assert len(calls) == 1
    np.testing.assert_array_equal(cat2["flux"].values, cat["flux"].values)


# ---------------------------------------------------------------------------
# synthetic catalogue
# ---------------------------------------------------------------------------


def test_synthetic_count_footprint_and_origin():
    expected = 157.0
    counts = []
    for seed in range(5):
        cat = synthetic_catalog(rng=np.random.default_rng(seed), seed_label=seed)
        n = cat.sizes["source"]
        counts.append(n)
        assert abs(n - expected) < 3.0 * np.sqrt(expected)
        dec = cat["dec"].values
        b = SkyCoord(ra=cat["ra"].values * u.deg, dec=dec * u.deg, frame="icrs").galactic.b.deg
        assert np.all(dec < 30.0) and np.all(np.abs(b) > 10.0)
        assert np.all(cat["flux"].values > 15.0)
        assert np.all((cat["ra"].values >= 0) & (cat["ra"].values < 360))
        assert "Synthetic" in cat.attrs["origin"] and f"seed {seed}" in cat.attrs["origin"]
        assert cat.attrs["ref_freq"] == 151e6
    assert len(set(counts)) > 1  # Poisson, not fixed
    fixed = synthetic_catalog(rng=np.random.default_rng(0), count="expected")
    assert fixed.sizes["source"] == 157
    # at 30 Jy the expectation scales as (30/15)^-2.1
    fixed30 = synthetic_catalog(rng=np.random.default_rng(0), count="expected", min_flux=30.0)
    assert fixed30.sizes["source"] == round(157 * 2.0**-2.1)


def test_synthetic_is_deterministic():
    a = synthetic_catalog(rng=np.random.default_rng(42), seed_label=42)
    b = synthetic_catalog(rng=np.random.default_rng(42), seed_label=42)
    xr.testing.assert_identical(a, b)
    c = synthetic_catalog(rng=np.random.default_rng(43))
    assert not np.array_equal(a["ra"].values[:10], c["ra"].values[: min(10, c.sizes["source"])])


def test_synthetic_statistics_large_draw():
    n_ref = 20000.0
    cat = synthetic_catalog(rng=np.random.default_rng(7), n_ref=n_ref, min_flux=15.0)
    flux = cat["flux"].values
    n = flux.size
    assert abs(n - n_ref) < 4.0 * np.sqrt(n_ref)
    # maximum-likelihood index of a power law above S_min
    gamma_hat = n / np.sum(np.log(flux / 15.0))
    slope_hat = 1.0 + gamma_hat
    sigma = gamma_hat / np.sqrt(n)
    assert abs(slope_hat - 3.1) < 4.0 * sigma
    assert abs(slope_hat - 3.1) < 0.3
    alpha = cat["spectral_index"].values
    assert abs(alpha.mean() - (-0.80)) < 4.0 * 0.17 / np.sqrt(n)
    assert abs(alpha.std(ddof=1) - 0.17) < 4.0 * 0.17 / np.sqrt(2 * n)
    # uniform over the footprint: the fraction north of the equator matches
    # the area fraction from an independent grid integration of the mask
    step = 0.5
    ra_g, dec_g = np.meshgrid(np.arange(step / 2, 360, step), np.arange(-90 + step / 2, 90, step))
    w = np.cos(np.radians(dec_g))
    gal_b = SkyCoord(ra=ra_g.ravel() * u.deg, dec=dec_g.ravel() * u.deg).galactic.b.deg
    inside = (dec_g.ravel() < 30.0) & (np.abs(gal_b) > 10.0)
    area = np.sum(w.ravel()[inside]) * np.radians(step) ** 2
    assert 7.5 < area < 8.3  # close to GLEAM's quoted 7.56 sr
    frac_north = np.sum((w.ravel() * (dec_g.ravel() > 0))[inside]) / np.sum(w.ravel()[inside])
    got = np.mean(cat["dec"].values > 0)
    assert abs(got - frac_north) < 4.0 * np.sqrt(frac_north * (1 - frac_north) / n)


def test_synthetic_truncation_and_bad_options():
    cat = synthetic_catalog(rng=np.random.default_rng(1), n_ref=2000, max_flux=40.0)
    assert np.all(cat["flux"].values < 40.0) and np.all(cat["flux"].values > 15.0)
    expected = 2000 * (1 - (40.0 / 15.0) ** -2.1)
    assert abs(cat.sizes["source"] - expected) < 4 * np.sqrt(expected)
    with pytest.raises(ValueError, match="below 10 Jy"):
        synthetic_catalog(rng=np.random.default_rng(0), min_flux=5.0)
    with pytest.raises(ValueError, match="slope"):
        synthetic_catalog(rng=np.random.default_rng(0), slope=0.9)
    with pytest.raises(ValueError, match="count"):
        synthetic_catalog(rng=np.random.default_rng(0), count="many")
    with pytest.raises(TypeError, match="Generator"):
        synthetic_catalog(rng=0)


# ---------------------------------------------------------------------------
# spectra
# ---------------------------------------------------------------------------


def test_spectral_flux_known_values():
    s = spectral_flux([10.0, 20.0], [-0.8, 0.0], [151e6, 302e6])
    assert s.shape == (2, 2)
    np.testing.assert_allclose(s[0], [10.0, 20.0], rtol=1e-15)
    np.testing.assert_allclose(s[1], [10.0 * 0.5743491774985174, 20.0], rtol=1e-14)
    # other reference frequency
    np.testing.assert_allclose(spectral_flux([3.0], [-2.0], [300e6], ref_freq=150e6), [[0.75]])
    with pytest.raises(ValueError, match="positive"):
        spectral_flux([1.0], [-0.8], [0.0])
    with pytest.raises(ValueError, match="equal length"):
        spectral_flux([1.0, 2.0], [-0.8], [150e6])


# ---------------------------------------------------------------------------
# geometry
# ---------------------------------------------------------------------------


def test_zenith_source():
    lmn = source_lmn([150.0], [-30.722], ra0_deg=150.0, lat_deg=-30.722)
    np.testing.assert_allclose(lmn, [[0.0, 0.0, 1.0]], atol=1e-12)


def test_known_directions():
    lat = -30.722
    cl = np.cos(np.radians(lat))
    # 1 h of RA east of the field: HA = -1 h, not yet transited, in the east
    lmn = source_lmn([165.0], [lat], ra0_deg=150.0, lat_deg=lat)[0]
    assert lmn[0] > 0
    np.testing.assert_allclose(lmn[0], cl * np.sin(np.radians(15.0)), atol=1e-14)
    # one hour west: l < 0, mirror image
    west = source_lmn([135.0], [lat], ra0_deg=150.0, lat_deg=lat)[0]
    np.testing.assert_allclose(west, lmn * [-1, 1, 1], atol=1e-14)
    # on the meridian 10 deg north of zenith
    north = source_lmn([150.0], [lat + 10.0], ra0_deg=150.0, lat_deg=lat)[0]
    np.testing.assert_allclose(north, [0.0, np.sin(np.radians(10)), np.cos(np.radians(10))], atol=1e-14)
    # south celestial pole: due south at altitude |lat|, whatever the LST
    pole = source_lmn([0.0, 123.0], [-90.0, -90.0], ra0_deg=150.0, lat_deg=lat)
    expect = [0.0, -np.cos(np.radians(30.722)), np.sin(np.radians(30.722))]
    np.testing.assert_allclose(pole, [expect, expect], atol=1e-14)
    # north celestial pole is below the horizon from the south
    npole = source_lmn([0.0], [90.0], ra0_deg=150.0, lat_deg=lat)
    assert not above_horizon(npole)[0]
    # unit vectors, RA periodic
    rng = np.random.default_rng(3)
    ra = rng.uniform(0, 360, 50)
    dec = np.degrees(np.arcsin(rng.uniform(-1, 1, 50)))
    v = source_lmn(ra, dec)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(source_lmn(ra + 360.0, dec), v, atol=1e-12)


def test_geometry_input_errors():
    with pytest.raises(ValueError, match="equal length"):
        source_lmn([1.0, 2.0], [0.0])
    with pytest.raises(ValueError, match=r"\[-90, 90\]"):
        source_lmn([1.0], [95.0])
    with pytest.raises(ValueError, match="lat_deg"):
        source_lmn([1.0], [0.0], lat_deg=100.0)
    with pytest.raises(ValueError, match="shape"):
        above_horizon(np.zeros((3, 2)))


def test_lst_time_hits_the_sidereal_time():
    t = lst_time(150.0)
    assert t.datetime.year == 2000
    lst = t.sidereal_time("mean", longitude=HERA_LON_DEG * u.deg).deg
    assert abs(((lst - 150.0 + 180.0) % 360.0) - 180.0) < 1e-7
    t2 = lst_time(10.0, kind="apparent")
    lst2 = t2.sidereal_time("apparent", longitude=HERA_LON_DEG * u.deg).deg
    assert abs(((lst2 - 10.0 + 180.0) % 360.0) - 180.0) < 1e-7


def test_exact_matches_astropy():
    """Exact formulas vs astropy AltAz at a 2000 epoch.

    astropy adds aberration (<= 20.5"), nutation and a few months of
    precession, light deflection and polar motion; with the mean sidereal
    time these stay below ~30": require < 40" everywhere above or near the
    horizon and a median of aberration size (10-25").
    """
    rng = np.random.default_rng(11)
    ra = rng.uniform(0, 360, 400)
    dec = np.degrees(np.arcsin(rng.uniform(-1, 1, 400)))
    exact = source_lmn(ra, dec, ra0_deg=150.0, lat_deg=-30.722)
    ap = source_lmn_astropy(ra, dec, ra0_deg=150.0, lat_deg=-30.722)
    sep = _ang_sep_arcsec(exact, ap)
    assert sep.max() < 40.0
    assert 10.0 < np.median(sep) < 25.0
    # and the east sign convention agrees with astropy's azimuth
    east_exact = source_lmn([165.0], [-30.722])[0]
    east = source_lmn_astropy([165.0], [-30.722])[0]
    assert east[0] > 0.2
    assert _ang_sep_arcsec(east[None], east_exact[None])[0] < 40.0
    zen = source_lmn_astropy([150.0], [-30.722])[0]
    assert np.degrees(np.arccos(zen[2])) * 3600 < 40.0


def test_field_sources_horizon_and_flux():
    cat = synthetic_catalog(rng=np.random.default_rng(0), seed_label=0)
    lmn, flux, names = field_sources(cat, freqs=FREQS)
    full = source_lmn(cat["ra"].values, cat["dec"].values)
    up = full[:, 2] > 0
    assert lmn.shape == (up.sum(), 3) and np.all(lmn[:, 2] > 0)
    np.testing.assert_allclose(lmn, full[up])
    assert flux.shape == (FREQS.size, up.sum())
    np.testing.assert_array_equal(names, cat["name"].values[up])
    f151 = field_sources(cat, freqs=[151e6])[1][0]
    np.testing.assert_allclose(f151, cat["flux"].values[up], rtol=1e-14)
    expect = cat["flux"].values[up] * (140e6 / 151e6) ** cat["spectral_index"].values[up]
    np.testing.assert_allclose(flux[0], expect, rtol=1e-13)
    with pytest.raises(ValueError, match="'spectral_index'"):
        field_sources(cat.drop_vars("spectral_index"), freqs=FREQS)

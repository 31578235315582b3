"""Tests of nonred.analyse.signal (no 21cmFAST needed) and of the Fig. 5 function."""

from __future__ import annotations

import builtins
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from nonred.analyse import signal
from nonred.analyse.signal import (
    read_signal_table,
    signal_dataset,
    signal_power_at,
    spherical_power,
    write_signal_table,
)

REPO = Path(__file__).resolve().parents[1]
TABLE = REPO / "resources" / "eor21cmfast_z8.5.csv"


# ---------------------------------------------------------------------------
# spherical_power
# ---------------------------------------------------------------------------


def test_white_noise_normalisation():
    """White noise of variance s^2 has P = s^2 V / N in every shell."""
    rng = np.random.default_rng(11)
    n, length, s = 48, 96.0, 3.0
    box = rng.normal(0.0, s, size=(n, n, n))
    k_h, delta2, n_modes = spherical_power(box, length, n_bins=12, h=1.0)
    power = 2 * np.pi**2 * delta2 / k_h**3
    expected = s**2 * length**3 / n**3
    # |T~|^2 of one Gaussian mode is exponential (std = mean) and the n modes
    # of a shell are n/2 independent pairs: each shell within 4 sigma ...
    sigma = np.sqrt(2.0 / n_modes)
    assert np.all(np.abs(power / expected - 1) < 4 * sigma)
    # ... the well-sampled shells within 5 % ...
    rich = n_modes >= 5000
    assert rich.sum() >= 3
    np.testing.assert_allclose(power[rich], expected, rtol=0.05)
    # ... and the mode-weighted mean of all shells (~55,000 pairs) within 2 %
    mean = np.sum(power * n_modes) / n_modes.sum()
    assert mean == pytest.approx(expected, rel=0.02)


def test_white_noise_non_cubic_cells():
    rng = np.random.default_rng(5)
    shape, lengths, s = (40, 32, 36), (80.0, 48.0, 90.0), 1.5
    box = rng.normal(0.0, s, size=shape)
    k_h, delta2, n_modes = spherical_power(box, lengths, n_bins=10, h=1.0)
    power = 2 * np.pi**2 * delta2 / k_h**3
    expected = s**2 * np.prod(lengths) / np.prod(shape)
    mean = np.sum(power * n_modes) / n_modes.sum()
    assert mean == pytest.approx(expected, rel=0.03)


def test_plane_wave_lands_in_its_shell():
    """A cosine of amplitude A along one axis: all power in the shell of its k."""
    n, length, m, amp = 32, 64.0, 5, 2.0
    x = np.arange(n) * length / n
    k0 = 2 * np.pi * m / length
    box = np.broadcast_to(amp * np.cos(k0 * x)[None, None, :], (n, n, n)) + 7.0  # mean removed
    k_h, delta2, n_modes = spherical_power(box, length, n_bins=15, h=1.0)
    power = 2 * np.pi**2 * delta2 / k_h**3
    peak = int(np.argmax(power))
    # the shell holding k0 has mean |k| close to k0 and everything else is empty of power
    edges = np.geomspace(2 * np.pi / length, np.pi * n / length, 16)
    assert edges[np.searchsorted(edges, k0) - 1] <= k_h[peak] <= edges[np.searchsorted(edges, k0)]
    others = np.delete(power, peak)
    assert np.all(others < 1e-20 * power[peak])
    # the two modes +-k0 carry |A V / 2|^2 / V each: mean over the shell's modes
    expected_total = 2 * (amp * length**3 / 2) ** 2 / length**3
    assert power[peak] * n_modes[peak] == pytest.approx(expected_total, rel=1e-10)


def test_mode_counts_match_full_fft():
    """Mode multiplicities of the rfft reproduce the full-FFT count in the shells."""
    n, length = 16, 16.0
    k_h, _, n_modes = spherical_power(np.random.default_rng(0).normal(size=(n, n, n)), length, n_bins=8, h=1.0)
    k = 2 * np.pi * np.fft.fftfreq(n, d=length / n)
    kmag = np.sqrt(k[:, None, None] ** 2 + k[None, :, None] ** 2 + k[None, None, :] ** 2)
    inside = (kmag > 0) & (kmag <= np.pi * n / length * (1 + 1e-9))
    assert n_modes.sum() == inside.sum()
    assert np.all(np.diff(k_h) > 0)


def test_delta2_invariant_under_h():
    rng = np.random.default_rng(3)
    box = rng.normal(size=(24, 24, 24))
    k1, d1, n1 = spherical_power(box, 50.0, n_bins=10, h=1.0)
    k2, d2, n2 = spherical_power(box, 50.0, n_bins=10, h=0.6766)
    np.testing.assert_allclose(k2, k1 / 0.6766, rtol=1e-12)
    np.testing.assert_allclose(d2, d1, rtol=1e-12)
    np.testing.assert_array_equal(n1, n2)
    # P in (Mpc/h)^3 is P in Mpc^3 times h^3
    np.testing.assert_allclose(2 * np.pi**2 * d2 / k2**3, 2 * np.pi**2 * d1 / k1**3 * 0.6766**3, rtol=1e-12)


def test_spherical_power_bad_input():
    good = np.zeros((8, 8, 8))
    with pytest.raises(ValueError, match="3-D"):
        spherical_power(np.zeros((8, 8)), 10.0, h=0.7)
    with pytest.raises(ValueError, match="NaN"):
        spherical_power(np.full((8, 8, 8), np.nan), 10.0, h=0.7)
    with pytest.raises(ValueError, match="box_length_mpc"):
        spherical_power(good, -1.0, h=0.7)
    with pytest.raises(ValueError, match="h must be positive"):
        spherical_power(good, 10.0, h=0.0)
    with pytest.raises(ValueError, match="complex"):
        spherical_power(good + 0j, 10.0, h=0.7)
    with pytest.raises(ValueError, match="n_bins"):
        spherical_power(good, 10.0, n_bins=0, h=0.7)


# ---------------------------------------------------------------------------
# Tables and datasets
# ---------------------------------------------------------------------------


def _toy_table() -> dict:
    k = np.geomspace(0.04, 2.0, 12)
    return {
        "k": k,
        "delta2": 10.0 * (k / 0.2) ** 0.5 + 1.0 / 3.0,
        "n_modes": np.arange(1, 13) * 6,
        "generator": "test",
        "version": "4.1.1",
        "redshift": 8.5,
        "box_len_mpc": 256.0,
        "hii_dim": 128,
        "seed": 7,
        "neutral_fraction": 0.55,
        "h": 0.6766,
        "rsd": "none",
        "flag": True,
        "runtime_s": 12.3,
    }


def test_write_read_round_trip(tmp_path):
    table = _toy_table()
    path = tmp_path / "sig.csv"
    write_signal_table(path, table)
    text = path.read_text()
    assert text.startswith("#")
    assert '# units: {"k": "h/Mpc", "delta2": "mK^2", "n_modes": "1"}' in text
    assert "runtime_s" not in text  # not reproducible, kept out of the file
    ds = read_signal_table(path)
    np.testing.assert_array_equal(ds["k"].values, table["k"])  # exact: repr round-trips
    np.testing.assert_array_equal(ds["delta2"].values, table["delta2"])
    np.testing.assert_array_equal(ds["n_modes"].values, table["n_modes"])
    assert ds.attrs["seed"] == 7 and ds.attrs["redshift"] == 8.5 and ds.attrs["version"] == "4.1.1"
    assert ds.attrs["flag"] == "true"  # JSON text in netCDF-safe form
    assert ds.attrs["source_file"] == "sig.csv"
    # writing twice gives the same bytes
    write_signal_table(tmp_path / "again.csv", table)
    assert (tmp_path / "again.csv").read_bytes() == path.read_bytes()


def test_signal_dataset_contract(tmp_path):
    t = _toy_table()
    ds = signal_dataset(t["k"], t["delta2"], attrs={"seed": 7, "extra": {"a": 1}})
    assert ds["k"].attrs["units"] == "h/Mpc"
    assert ds["delta2"].attrs["units"] == "mK^2"
    assert ds["power"].attrs["units"] == "mK^2 (Mpc/h)^3"
    np.testing.assert_allclose(ds["power"].values, 2 * np.pi**2 * t["delta2"] / t["k"] ** 3, rtol=1e-14)
    # netCDF can hold it
    ds.to_netcdf(tmp_path / "eor21.nc")
    back = xr.open_dataset(tmp_path / "eor21.nc")
    np.testing.assert_allclose(back["power"].values, ds["power"].values)
    assert back.attrs["extra"] == '{"a": 1}'
    back.close()


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("k,power\n0.1,1\n0.2,2\n", r"missing column\(s\) \['delta2'\]"),
        ("k,delta2\n0.2,1\n0.1,2\n", "strictly increasing"),
        ("k,delta2\n0.1,1\n0.1,2\n", "strictly increasing"),
        ("k,delta2\n-0.1,1\n0.2,2\n", "k must be positive"),
        ("k,delta2\n0.1,1\n0.2,-2\n", "delta2 must be positive"),
        ("k,delta2\n0.1,nan\n0.2,2\n", "NaN or infinite"),
        ("k,delta2\n0.1,inf\n0.2,2\n", "NaN or infinite"),
        ("k,delta2\n0.1,abc\n0.2,2\n", "not numeric"),
        ("k,delta2\n0.1,1\n", "at least 2 rows"),
        ("# title\n# only: 1\n", "no data"),
        ('# title\n# units: {"k": "1/Mpc", "delta2": "mK^2"}\nk,delta2\n0.1,1\n0.2,2\n', "expected 'h/Mpc'"),
        ("# title\n# seed: {not json\nk,delta2\n0.1,1\n0.2,2\n", "not valid JSON"),
        ("k,delta2,n_modes\n0.1,1,0\n0.2,2,3\n", "n_modes must be positive integers"),
    ],
)
def test_malformed_tables_raise(tmp_path, body, match):
    path = tmp_path / "bad_table.csv"
    path.write_text(body)
    with pytest.raises(ValueError, match=match) as info:
        read_signal_table(path)
    assert "bad_table.csv" in str(info.value)


def test_write_rejects_bad_columns(tmp_path):
    t = _toy_table()
    t["delta2"] = -t["delta2"]
    with pytest.raises(ValueError, match="delta2 must be positive"):
        write_signal_table(tmp_path / "x.csv", t)
    with pytest.raises(ValueError, match="missing column"):
        write_signal_table(tmp_path / "x.csv", {"k": [0.1, 0.2]})
    assert not (tmp_path / "x.csv").exists()


def test_read_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_signal_table(tmp_path / "nope.csv")


@pytest.mark.skipif(not TABLE.exists(), reason="committed 21cmFAST table not present")
def test_committed_table_is_valid():
    ds = read_signal_table(TABLE)
    k, d2 = ds["k"].values, ds["delta2"].values
    assert np.all(np.isfinite(d2)) and np.all(d2 > 0)
    assert k[0] < 0.05 and k[-1] > 2.0  # h/Mpc: fundamental of 256 Mpc to the Nyquist of 2 Mpc cells
    assert ds.attrs["code"] == "21cmFAST" and ds.attrs["version"] == "4.1.1"
    assert ds.attrs["redshift"] == 8.5 and ds.attrs["zeta"] == 20.0 and ds.attrs["r_mfp_mpc"] == 15.0
    assert ds.attrs["tvir_k"] == pytest.approx(2e4)
    assert 0.3 < ds.attrs["neutral_fraction"] < 0.7  # "about half ionised"
    # Delta^2 of order 10 mK^2 on the scales that matter (0.1-1 h/Mpc)
    mid = (k > 0.1) & (k < 1.0)
    assert np.all((d2[mid] > 1.0) & (d2[mid] < 100.0))
    # k conversion consistent with the recorded h: fundamental is 2 pi / L / h
    assert k[0] == pytest.approx(2 * np.pi / ds.attrs["box_len_mpc"] / ds.attrs["h"], rel=0.05)


# ---------------------------------------------------------------------------
# signal_power_at
# ---------------------------------------------------------------------------


def test_power_at_nodes_is_exact():
    t = _toy_table()
    ds = signal_dataset(t["k"], t["delta2"])
    np.testing.assert_allclose(signal_power_at(ds, t["k"]), ds["power"].values, rtol=1e-12)


def test_power_at_power_law_everywhere():
    """A pure power law is reproduced between and beyond the nodes."""
    k = np.geomspace(0.05, 1.0, 7)
    ds = signal_dataset(k, 3.0 * k**1.5)  # P = 6 pi^2 k^-1.5
    kq = np.array([[0.01, 0.07], [0.5, 4.0]])
    got = signal_power_at(ds, kq)
    assert got.shape == kq.shape
    np.testing.assert_allclose(got, 6 * np.pi**2 * kq**-1.5, rtol=1e-10)
    assert signal_power_at(ds, 0.3).shape == ()


def test_power_at_extrapolation_uses_tail_slope():
    k = np.array([0.1, 0.2, 0.4, 0.8])
    d2 = np.array([1.0, 2.0, 4.0, 16.0])
    ds = signal_dataset(k, d2)
    p = ds["power"].values
    # beyond the last node: the last segment's log-log slope
    slope = np.log(p[-1] / p[-2]) / np.log(2.0)
    assert signal_power_at(ds, 1.6) == pytest.approx(p[-1] * 2.0**slope, rel=1e-12)
    # with n_tail=4 the slope is the least-squares one over all nodes
    fit = np.polyfit(np.log(k), np.log(p), 1)[0]
    assert signal_power_at(ds, 0.05, n_tail=4) == pytest.approx(p[0] * 0.5**fit, rel=1e-12)
    # between nodes: log-log interpolation (geometric mean at the log midpoint)
    assert signal_power_at(ds, np.sqrt(0.1 * 0.2)) == pytest.approx(np.sqrt(p[0] * p[1]), rel=1e-12)


def test_power_at_bad_input():
    t = _toy_table()
    ds = signal_dataset(t["k"], t["delta2"])
    with pytest.raises(ValueError, match="k = 0"):
        signal_power_at(ds, [0.0, 0.1])
    with pytest.raises(ValueError, match="positive and finite"):
        signal_power_at(ds, [np.nan])
    with pytest.raises(ValueError, match="n_tail"):
        signal_power_at(ds, 0.1, n_tail=1)
    with pytest.raises(ValueError, match="'power'"):
        signal_power_at(ds.drop_vars("power"), 0.1)


# ---------------------------------------------------------------------------
# run_21cmfast without 21cmFAST
# ---------------------------------------------------------------------------


def test_run_21cmfast_missing_dependency(monkeypatch):
    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name == "py21cmfast" or name.startswith("py21cmfast."):
            raise ModuleNotFoundError("No module named 'py21cmfast'")
        return real_import(name, *args, **kwargs)

    monkeypatch.delitem(sys.modules, "py21cmfast", raising=False)
    monkeypatch.setattr(builtins, "__import__", fake_import)
    with pytest.raises(ImportError) as info:
        signal.run_21cmfast(hii_dim=16, box_len=64.0)
    message = str(info.value)
    assert "nonred[signal]" in message
    assert "21cmFAST==4.1.1" in message
    assert "libfftw3-dev" in message and "libgsl-dev" in message


def test_run_21cmfast_validates_before_importing():
    with pytest.raises(ValueError, match="r_mfp"):
        signal.run_21cmfast(box_len=30.0, r_mfp=15.0)
    with pytest.raises(ValueError, match="hii_dim"):
        signal.run_21cmfast(hii_dim=4)
    with pytest.raises(ValueError, match="zeta"):
        signal.run_21cmfast(zeta=-1.0)


# ---------------------------------------------------------------------------
# Figure 5
# ---------------------------------------------------------------------------


def test_fig05_signal():
    from matplotlib.figure import Figure

    from nonred.report.plots.signal import fig05_signal

    t = _toy_table()
    ds = signal_dataset(t["k"], t["delta2"])
    kperp = np.linspace(0.005, 0.2, 20)
    kpar = np.linspace(0.0, 2.5, 30)
    fig = fig05_signal(ds, kperp=kperp, kpar=kpar)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    mesh = ax.collections[0]
    values = np.asarray(mesh.get_array()).reshape(kpar.size, kperp.size)
    kk = np.hypot(kperp[None, :], kpar[:, None])
    np.testing.assert_allclose(values, signal_power_at(ds, kk), rtol=1e-12)
    assert "$h$/Mpc" in ax.get_xlabel() and "$h$/Mpc" in ax.get_ylabel()
    with pytest.raises(ValueError, match="kperp"):
        fig05_signal(ds, kperp=np.array([[0.1]]), kpar=kpar)
    with pytest.raises(ValueError, match="kpar"):
        fig05_signal(ds, kperp=kperp, kpar=np.array([-1.0, 1.0]))

"""netCDF writing: complex values, units, provenance, atomicity."""

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from nonred import __version__
from nonred.io import CorruptFileError, MissingUnitsError, config_sha256, read_dataset, write_csv, write_dataset


def _ds():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(4, 3)) + 1j * rng.normal(size=(4, 3))
    return xr.Dataset(
        {"vis": (("freq", "bl"), v, {"units": "Jy"}), "used": ("bl", np.array([True, False, True]), {"units": "1"})},
        coords={"freq": ("freq", np.linspace(1e8, 2e8, 4), {"units": "Hz"})},
        attrs={"cutoff": None},
    )


def test_round_trip_complex_and_provenance(tmp_path):
    ds = _ds()
    cfg = {"b": [1, 2], "a": {"y": 1.0, "x": "s"}}
    path = tmp_path / "sub" / "x.nc"
    write_dataset(ds, path, config=cfg)
    back = read_dataset(path)
    np.testing.assert_array_equal(back["vis"].values, ds["vis"].values)
    assert back["vis"].dtype == np.complex128
    assert back["used"].dtype == bool and back["used"].values.tolist() == [True, False, True]
    assert back.attrs["config_sha256"] == config_sha256(cfg)
    assert back.attrs["nonred_version"] == __version__
    assert back.attrs["cutoff"] == "none"
    assert back["vis"].attrs["units"] == "Jy"
    assert list(tmp_path.joinpath("sub").iterdir()) == [path]


def test_config_hash_ignores_key_order():
    assert config_sha256({"a": 1, "b": {"c": 2, "d": 3}}) == config_sha256({"b": {"d": 3, "c": 2}, "a": 1})
    assert config_sha256({"a": 1}) != config_sha256({"a": 2})
    assert len(config_sha256({})) == 64


def test_missing_units_refused_and_nothing_written(tmp_path):
    ds = _ds()
    ds["bad"] = ("bl", np.zeros(3))
    with pytest.raises(MissingUnitsError, match="bad"):
        write_dataset(ds, tmp_path / "x.nc")
    assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_nothing(tmp_path):
    ds = _ds()
    ds.attrs["unstorable"] = {"a": 1}  # netCDF cannot store a dict attribute
    with pytest.raises(Exception):
        write_dataset(ds, tmp_path / "x.nc")
    assert list(tmp_path.iterdir()) == []


def test_read_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such pipeline file"):
        read_dataset(tmp_path / "nope.nc")


def test_write_csv(tmp_path):
    write_csv(pd.DataFrame({"a": [1, 2], "b": [0.5, 0.25]}), tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_text() == "a,b\n1,0.5\n2,0.25\n"


def test_same_dataset_gives_same_bytes(tmp_path):
    import time

    ds = _ds()
    write_dataset(ds, tmp_path / "a.nc", config={"a": 1})
    time.sleep(1.1)  # a timestamp in the file would now differ
    write_dataset(ds, tmp_path / "b.nc", config={"a": 1})
    assert (tmp_path / "a.nc").read_bytes() == (tmp_path / "b.nc").read_bytes()


@pytest.mark.parametrize("mask", [0o022, 0o002, 0o077])
def test_outputs_get_the_users_umask(tmp_path, mask):
    """Atomic writes end with the mode a plain open() would give (0666 & ~umask), not mkstemp's 0600."""
    import os
    import stat

    from nonred.io import write_text

    old = os.umask(mask)
    try:
        write_text("x", tmp_path / "out.txt")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "out.txt").stat().st_mode) == 0o666 & ~mask


def test_read_selected_variables_keeps_coords_and_attributes(tmp_path):
    path = tmp_path / "x.nc"
    write_dataset(_ds(), path, config={"a": 1})
    some = read_dataset(path, variables=("used", "not_in_the_file"))
    assert list(some.data_vars) == ["used"] and some["used"].dtype == bool
    assert some["freq"].attrs["units"] == "Hz" and some.attrs["config_sha256"] == config_sha256({"a": 1})
    none = read_dataset(path, variables=())
    assert list(none.data_vars) == [] and none.attrs["cutoff"] == "none"


def test_read_vis_for_reads_what_each_step_uses(tmp_path):
    from nonred.workflow.jobs import read_vis_for

    rng = np.random.default_rng(1)
    names = ("vis_obs", "vis_true", "vis_redundant", "gain_true")
    data = {k: (("freq", "bl"), rng.normal(size=(4, 3)) + 0j, {"units": "Jy"}) for k in names}
    coords = {"freq": ("freq", np.linspace(1e8, 2e8, 4), {"units": "Hz"})}
    quiet, noisy = tmp_path / "quiet.nc", tmp_path / "noisy.nc"
    write_dataset(xr.Dataset(data, coords=coords, attrs={"noise_std": 0.0}), quiet, config={})
    write_dataset(xr.Dataset(data, coords=coords, attrs={"noise_std": 0.5}), noisy, config={})
    assert sorted(read_vis_for(quiet, "calibrate").data_vars) == ["gain_true", "vis_obs", "vis_redundant"]
    assert sorted(read_vis_for(quiet, "pspec").data_vars) == ["vis_obs"]
    both = read_vis_for(noisy, "pspec")
    assert sorted(both.data_vars) == ["gain_true", "vis_obs", "vis_true"] and both.attrs["noise_std"] == 0.5
    with pytest.raises(ValueError, match="unknown step"):
        read_vis_for(quiet, "simulate")


def test_read_without_some_variables(tmp_path):
    path = tmp_path / "x.nc"
    write_dataset(_ds(), path, config={})
    assert list(read_dataset(path, drop=("vis", "absent")).data_vars) == ["used"]


@pytest.mark.parametrize("keep", [0.5, 0.1, 0.0])
def test_truncated_file_is_named_with_what_to_do(tmp_path, keep):
    path = tmp_path / "vis" / "x.nc"
    write_dataset(_ds(), path)
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(CorruptFileError, match=r"cannot read .*x\.nc as netCDF.*Delete it .*rerun Snakemake"):
        read_dataset(path)


def test_garbage_file_is_named(tmp_path):
    path = tmp_path / "cal.nc"
    path.write_text("not a netCDF file\n")
    with pytest.raises(CorruptFileError, match="cal.nc"):
        read_dataset(path)

"""nonred.sky.read_catalog on empty, header-only and incomplete files: a clear message naming the file."""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from astropy.table import Table

from nonred.sky.readers import read_catalog

HEADER = "name,ra_deg,dec_deg,flux_151mhz_jy,spectral_index\n"
ROW = "GLEAM J100000-300000,150.0,-30.0,20.0,-0.8\n"


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _message(path: Path) -> str:
    """The ValueError message of reading ``path`` (and that it is not a pandas/astropy exception type)."""
    with pytest.raises(ValueError) as info:
        read_catalog(path)
    assert type(info.value) is ValueError
    return str(info.value)


@pytest.mark.parametrize("name", ["empty.csv", "empty.fits", "empty.vot", "empty_no_suffix"])
def test_zero_byte_file_is_named_as_empty(tmp_path, name):
    path = _write(tmp_path, name, "")
    msg = _message(path)
    assert str(path) in msg
    assert "is empty (0 bytes)" in msg
    assert "flux_151mhz_jy" in msg  # says what was expected


@pytest.mark.parametrize("text", ["\n\n", "# GLEAM sources\n# none yet\n", "  \n# comment\n\n"])
def test_blank_or_comment_only_csv_has_no_header(tmp_path, text):
    path = _write(tmp_path, "blank.csv", text)
    msg = _message(path)
    assert str(path) in msg
    assert "no header line" in msg
    assert "No columns to parse" not in msg  # not the pandas wording


@pytest.mark.parametrize("text", [HEADER, "# a comment\n" + HEADER, HEADER + "\n\n"])
def test_header_only_csv_has_no_rows(tmp_path, text):
    path = _write(tmp_path, "header.csv", text)
    msg = _message(path)
    assert re.search(rf"catalogue {re.escape(str(path))} has column names but no rows of data", msg)


@pytest.mark.parametrize("fmt,suffix", [("fits", ".fits"), ("votable", ".vot")])
def test_header_only_table_file_has_no_rows(tmp_path, fmt, suffix):
    table = Table(
        {
            "GLEAM": np.array([], dtype=str),
            "RAJ2000": np.array([], dtype=float),
            "DEJ2000": np.array([], dtype=float),
            "Fint151": np.array([], dtype=float),
            "alpha": np.array([], dtype=float),
        }
    )
    path = tmp_path / f"gleamegc{suffix}"
    table.write(path, format=fmt)
    msg = _message(path)
    assert str(path) in msg and "no rows of data" in msg


@pytest.mark.parametrize("column", ["ra_deg", "dec_deg", "flux_151mhz_jy", "spectral_index"])
def test_missing_column_is_named(tmp_path, column):
    frame = pd.read_csv(io.StringIO(HEADER + ROW))
    path = _write(tmp_path, "partial.csv", frame.drop(columns=column).to_csv(index=False))
    msg = _message(path)
    assert str(path) in msg
    assert f"missing column(s) {column!r}" in msg
    assert "closest layout: project CSV layout" in msg


def test_name_column_is_optional(tmp_path):
    frame = pd.read_csv(io.StringIO(HEADER + ROW)).drop(columns="name")
    cat = read_catalog(_write(tmp_path, "noname.csv", frame.to_csv(index=False)))
    assert list(cat["name"].values) == ["noname_0"]


def test_missing_column_of_a_fits_layout_is_named(tmp_path):
    table = Table({"GLEAM_RAJ2000": [150.0], "GLEAM_DEJ2000": [-30.0], "int_flux_151": [20.0]})
    path = tmp_path / "g4jy.fits"
    table.write(path, format="fits")
    msg = _message(path)
    assert str(path) in msg and "'GLEAM_alpha'" in msg and "G4Jy" in msg


def test_header_with_missing_column_reports_the_column_first(tmp_path):
    """A header-only file that also lacks a column: the column is the first thing to fix."""
    path = _write(tmp_path, "short.csv", "name,ra_deg,dec_deg,flux_151mhz_jy\n")
    msg = _message(path)
    assert "'spectral_index'" in msg and str(path) in msg

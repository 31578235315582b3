"""Integration: one ``uvbeam`` scenario through the reduced DAG (vis -> cal -> pspec), against its poly twin.

The beam file is the poly beam's Chebyshev fit sampled on a grid at the
reduced config's channels, written to the temporary copy of the repository
and named by an overlay config; a truncated file stops Snakemake when the
config is read, before anything is written.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("pyuvdata")

from conftest import ROOT  # noqa: E402

from nonred.config import frequencies  # noqa: E402
from nonred.io import read_dataset  # noqa: E402

pytestmark = pytest.mark.integration

OVERLAY = {
    "beam": {"uvbeam_file": "beam/poly.fits"},
    # position, stretch and rotation at fiducial: a set both beams take (uvbeam's own "fiducial")
    "error_sets": {"uvfid": {"position": 0.02, "stretch": 0.02, "rotation": 10.0}},
}
TARGETS = (
    "results/pspec/hera_uvbeam_uvfid_s1_cut3.nc",
    "results/pspec/hera_poly_uvfid_s1_cut3.nc",
)


def _snakemake(workdir: Path, overlay: str, *targets: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "snakemake", "-c2", "--configfile", "config/ci.yaml", overlay, "--", *targets]
    return subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=1200)


@pytest.fixture(scope="module")
def run(workflow_copy):
    from test_uvbeamwire import write_poly_uvbeam

    work = workflow_copy("uvdag")
    from nonred.config import deep_merge

    cfg = deep_merge(
        yaml.safe_load((ROOT / "config" / "config.yaml").read_text()),
        yaml.safe_load((ROOT / "config" / "ci.yaml").read_text()),
    )
    (work / "beam").mkdir()
    write_poly_uvbeam(work / "beam" / "poly.fits", frequencies(cfg), "power")
    (work / "uvbeam.yaml").write_text(yaml.safe_dump(OVERLAY))
    proc = _snakemake(work, "uvbeam.yaml", *TARGETS)
    if proc.returncode != 0:
        raise AssertionError(f"snakemake failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-8000:]}")
    return work


def test_the_uvbeam_scenario_runs_and_matches_its_poly_twin(run):
    res = run / "results"
    uv, poly = (read_dataset(res / "vis" / f"hera_{b}_uvfid_s1.nc") for b in ("uvbeam", "poly"))
    assert uv.attrs["beam"] == "uvbeam" and uv.attrs["beam_file"] == "beam/poly.fits"
    assert uv.attrs["beam_file_type"] == "power" and len(uv.attrs["beam_file_sha256"]) == 64
    for name in ("beam_xstretch", "beam_ystretch", "beam_rotation_deg"):
        np.testing.assert_array_equal(uv[name].values, poly[name].values)
    assert np.std(uv["beam_xstretch"].values - 1) > 0.005  # the antennas are perturbed
    scale = np.abs(poly["vis_true"].values).max()
    # measured 6.6e-5 (vis_true) and 2.6e-5 (vis_redundant) of the largest |V| (hex 4 split, the 66
    # GLEAM sources above the horizon, 16 channels on the file's): the file's cubic splines err by up
    # to 1.5e-4 in A for the sources at za 86-90 deg, at the grid's horizon edge (1.3e-6 within za 80 deg)
    for name in ("vis_true", "vis_redundant"):
        err = np.abs(uv[name].values - poly[name].values).max() / scale
        assert err < 2e-4, (name, err)
    cal_uv, cal_poly = (read_dataset(res / "cal" / f"hera_{b}_uvfid_s1_cut3.nc") for b in ("uvbeam", "poly"))
    assert bool(cal_uv["converged"].all())
    assert np.abs(cal_uv["gain"].values - cal_poly["gain"].values).max() < 1e-4  # measured 2.6e-5
    ps_uv, ps_poly = (read_dataset(res / "pspec" / f"hera_{b}_uvfid_s1_cut3.nc") for b in ("uvbeam", "poly"))
    assert ps_uv.attrs["Omega_pp"] == uv.attrs["beam_omega_pp_sr"]
    assert ps_uv.attrs["Omega_pp"] == pytest.approx(ps_poly.attrs["Omega_pp"], rel=2e-4)  # measured 7.8e-5
    a, b = ps_uv["power"].values, ps_poly["power"].values
    assert np.nanmax(np.abs(a - b)) < 2e-4 * np.nanmax(np.abs(b))  # measured 7.4e-5 of the largest power


def test_a_corrupt_beam_file_stops_before_anything_is_written(run, tmp_path):
    bad = run / "beam" / "truncated.fits"
    bad.write_bytes((run / "beam" / "poly.fits").read_bytes()[:10000])
    (run / "bad.yaml").write_text(yaml.safe_dump({**OVERLAY, "beam": {"uvbeam_file": "beam/truncated.fits"}}))
    before = sorted(p.relative_to(run) for p in (run / "results").rglob("*"))
    proc = _snakemake(run, "bad.yaml", "results/pspec/hera_uvbeam_uvfid_s2_cut3.nc")
    assert proc.returncode != 0
    assert "beam.uvbeam_file 'beam/truncated.fits'" in proc.stderr + proc.stdout
    assert "is not a beam file pyuvdata's UVBeam can use" in proc.stderr + proc.stdout
    assert sorted(p.relative_to(run) for p in (run / "results").rglob("*")) == before

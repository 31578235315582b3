"""The beam from a file (``beam: uvbeam``) wired through the scenario: errors, antennas, vis, records, Omega_pp, config.

The beam file is built here: the poly beam's Chebyshev fit sampled on a grid
(0.5 deg in zenith angle, 2 deg in azimuth) at the simulated channels, so
that the uvbeam scenario must reproduce the poly scenario up to the spatial
interpolation of the file (and the sign of ``A`` near its nulls, which a
file's modulus does not keep).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pyuvdata = pytest.importorskip("pyuvdata")

from nonred.config import check_config, deep_merge  # noqa: E402
from nonred.instrument.antennas import draw_gains, draw_scenario_antennas  # noqa: E402
from nonred.instrument.layout import build_layout  # noqa: E402
from nonred.instrument.polybeam import OUTLIER_STRETCH, poly_omega_p, poly_omega_pp, poly_voltage  # noqa: E402
from nonred.instrument.uvbeam import UVBeamBeams  # noqa: E402
from nonred.io import file_sha256  # noqa: E402
from nonred.names import ConfigError, parse_errors  # noqa: E402
from nonred.simulate.visibilities import simulate_redundant, simulate_scenario  # noqa: E402
from nonred.workflow.power import _omega_pp, nominal_omega_pp  # noqa: E402

HEX3 = build_layout(3, 14.6, split=False)  # 19 antennas
FREQS = np.linspace(140e6, 160e6, 8)
ZA = np.radians(np.arange(0.0, 90.01, 0.5))
AZ = np.radians(np.arange(0.0, 360.0, 2.0))
#: position, stretch and rotation at fiducial: uvbeam's "fiducial", and a set the poly beam also takes
UVFID = {"uvfid": {"position": 0.02, "stretch": 0.02, "rotation": 10.0}}


def write_poly_uvbeam(path: Path, freqs: np.ndarray = FREQS, beam_type: str = "efield") -> Path:
    """A beam file holding the poly beam's fit sampled on the az-za grid at ``freqs`` (the tests' beam)."""
    amp = poly_voltage(ZA, freqs, exact=True)[:, :, None] * np.ones(AZ.size)  # (freq, za, az)
    kw = dict(
        telescope_name="test",
        data_normalization="peak",
        freq_array=np.asarray(freqs, dtype=float),
        pixel_coordinate_system="az_za",
        axis1_array=AZ,
        axis2_array=ZA,
        feed_array=["x", "y"],
        feed_angle=[np.pi / 2, 0.0],
    )
    if beam_type == "power":
        beam = pyuvdata.UVBeam.new(polarization_array=["xx"], **kw)
        beam.data_array[0, 0] = amp**2
    else:
        beam = pyuvdata.UVBeam.new(**kw)
        beam.data_array[:] = 0
        beam.data_array[1, 0] = amp  # the za-hat component of the x feed
        beam.data_array[0, 1] = amp
    beam.write_beamfits(str(path), clobber=True)
    return path


@pytest.fixture(scope="module")
def beam_file(tmp_path_factory) -> Path:
    return write_poly_uvbeam(tmp_path_factory.mktemp("uvbeam") / "poly.fits")


def _sky(n_src=12, seed=9):
    rng = np.random.default_rng(seed)
    n = rng.uniform(np.cos(np.radians(80)), 1.0, n_src)
    phi = rng.uniform(0, 2 * np.pi, n_src)
    s = np.sqrt(1 - n**2)
    lmn = np.column_stack([s * np.cos(phi), s * np.sin(phi), n])
    flux = rng.uniform(15, 100, n_src) * (FREQS[:, None] / 151e6) ** rng.normal(-0.8, 0.2, n_src)
    return lmn, flux


def _scenario(beam, errors, path=None, *, seed=3, sets=UVFID, outlier_antenna=0):
    lmn, flux = _sky()
    sig = parse_errors(errors, beam=beam, sets=sets)
    ants, pert = draw_scenario_antennas(HEX3.n_ant, sigmas=sig, beam=beam, seed=seed, outlier_antenna=outlier_antenna)
    kw = {"poly_beams": pert}
    if beam == "uvbeam":
        uv = UVBeamBeams.from_file(path, n_ant=HEX3.n_ant)
        kw = {"uv_beams": uv.with_perturbations(pert.xstretch, pert.ystretch, pert.rotation_deg)}
    gains = draw_gains(FREQS, HEX3.n_ant, seed=seed)
    ds = simulate_scenario(HEX3, freqs=FREQS, lmn=lmn, flux=flux, beam=beam, antennas=ants, gains=gains, **kw)
    return ds, ants, pert


def test_a_measured_beam_takes_positions_stretch_and_rotation():
    sig = parse_errors("fiducial", beam="uvbeam")
    assert sig == {"position": 0.02, "stretch": 0.02, "rotation": 10.0, "outlier": 0.0}
    assert parse_errors("rotation-high", beam="uvbeam")["rotation"] == "uniform"
    assert parse_errors("uvfid", beam="uvbeam", sets=UVFID) == sig
    out = parse_errors("o", beam="uvbeam", sets={"o": {"stretch": 0.02, "outlier": True}})
    assert out["outlier"] == 1.0
    for name in ("beamsize-low", "pointing-fiducial", "mainlobe-fiducial", "sidelobe-high"):
        with pytest.raises(ConfigError, match=rf"errors '{name}' asks for .*beam 'uvbeam'.*stretch, rotation"):
            parse_errors(name, beam="uvbeam")
    with pytest.raises(ConfigError, match="mainlobe, sidelobe"):
        parse_errors("polyoutlier", beam="uvbeam", sets={"polyoutlier": {"mainlobe": 0.02, "sidelobe": 0.1}})


def test_uvbeam_draws_are_the_poly_beams_stretches_and_rotations():
    for errors in ("uvfid", "stretch-high", "rotation-high"):
        poly_sig = parse_errors(errors, beam="poly", sets=UVFID)
        uv_sig = parse_errors(errors, beam="uvbeam", sets=UVFID)
        pa, pp = draw_scenario_antennas(HEX3.n_ant, sigmas=poly_sig, beam="poly", seed=5)
        ua, up = draw_scenario_antennas(HEX3.n_ant, sigmas=uv_sig, beam="uvbeam", seed=5)
        np.testing.assert_array_equal(ua.dpos, pa.dpos)
        for name in ("xstretch", "ystretch", "rotation_deg"):
            np.testing.assert_array_equal(getattr(up, name), getattr(pp, name))
        assert np.all(up.mainlobe_scale == 1.0) and up.perturb_scale == 0.0
    sets = {"o": {"stretch": 0.02, "outlier": True}}
    _, up = draw_scenario_antennas(
        HEX3.n_ant, sigmas=parse_errors("o", beam="uvbeam", sets=sets), beam="uvbeam", seed=5, outlier_antenna=3
    )
    assert up.xstretch[3] == up.ystretch[3] == OUTLIER_STRETCH  # both axes (Choudhuri et al.'s pipeline)
    with pytest.raises(ValueError, match="beam uvbeam must have the types"):
        draw_scenario_antennas(HEX3.n_ant, sigmas=parse_errors("fiducial", beam="poly"), beam="uvbeam", seed=5)


def test_uvbeam_vis_equal_the_poly_vis_to_the_interpolation_error(beam_file):
    uv, _, up = _scenario("uvbeam", "uvfid", beam_file)
    poly, _, pp = _scenario("poly", "uvfid")
    np.testing.assert_array_equal(up.xstretch, pp.xstretch)
    scale = np.abs(poly["vis_true"].values).max()
    err = np.abs(uv["vis_true"].values - poly["vis_true"].values).max() / scale
    # measured 2.3e-6 of the largest |V| (2.8e-6 for vis_redundant; 3.8e-6 with stretch-high): hex 3,
    # 12 sources to za 80 deg, the file's channels the simulated ones. The cubic splines on the 0.5 deg
    # grid err by up to 7.4e-4 in A, but only near the nulls, where A (and |A| - A) is small
    assert err < 1e-5, err
    red = np.abs(uv["vis_redundant"].values - poly["vis_redundant"].values).max() / scale
    assert red < 1e-5, red
    np.testing.assert_array_equal(uv["antpos_true"].values, poly["antpos_true"].values)
    # without perturbations the uvbeam antennas are redundant: vis_true is vis_redundant per group
    none, _, _ = _scenario("uvbeam", "none", beam_file)
    v, r = none["vis_true"].values, none["vis_redundant"].values
    expect = np.where(HEX3.bl_sign[None, :] < 0, np.conj(r[:, HEX3.bl_group]), r[:, HEX3.bl_group])
    np.testing.assert_allclose(v, expect, rtol=0, atol=1e-12 * np.abs(r).max())


def test_uvbeam_vis_records_the_beam_and_its_file(beam_file, tmp_path):
    from nonred.io import read_dataset, write_dataset

    ds, _, pert = _scenario("uvbeam", "fiducial", beam_file)
    assert ds.attrs["beam"] == "uvbeam" and ds.attrs["baseline_beam"] == "sqrt_power"
    for name, values in (("beam_xstretch", pert.xstretch), ("beam_ystretch", pert.ystretch)):
        assert ds[name].dims == ("ant",) and ds[name].attrs["units"] == "1"
        np.testing.assert_array_equal(ds[name].values, values)
    assert ds["beam_rotation_deg"].attrs["units"] == "deg"
    assert "beam_mainlobe_scale" not in ds and "beam_perturb_coeffs" not in ds  # the poly model's only
    assert ds.attrs["beam_file"] == str(beam_file) and ds.attrs["beam_file_type"] == "efield"
    assert ds.attrs["beam_file_sha256"] == file_sha256(beam_file)
    f0 = float(np.mean(FREQS))
    assert ds.attrs["beam_omega_freq_hz"] == f0
    assert ds.attrs["beam_omega_p_sr"] == pytest.approx(float(poly_omega_p(np.array([f0]))[0]), rel=5e-5)
    assert ds.attrs["beam_omega_pp_sr"] == pytest.approx(float(poly_omega_pp(np.array([f0]))[0]), rel=2e-4)
    path = tmp_path / "v.nc"
    write_dataset(ds, path, config_hash="x")
    back = read_dataset(path, variables=("vis_obs",))  # what the pspec step reads
    assert _omega_pp(back, "uvbeam", f0, 6.0) == ds.attrs["beam_omega_pp_sr"]
    with pytest.raises(ValueError, match="band centre"):
        _omega_pp(back, "uvbeam", f0 + 1e6, 6.0)
    del back.attrs["beam_omega_pp_sr"]
    with pytest.raises(ValueError, match="must record beam_omega_pp_sr"):
        _omega_pp(back, "uvbeam", f0, 6.0)


def test_omega_of_the_file_beam_is_the_poly_beams(beam_file):
    one = UVBeamBeams.from_file(beam_file, n_ant=1)
    # measured relative errors: at most 1.8e-5 (Omega_p) and 9.3e-5 (Omega_pp) over 140-160 MHz
    np.testing.assert_allclose(one.omega(FREQS, 2), poly_omega_p(FREQS), rtol=5e-5)
    np.testing.assert_allclose(one.omega(FREQS, 4), poly_omega_pp(FREQS), rtol=2e-4)
    assert nominal_omega_pp("uvbeam", 150e6, uv_beam=one) == pytest.approx(float(poly_omega_pp([150e6])[0]), rel=2e-4)
    with pytest.raises(ValueError, match="needs uv_beam"):
        nominal_omega_pp("uvbeam", 150e6)


def test_uv_beams_only_with_beam_uvbeam(beam_file):
    lmn, flux = _sky()
    ants = draw_scenario_antennas(HEX3.n_ant, sigmas=parse_errors("none"), beam="airy", seed=1)[0]
    kw = dict(freqs=FREQS, lmn=lmn, flux=flux, antennas=ants, gains=draw_gains(FREQS, HEX3.n_ant, seed=1))
    uv = UVBeamBeams.from_file(beam_file, n_ant=HEX3.n_ant)
    with pytest.raises(ValueError, match="apply to beam 'uvbeam' only"):
        simulate_scenario(HEX3, beam="airy", uv_beams=uv, **kw)
    with pytest.raises(ValueError, match="needs uv_beams"):
        simulate_scenario(HEX3, beam="uvbeam", **kw)
    with pytest.raises(ValueError, match="needs uv_beam"):
        simulate_redundant(HEX3.group_vector, FREQS, lmn, flux, beam="uvbeam")


# ------------------------------------------------------------------ the config


def _config(**overlay):
    import yaml
    from conftest import ROOT

    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    return deep_merge(base, overlay)


def _sweep(beam="uvbeam", errors="fiducial"):
    return [{"arrays": ["hera"], "beams": [beam], "errors": [errors], "cuts": ["cut3"]}]


def test_config_checks_the_beam_file(beam_file, tmp_path):
    check_config(_config())  # the paper's config: no uvbeam, no file needed
    check_config(_config(beam={"uvbeam_file": str(beam_file)}, sweeps=_sweep()))
    with pytest.raises(ConfigError, match=r"beam.uvbeam_file is not set, but a scenario asks for beam 'uvbeam'"):
        check_config(_config(sweeps=_sweep()))
    missing = tmp_path / "nope.fits"
    with pytest.raises(ConfigError, match=rf"beam.uvbeam_file '{missing}': no such file"):
        check_config(_config(beam={"uvbeam_file": str(missing)}))
    corrupt = tmp_path / "corrupt.fits"
    corrupt.write_bytes(beam_file.read_bytes()[:5000])  # a truncated copy
    with pytest.raises(ConfigError, match=rf"beam.uvbeam_file '{corrupt}': .* is not a beam file pyuvdata's UVBeam"):
        check_config(_config(beam={"uvbeam_file": str(corrupt)}))
    text = tmp_path / "text.fits"
    text.write_text("not a beam\n")
    with pytest.raises(ConfigError, match="is not a beam file"):
        check_config(_config(beam={"uvbeam_file": str(text)}))
    narrow = write_poly_uvbeam(tmp_path / "narrow.fits", np.array([145e6, 150e6, 155e6]), "power")
    with pytest.raises(ConfigError, match=r"covers 145.000-155.000 MHz, not the simulated 140.000-160.000 MHz"):
        check_config(_config(beam={"uvbeam_file": str(narrow)}))
    for errors, named in (("beamsize-low", "beamsize"), ("mainlobe-fiducial", "mainlobe"), ("polyoutlier", "mainlobe")):
        cfg = _config(beam={"uvbeam_file": str(beam_file)}, sweeps=_sweep(errors=errors))
        with pytest.raises(ConfigError, match=rf"sweeps: errors '{errors}' asks for {named}.*beam 'uvbeam'"):
            check_config(cfg)


def test_the_schema_takes_the_beam_file_and_the_default_run_has_no_uvbeam(paper_config):
    import jsonschema
    import yaml
    from conftest import ROOT

    from nonred.config import paper_scenarios

    schema = yaml.safe_load((ROOT / "config" / "schema.yaml").read_text())
    cfg = _config(beam={"uvbeam_file": "beam.fits"}, sweeps=_sweep())
    jsonschema.validate(cfg, schema)
    assert "uvbeam_file" not in paper_config["beam"]
    assert {sc.beam for sc in paper_scenarios(paper_config)} == {"airy", "gaussian", "poly"}

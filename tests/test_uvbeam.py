"""Tests of nonred.instrument.uvbeam: a beam FITS file built from the poly beam, read back and interpolated."""

import numpy as np
import pytest

pyuvdata = pytest.importorskip("pyuvdata")

from nonred.instrument.polybeam import PolyBeams, direction_angles, poly_voltage  # noqa: E402
from nonred.instrument.uvbeam import UVBeamBeams  # noqa: E402

FREQ_GRID = np.arange(100e6, 200.1e6, 5e6)
ZA = np.radians(np.arange(0.0, 90.01, 0.5))
AZ = np.radians(np.arange(0.0, 360.0, 2.0))


def write_poly_beam(path, beam_type):
    amp = poly_voltage(ZA, FREQ_GRID, exact=True)[:, :, None] * np.ones(AZ.size)  # (freq, za, az)
    kw = dict(
        telescope_name="test",
        data_normalization="peak",
        freq_array=FREQ_GRID,
        pixel_coordinate_system="az_za",
        axis1_array=AZ,
        axis2_array=ZA,
    )
    if beam_type == "power":
        beam = pyuvdata.UVBeam.new(polarization_array=["xx"], **kw)
        beam.data_array[0, 0] = amp**2
    else:
        beam = pyuvdata.UVBeam.new(feed_array=["x", "y"], **kw)
        beam.data_array[:] = 0
        beam.data_array[1, 0] = amp  # the za-hat component of the x feed
        beam.data_array[0, 1] = amp
    beam.write_beamfits(str(path), clobber=True)
    return path


def sky(n=2000, seed=3):
    rng = np.random.default_rng(seed)
    za = np.arccos(rng.uniform(0.02, 1.0, n))
    az = rng.uniform(0, 2 * np.pi, n)
    return np.sin(za) * np.cos(az), np.sin(za) * np.sin(az)


@pytest.mark.parametrize("beam_type", ["power", "efield"])
def test_poly_beam_round_trip(tmp_path, beam_type):
    beams = UVBeamBeams.from_file(write_poly_beam(tmp_path / f"{beam_type}.fits", beam_type), n_ant=2)
    l, m = sky()
    za, _ = direction_angles(l, m)
    on_grid = FREQ_GRID[[0, 7, 20]]
    ref = np.abs(poly_voltage(za, on_grid, exact=True))
    v = beams.voltage(l, m, on_grid)
    assert v.shape == (3, 2, l.size)
    # cubic splines on a 0.5 deg grid: error 7.4e-4 measured, at the kinks of |A| at its nulls
    assert np.max(np.abs(v - ref[:, None])) < 1e-3
    # between channels the linear frequency interpolation dominates (5 MHz channels)
    off = np.array([102.5e6, 151.0e6])
    err = np.abs(beams.voltage(l, m, off) - np.abs(poly_voltage(za, off, exact=True))[:, None])
    assert np.max(err) < 0.02
    np.testing.assert_allclose(beams.voltage([0.0], [0.0], on_grid), 1.0, atol=1e-9)


def test_stretch_and_rotation_follow_polybeam(tmp_path):
    path = write_poly_beam(tmp_path / "p.fits", "power")
    xs, ys, rot = np.array([1.0, 1.1, 0.95]), np.array([1.0, 0.9, 1.05]), np.array([30.0, 45.0, 200.0])
    beams = UVBeamBeams.from_file(path, n_ant=3, xstretch=xs, ystretch=ys, rotation_deg=rot)
    poly = PolyBeams(np.ones(3), xs, ys, rot, np.zeros((3, 8)))
    l, m = sky()
    f = FREQ_GRID[[4, 12]]
    assert np.max(np.abs(beams.voltage(l, m, f) - np.abs(poly.voltage(l, m, f)))) < 1e-3


def test_bad_inputs(tmp_path):
    beams = UVBeamBeams.from_file(write_poly_beam(tmp_path / "p.fits", "power"), n_ant=1)
    with pytest.raises(ValueError, match="MHz"):
        beams.voltage([0.0], [0.0], [250e6])
    with pytest.raises(ValueError, match="shape"):
        UVBeamBeams(FREQ_GRID, ZA, AZ, np.zeros((2, 2, 2)), np.ones(1), np.ones(1), np.zeros(1))
    with pytest.raises(ValueError, match="stretches"):
        UVBeamBeams.from_file(tmp_path / "p.fits", n_ant=1, xstretch=np.zeros(1))

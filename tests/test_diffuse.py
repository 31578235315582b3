"""Tests of nonred.sky.diffuse: the synchrotron model, the HEALPix reader and pixels as sources."""

import numpy as np
import pytest
import scipy.special
from astropy import units as u

from nonred.instrument.beams import C_LIGHT, AnalyticBeams, power_beam
from nonred.simulate.visibilities import simulate_visibilities
from nonred.sky.diffuse import (
    combine_sources,
    diffuse_dataset,
    field_pixels,
    gaussian_field,
    pixel_radec,
    pixel_solid_angle,
    power_law_cl,
    rayleigh_jeans_factor,
    read_healpix_fits,
    synchrotron_map,
    temperature_to_flux,
)
from nonred.sky.geometry import source_lmn

hp = pytest.importorskip("healpy")

FREQS = np.array([140e6, 150e6, 160e6])


def test_pixel_solid_angle_and_rayleigh_jeans_to_1e_12():
    for nside in (1, 16, 64):
        assert pixel_solid_angle(nside) == pytest.approx(hp.nside2pixarea(nside), rel=1e-12, abs=0)
        assert pixel_solid_angle(nside) * 12 * nside**2 == pytest.approx(4 * np.pi, rel=1e-12, abs=0)
    expect = [(1 * u.K).to_value(u.Jy / u.sr, u.brightness_temperature(f * u.Hz)) for f in FREQS]
    np.testing.assert_allclose(rayleigh_jeans_factor(FREQS), expect, rtol=1e-12, atol=0)
    # 2 k_B nu^2 / c^2 at 150 MHz: 1 K is 6.9e3 Jy/sr (1.380649e-23 * 2 * 2.25e16 / c^2 * 1e26)
    by_hand = 2 * 1.380649e-23 * 150e6**2 / 299792458.0**2 * 1e26
    assert rayleigh_jeans_factor([150e6])[0] == pytest.approx(by_hand, rel=1e-12)
    t = np.full((3, 12 * 4**2), 10.0)
    np.testing.assert_allclose(
        temperature_to_flux(t, FREQS, 4)[:, 0], 10.0 * np.asarray(expect) * hp.nside2pixarea(4), rtol=1e-12
    )


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="power of two"):
        pixel_solid_angle(3)
    with pytest.raises(ValueError, match="positive"):
        rayleigh_jeans_factor([-1.0])
    with pytest.raises(ValueError, match="unknown synchrotron"):
        synchrotron_map(4, FREQS, rng=np.random.default_rng(0), t_mean=1.0)
    with pytest.raises(ValueError, match="Generator"):
        gaussian_field(np.ones(5), 4, rng=0)
    with pytest.raises(ValueError, match="non-negative"):
        diffuse_dataset(-np.ones((3, 192)), FREQS, nside=4, frame="icrs", model="x")


def test_gaussian_field_gives_back_its_cl_within_cosmic_variance():
    nside, lmax = 64, 128
    cl = power_law_cl(lmax, amplitude=1.0e-3, slope=2.4, ell_ref=100.0)
    m = gaussian_field(cl, nside, rng=np.random.default_rng(3))
    got = hp.anafast(m, lmax=lmax)
    # bins of ~16 multipoles: sigma of the bin mean of C_l^hat / C_l is sqrt(2 / sum(2l + 1))
    edges = np.arange(2, lmax + 2, 16)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        ell = np.arange(lo, hi)
        ratio = np.sum((2 * ell + 1) * got[ell] / cl[ell]) / np.sum(2 * ell + 1)
        sigma = np.sqrt(2.0 / np.sum(2 * ell + 1))
        assert abs(ratio - 1.0) < 4.0 * sigma, (lo, hi, ratio, sigma)


def test_synchrotron_map_mean_spectrum_and_seed():
    t, par = synchrotron_map(32, FREQS, rng=np.random.default_rng(1))
    assert t.shape == (3, 12 * 32**2) and par["n_clipped"] == 0
    # no monopole is drawn: the pixel mean at 150 MHz is T_mean up to HEALPix's
    # inexact quadrature of the l >= 2 field (~1e-4 K here)
    assert t[1].mean() == pytest.approx(237.0, abs=0.01)
    beta = np.log(t[2] / t[0]) / np.log(160 / 140)
    assert beta.mean() == pytest.approx(-2.5, abs=0.01)
    assert 0.03 < beta.std() < 0.2
    t2, _ = synchrotron_map(32, FREQS, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(t, t2)


@pytest.mark.parametrize("nest", [False, True])
@pytest.mark.parametrize(("coord", "frame"), [("G", "galactic"), ("C", "icrs")])
@pytest.mark.parametrize("unit", ["K", "Jy/sr"])
def test_fits_reader_round_trips(tmp_path, nest, coord, frame, unit):
    nside = 8
    rng = np.random.default_rng(5)
    t = rng.uniform(50.0, 500.0, (2, 12 * nside**2))
    freqs = FREQS[:2]
    data = t if unit == "K" else t * rayleigh_jeans_factor(freqs)[:, None]
    if nest:
        data = np.array([hp.reorder(d, r2n=True) for d in data])
    path = tmp_path / "map.fits"
    hp.write_map(str(path), data, nest=nest, coord=coord, column_units=unit, dtype=np.float64)
    got, got_frame, got_nside = read_healpix_fits(path, freqs=freqs)
    assert got_frame == frame and got_nside == nside
    np.testing.assert_allclose(got, t, rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match="frequencies"):
        read_healpix_fits(path, freqs=FREQS)


def test_pixel_radec_galactic_centre_and_pole():
    ra, dec = pixel_radec(1, frame="galactic")
    assert ra.shape == (12,)
    # nside 1 pixel 4 is centred on (l, b) = (0, 0): the Galactic centre, RA 266.40, Dec -28.94 (ICRS)
    assert ra[4] == pytest.approx(266.405, abs=0.01) and dec[4] == pytest.approx(-28.936, abs=0.01)


def test_single_bright_pixel_is_a_point_source_at_its_centre():
    from astropy.coordinates import SkyCoord

    nside = 16
    gal = SkyCoord(ra=160.0 * u.deg, dec=-20.0 * u.deg).galactic  # ~13 deg from the zenith at RA 150 deg
    pix = int(hp.ang2pix(nside, gal.l.deg, gal.b.deg, lonlat=True))
    t = np.zeros((FREQS.size, 12 * nside**2))
    t[:, pix] = 1.0e5
    ds = diffuse_dataset(t, FREQS, nside=nside, frame="galactic", model="one pixel")
    ra, dec = pixel_radec(nside, frame="galactic")
    lmn_p = source_lmn(ra[pix : pix + 1], dec[pix : pix + 1])
    assert lmn_p[0, 2] > 0.3  # the pixel is up
    lmn, flux, index = field_pixels(ds, freqs=FREQS)
    assert pix in index
    antpos = np.array([[0.0, 0.0, 0.0], [14.6, 0.0, 0.0], [7.3, 12.6, 0.0], [-30.0, 5.0, 0.1]])
    beams = AnalyticBeams("airy", a_x=np.full(4, 6.0), a_y=np.full(4, 6.1), l_pc=0.01, m_pc=0.0)
    a1, a2 = np.triu_indices(4, 1)
    v = simulate_visibilities(antpos, FREQS, lmn, flux, beams=beams, ant1=a1, ant2=a2)
    s = 1.0e5 * rayleigh_jeans_factor(FREQS) * pixel_solid_angle(nside)
    ref = simulate_visibilities(antpos, FREQS, lmn_p, s[:, None], beams=beams, ant1=a1, ant2=a2)
    np.testing.assert_allclose(v, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize(
    ("kind", "length", "tol"), [("gaussian", 14.6, 2e-5), ("gaussian", 0.0, 1e-5), ("airy", 14.6, 2e-5)]
)
def test_uniform_sky_matches_the_beam_weighted_monopole(kind, length, tol):
    """V(b) = I int B(theta) J0(k b sin theta) dOmega over the upper hemisphere, by Gauss-Legendre.

    Pixelisation error at nside 64 (measured; it falls as nside^-2): relative
    3e-6 (zero spacing), 5e-6 (Gaussian, 14.6 m); for the Airy beam the
    14.6 m visibility nearly cancels (7e-4 of the zero spacing), so its error
    (4e-6 of the zero-spacing visibility) is stated relative to that.
    """
    nside, temp = 64, 100.0
    freqs = np.array([150e6])
    x, w = scipy.special.roots_legendre(4000)
    theta, w = (x + 1) * np.pi / 4, w * np.pi / 4
    beam = power_beam(kind, np.sin(theta), 0.0, freqs[0], a_x=6.0, a_y=6.0)
    k = 2 * np.pi * freqs[0] / C_LIGHT
    intensity = rayleigh_jeans_factor(freqs)[0] * temp

    def monopole(b):
        return intensity * np.sum(w * 2 * np.pi * np.sin(theta) * beam * scipy.special.j0(k * b * np.sin(theta)))

    ds = diffuse_dataset(np.full((1, 12 * nside**2), temp), freqs, nside=nside, frame="icrs", model="uniform")
    lmn, flux, _ = field_pixels(ds, freqs=freqs)
    beams = AnalyticBeams(kind, a_x=np.full(2, 6.0), a_y=np.full(2, 6.0))
    antpos = np.array([[0.0, 0.0, 0.0], [length, 0.0, 0.0]])
    v = simulate_visibilities(antpos, freqs, lmn, flux, beams=beams, ant1=np.array([0]), ant2=np.array([1]))[0, 0]
    assert abs(v - monopole(length)) < tol * monopole(0.0)


def test_combine_sources_orders_points_then_pixels():
    p_lmn, x_lmn = np.array([[0.0, 0.0, 1.0]]), np.array([[0.6, 0.0, 0.8], [0.0, 0.6, 0.8]])
    lmn, flux, kind = combine_sources(p_lmn, np.ones((2, 1)), x_lmn, 2 * np.ones((2, 2)))
    np.testing.assert_array_equal(kind, [0, 1, 1])
    np.testing.assert_array_equal(lmn, np.vstack([p_lmn, x_lmn]))
    np.testing.assert_array_equal(flux, [[1, 2, 2], [1, 2, 2]])
    with pytest.raises(ValueError, match="same n_freq"):
        combine_sources(p_lmn, np.ones((3, 1)), x_lmn, np.ones((2, 2)))


def test_dataset_contract():
    t, par = synchrotron_map(8, FREQS, rng=np.random.default_rng(2))
    ds = diffuse_dataset(t, FREQS, nside=8, frame="galactic", model="synchrotron", params=par)
    for var in ("ra_deg", "dec_deg", "temperature_k", "flux_jy"):
        assert var in ds and "units" in ds[var].attrs
    assert ds["temperature_k"].dims == ("freq", "pixel") and ds.attrs["nside"] == 8
    assert ds.attrs["param_t_mean_k"] == 237.0
    with pytest.raises(ValueError, match="freq differs"):
        field_pixels(ds, freqs=FREQS[:2])

"""Export to pyuvdata (uvh5, calfits): conventions, round trips, redundancy, hera_cal's model."""

from __future__ import annotations

import erfa
import numpy as np
import pytest
import xarray as xr
from astropy.coordinates import AltAz, get_sun
from astropy.time import Time
from pyuvdata import UVCal, UVData
from pyuvdata.telescopes import KNOWN_TELESCOPES
from pyuvdata.utils.phasing import transform_app_to_icrs

from nonred.calibrate.redcal.calibration import calibrate
from nonred.calibrate.weighting import Weighting
from nonred.instrument.layout import build_layout, cutoff_group_mask, minimum_cutoff
from nonred.report import export as ex
from nonred.simulate.visibilities import simulate_visibilities

FIELD = {"ra0_deg": 150.0, "lat_deg": -30.722}
SEP = 14.6


@pytest.fixture(scope="module")
def context() -> ex.ExportContext:
    return ex.export_context(**FIELD)


@pytest.fixture(scope="module")
def hex3_split_layout():
    return build_layout(3, SEP, split=True)


def _vis_dataset(layout, vis_obs: np.ndarray, freqs: np.ndarray) -> xr.Dataset:
    return xr.Dataset(
        {
            "vis_obs": (("freq", "bl"), vis_obs, {"units": "Jy"}),
            "ant1": ("bl", layout.ant1, {"units": "1"}),
            "ant2": ("bl", layout.ant2, {"units": "1"}),
        },
        coords={"freq": ("freq", freqs, {"units": "Hz"})},
    )


def _random_gains(rng: np.random.Generator, freqs: np.ndarray, n_ant: int) -> np.ndarray:
    gamma = rng.normal(0.0, 0.2, n_ant)
    tau = rng.normal(0.0, 0.5e-9, n_ant)
    return np.exp(gamma[None, :] + 2j * np.pi * tau[None, :] * freqs[:, None])


# ---------------------------------------------------------------- site and time


def test_site_is_hera_longitude_and_altitude_at_field_latitude(context):
    hera = KNOWN_TELESCOPES["HERA"]["location"]
    loc = context.location
    assert loc.lat.deg == pytest.approx(FIELD["lat_deg"], abs=1e-12)
    assert loc.lon.deg == pytest.approx(hera.lon.deg, abs=1e-12)
    assert loc.height.to_value("m") == pytest.approx(hera.height.to_value("m"), abs=1e-6)


def test_time_has_field_lst_at_night(context):
    # LST (pyuvdata's, apparent) equals the field's RA to 1e-8 rad (2 milliarcsec).
    assert context.lst == pytest.approx(np.deg2rad(FIELD["ra0_deg"]), abs=1e-8)
    t = Time(context.jd, format="jd", scale="utc")
    assert t.isot.startswith(("2019-02-20", "2019-02-21"))
    sun = get_sun(t).transform_to(AltAz(obstime=t, location=context.location))
    assert sun.alt.deg < -18.0  # astronomical night: hera_cal's solar-horizon flagging keeps it


def test_time_at_lst_other_ra(context):
    jd = ex.time_at_lst(30.0, context.location)
    uvd_lst = ex._lst(jd, context.location)
    assert uvd_lst == pytest.approx(np.deg2rad(30.0), abs=1e-8)
    assert 0.0 < jd - Time("2019-02-20T12:00:00", scale="utc").jd < 1.0


# ---------------------------------------------------------------- conventions


def test_pipeline_sign_matches_pyuvdata_phasing(context, hex3_split_layout):
    """One point source: phasing the export to the source with pyuvdata makes every visibility real.

    The pipeline's V_ij = B S exp(-2 pi i nu b_ij . s / c) exported as conj(V)
    on uvw = b_ij is pyuvdata's B S exp(+2 pi i uvw . s / lambda); pyuvdata's
    phasing multiplies by exp(-2 pi i (w_new - w_old) / lambda), which then
    leaves B S. Without the conjugation the phases would be twice the fringe.
    """
    layout = hex3_split_layout
    freqs = np.linspace(140e6, 160e6, 8)
    alt, az = np.deg2rad(80.0), np.deg2rad(60.0)  # 10 deg from zenith, east of north
    lmn = np.array([[np.cos(alt) * np.sin(az), np.cos(alt) * np.cos(az), np.sin(alt)]])
    n = layout.n_ant
    vis = simulate_visibilities(
        layout.antpos,
        freqs,
        lmn,
        np.full((freqs.size, 1), 10.0),
        beam="airy",
        aperture_x=np.full(n, 6.0),
        aperture_y=np.full(n, 6.0),
        pointing_l=np.zeros(n),
        pointing_m=np.zeros(n),
        ant1=layout.ant1,
        ant2=layout.ant2,
    )
    fringe_phase = np.angle(vis)
    assert np.max(np.abs(fringe_phase)) > 1.0  # the test has teeth: the raw phases are large
    uvd = ex.vis_to_uvdata(_vis_dataset(layout, vis, freqs), layout.antpos, context)
    # The source's apparent (RA, Dec) at the export's LST, turned into ICRS for pyuvdata's phase().
    # (Not cat_type="driftscan": pyuvdata 3.2.4 turns its hour angle into RA with the wrong sign.)
    ha, dec = erfa.ae2hd(az, alt, context.location.lat.rad)
    ra_icrs, dec_icrs = transform_app_to_icrs(
        time_array=np.array([context.jd]),
        app_ra=np.array([(context.lst - ha) % (2 * np.pi)]),
        app_dec=np.array([dec]),
        telescope_loc=context.location,
    )
    uvd.phase(ra=float(ra_icrs[0]), dec=float(dec_icrs[0]), phase_frame="icrs", cat_type="sidereal", cat_name="src")
    np.testing.assert_allclose(uvd.uvw_array[:, 2], layout.bl_vector @ lmn[0], atol=1e-6)  # w = b . s
    data = uvd.data_array[:, :, 0]
    assert np.all(data.real > 0)
    # w agrees with b . s to 1e-6 m, i.e. 3e-6 wavelengths: the phases vanish to 1e-4 rad.
    np.testing.assert_allclose(np.angle(data), 0.0, atol=1e-4)
    np.testing.assert_allclose(np.abs(data), np.abs(vis).T, rtol=1e-12)


def test_uvw_is_pipeline_baseline_and_agrees_with_pyuvdata(context, hex3_split_layout):
    layout = hex3_split_layout
    freqs = np.array([150e6])
    uvd = ex.vis_to_uvdata(_vis_dataset(layout, np.ones((1, layout.n_bl), complex), freqs), layout.antpos, context)
    np.testing.assert_array_equal(uvd.uvw_array, layout.bl_vector)
    np.testing.assert_array_equal(uvd.ant_1_array, layout.ant1)
    np.testing.assert_array_equal(uvd.ant_2_array, layout.ant2)
    own = uvd.copy()
    own.set_uvws_from_antenna_positions()  # pyuvdata: uvw = x(ant2) - x(ant1), here ENU
    np.testing.assert_allclose(own.uvw_array, layout.bl_vector, atol=1e-8)
    assert uvd.get_pols() == ["ee"]
    assert uvd.vis_units == "uncalib"
    assert uvd.phase_center_catalog[uvd.phase_center_id_array[0]]["cat_type"] == "unprojected"


# ---------------------------------------------------------------- round trips


def test_uvh5_round_trip_exact(tmp_path, context, hex3_split_layout):
    layout = hex3_split_layout
    rng = np.random.default_rng([2019, 12])
    freqs = np.linspace(140e6, 160e6, 100)
    vis_obs = rng.normal(size=(freqs.size, layout.n_bl)) + 1j * rng.normal(size=(freqs.size, layout.n_bl))
    path = tmp_path / "x.uvh5"
    ex.write_uvh5(ex.vis_to_uvdata(_vis_dataset(layout, vis_obs, freqs), layout.antpos, context, history="h"), path)
    back = ex.read_uvh5(path)
    np.testing.assert_array_equal(back["vis_obs"], vis_obs)
    np.testing.assert_array_equal(back["ant1"], layout.ant1)
    np.testing.assert_array_equal(back["ant2"], layout.ant2)
    np.testing.assert_array_equal(back["bl_vector"], layout.bl_vector)
    np.testing.assert_array_equal(back["freq"], freqs)
    # ENU -> ECEF -> ENU costs round-off only (nm): far below the 1.5e-5 m grouping tolerance.
    np.testing.assert_allclose(back["antpos"], layout.antpos, rtol=0, atol=1e-8)
    assert back["jd"] == context.jd
    # What is stored is the documented conversion: pyuvdata's data = conj(ours).
    raw = UVData.from_file(str(path))
    i, j = int(layout.ant1[5]), int(layout.ant2[5])
    np.testing.assert_array_equal(raw.get_data(i, j, "ee")[0], np.conj(vis_obs[:, 5]))
    # ... and pyuvdata's own conjugate access gives ours back.
    np.testing.assert_array_equal(raw.get_data(j, i, "ee")[0], vis_obs[:, 5])


def test_calfits_round_trip_exact(tmp_path, context, hex3_split_layout):
    layout = hex3_split_layout
    rng = np.random.default_rng([2019, 13])
    freqs = np.linspace(140e6, 160e6, 100)
    gain = _random_gains(rng, freqs, layout.n_ant)
    chisq = rng.uniform(0.1, 1.0, freqs.size)
    path = tmp_path / "g.calfits"
    ex.write_calfits(ex.gain_to_uvcal(gain, freqs, layout.antpos, context, chisq=chisq), path)
    back = ex.read_calfits(path)
    np.testing.assert_array_equal(back["gain"], gain)
    np.testing.assert_array_equal(back["chisq"], chisq)
    np.testing.assert_array_equal(back["ant"], np.arange(layout.n_ant))
    raw = UVCal.from_file(str(path))
    assert raw.gain_convention == "divide" and raw.cal_type == "gain"
    assert raw.telescope.get_x_orientation_from_feeds() == "east"
    np.testing.assert_array_equal(raw.gain_array[3, :, 0, 0], np.conj(gain[:, 3]))


def test_failed_write_leaves_nothing(tmp_path, context, hex3_split_layout):
    uvd = ex.vis_to_uvdata(
        _vis_dataset(hex3_split_layout, np.ones((2, hex3_split_layout.n_bl), complex), np.array([150e6, 151e6])),
        hex3_split_layout.antpos,
        context,
    )
    uvd.data_array = uvd.data_array[:, :1]  # inconsistent with Nfreqs: pyuvdata refuses to write
    with pytest.raises(Exception):
        ex.write_uvh5(uvd, tmp_path / "bad.uvh5")
    assert list(tmp_path.iterdir()) == []


def test_exported_positions_give_the_1501_groups(tmp_path, context):
    """The HERA core written to uvh5 and read back gives the same 51,040 baselines in 1,501 groups."""
    layout = build_layout(11, SEP, split=True)
    assert (layout.n_bl, layout.n_group) == (51040, 1501)
    freqs = np.array([150e6])
    uvd = ex.vis_to_uvdata(_vis_dataset(layout, np.zeros((1, layout.n_bl), complex), freqs), layout.antpos, context)
    path = tmp_path / "core.uvh5"
    ex.write_uvh5(uvd, path)
    back = ex.read_uvh5(path)
    again = build_layout(0, SEP, antpos=back["antpos"])
    assert again.n_group == 1501
    # The same partition of the baselines (group labels may be permuted among
    # groups of equal length whose angles tie to 1e-9 rad).
    pairs = np.unique(np.stack([again.bl_group, layout.bl_group]), axis=1)
    assert pairs.shape[1] == 1501
    np.testing.assert_array_equal(again.bl_sign, layout.bl_sign)
    np.testing.assert_allclose(again.group_vector[pairs[0]], layout.group_vector[pairs[1]], atol=1e-8)
    # pyuvdata's own redundancy finder on the exported file agrees (b and -b together).
    raw = UVData.from_file(str(path))
    groups, _, _, _ = raw.get_redundancies(tol=0.01, include_conjugates=True)
    assert len(groups) == 1501
    assert sorted(len(g) for g in groups) == sorted(layout.group_count.tolist())


# ---------------------------------------------------------------- hera_cal's model


def test_export_satisfies_hera_cal_model(tmp_path, context):
    """hera_cal's d_ij = G_i conj(G_j) M on the exported files.

    Divided by the exported true gains (gain_convention "divide"), the
    exported data are conj of the pipeline's true visibilities; lincal on the
    exported data, keyed (ant_1, ant_2) as hera_cal keys them and started from
    the exported true gains, lands on the exported solution.
    """
    layout = build_layout(4, SEP, split=True)  # the CI core (hex 3 split is not calibratable)
    rng = np.random.default_rng([2019, 14])
    freqs = np.linspace(140e6, 160e6, 12)
    n_ant = layout.n_ant
    gains = _random_gains(rng, freqs, n_ant)
    vis_red = rng.normal(size=(freqs.size, layout.n_group)) + 1j * rng.normal(size=(freqs.size, layout.n_group))
    vis_true = np.where(layout.bl_sign > 0, vis_red[:, layout.bl_group], np.conj(vis_red[:, layout.bl_group]))
    vis_true = vis_true * (1 + 0.02 * (rng.normal(size=vis_true.shape) + 1j * rng.normal(size=vis_true.shape)))
    vis_obs = gains[:, layout.ant1] * np.conj(gains[:, layout.ant2]) * vis_true
    cutoff = minimum_cutoff(layout)
    weighting = Weighting.binary(cutoff)
    sol = calibrate(vis_obs, layout, weighting=weighting, gain0=gains, vis0=vis_red, gain_ref=gains, freqs=freqs)

    ex.write_uvh5(ex.vis_to_uvdata(_vis_dataset(layout, vis_obs, freqs), layout.antpos, context), tmp_path / "d.uvh5")
    ex.write_calfits(ex.gain_to_uvcal(gains, freqs, layout.antpos, context), tmp_path / "t.calfits")
    ex.write_calfits(ex.gain_to_uvcal(sol["gain"].values, freqs, layout.antpos, context), tmp_path / "s.calfits")
    d = UVData.from_file(str(tmp_path / "d.uvh5"))
    g_true = UVCal.from_file(str(tmp_path / "t.calfits")).gain_array[:, :, 0, 0].T  # (freq, ant), hera_cal's G
    g_sol = UVCal.from_file(str(tmp_path / "s.calfits")).gain_array[:, :, 0, 0].T
    data = d.data_array[:, :, 0].T  # (freq, bl), keys (ant_1, ant_2)
    a1, a2 = d.ant_1_array, d.ant_2_array

    calibrated = data / (g_true[:, a1] * np.conj(g_true[:, a2]))
    np.testing.assert_allclose(calibrated, np.conj(vis_true), rtol=1e-12)

    # hera_cal's equation, literally: data[i, j] = G_i conj(G_j) M_ij, solved by lincal from the exported G_true.
    again = calibrate(
        data, layout, weighting=weighting, gain0=g_true, vis0=np.conj(vis_red), gain_ref=g_true, freqs=freqs
    )
    np.testing.assert_allclose(again["gain"].values, g_sol, rtol=1e-8)
    # Had the gains not been conjugated, the true gains would not calibrate the exported data.
    wrong = data / (np.conj(g_true[:, a1]) * g_true[:, a2])
    assert np.max(np.abs(wrong / np.conj(vis_true) - 1)) > 0.1
    assert cutoff_group_mask(layout, cutoff).sum() < layout.n_group  # the cut really drops groups

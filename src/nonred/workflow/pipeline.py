"""The simulation, calibration and power-spectrum steps of one scenario, as the rules run them.

The ``simulate``, ``calibrate`` and ``pspec`` rules and the study's
one-job-per-scenario rule (``study_rows``: a single snapshot or a time track,
the snapshot a track of one) call these functions, so that a scenario computed
in the study (a track's snapshot included) is computed exactly as in the paper's run.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from nonred.analyse.delay_filter import dayenu_filter
from nonred.analyse.metrics import window_metrics
from nonred.analyse.pspec import cylindrical_power, noise_power
from nonred.calibrate.redcal import calibrate, calibrated_visibilities
from nonred.calibrate.smoothing import smoothed_calibration
from nonred.calibrate.weighting import Weighting
from nonred.instrument.antennas import add_gain_structure, draw_gains, draw_scenario_antennas
from nonred.instrument.beams import omega_pp
from nonred.instrument.gains import apply_gains
from nonred.instrument.layout import Layout
from nonred.instrument.noise import noise_std
from nonred.instrument.polybeam import poly_omega_pp
from nonred.instrument.uvbeam import UVBeamBeams
from nonred.io import read_dataset
from nonred.names import parse_field, weighting_kind
from nonred.settings import (
    Band,
    BeamModel,
    Calibration,
    DelayFilter,
    GainModel,
    GainStructure,
    NoiseLevel,
    PolyOutlier,
    PowerSpectrum,
    Smoother,
    WindowMetrics,
)
from nonred.simulate.visibilities import simulate_scenario
from nonred.sky import field_sources, sky_label
from nonred.sky.diffuse import with_diffuse
from nonred.study.tracks import smooth_track_gains

__all__ = [
    "Instrument",
    "draw_instrument",
    "simulate_snapshot",
    "calibrate_vis",
    "smooth_cal",
    "nominal_omega_pp",
    "pspec_of",
    "read_vis_for",
    "study_rows",
    "noise_free_observed",
    "mean_inverse_gain_power",
]

#: study_rows keeps a track's noise-free observations between its two passes up to this many bytes (a full-core
#: snapshot of 100 channels is 82 MB: 13 snapshots), rather than simulating each snapshot twice.
TRACK_CACHE_BYTES = 1 << 30

#: The variables of a vis file each step reads (the others, e.g. ``vis_true``
#: for a noise-free calibration, are not needed).
STEP_VARIABLES = {
    "calibrate": ("vis_obs", "gain_true", "vis_redundant", "gain_structure"),
    "pspec": ("vis_obs",),
    "pspec_noise": ("vis_true", "gain_true"),
}


@dataclass(frozen=True)
class Instrument:
    """What a scenario's seed fixes whatever the sky: antennas (and poly beams) and gains.

    ``gains`` are the true gains (with their structure), ``smooth`` the smooth
    part, ``structure`` the gain structure (None: smooth gains);
    ``uv_beams`` the beam file's pattern per antenna (beam ``uvbeam`` only).
    """

    antennas: Any
    poly_beams: Any
    gains: np.ndarray
    smooth: np.ndarray
    structure: GainStructure | None
    uv_beams: Any = None


def draw_instrument(
    layout: Layout,
    freqs: np.ndarray,
    *,
    beam: str,
    sigmas: Mapping[str, Any],
    seed: int,
    beam_model: BeamModel,
    gains: GainModel,
    structure: GainStructure | None = None,
    outlier: PolyOutlier | None = None,
    beam_file: str | Path | None = None,
    log: Any = None,
) -> Instrument:
    """Draw a scenario's antennas and gains from its seed (the ``simulate`` rule's first half).

    Parameters
    ----------
    layout : Layout
    freqs : numpy.ndarray
        Channel frequencies, Hz.
    beam : str
        The beam kind (the ``{beam}`` wildcard).
    sigmas : mapping
        The error sigmas of the scenario's ``{errors}`` for that beam (:meth:`nonred.settings.Settings.sigmas`).
    seed : int
    beam_model : nonred.settings.BeamModel
        Nominal aperture and the reference frequency of beam-size errors.
    gains : nonred.settings.GainModel
        The smooth gains' sigmas.
    structure : nonred.settings.GainStructure, optional
        The spectral structure on the gains (None: smooth gains, the paper's).
    outlier : nonred.settings.PolyOutlier, optional
        The outlier antenna, when ``sigmas`` turn it on.
    beam_file : str or Path, optional
        The beam file of beam ``uvbeam`` (config ``beam.uvbeam_file``; required for it): its pattern,
        each antenna stretched and rotated as the poly beam's draws for the same seed say.
    log : logging.Logger, optional
    """
    outlier = outlier or PolyOutlier()
    antennas, poly_beams = draw_scenario_antennas(
        layout.n_ant,
        sigmas=dict(sigmas),
        beam=beam,
        seed=int(seed),
        nominal_aperture=float(beam_model.aperture),
        ref_freq=float(beam_model.ref_freq),
        outlier_antenna=int(outlier.antenna),
        outlier_stretch=float(outlier.stretch),
    )
    smooth = draw_gains(freqs, layout.n_ant, seed=int(seed), amp_sigma=gains.amp_sigma, delay_sigma=gains.delay_sigma)
    shape = structure or GainStructure("smooth")
    gain = add_gain_structure(
        smooth,
        freqs,
        seed=int(seed),
        ripple_level=float(shape.ripple),
        reflection_delay_s=float(shape.reflection_delay_s),
        reflection_amplitude=float(shape.reflection_amplitude),
    )
    uv_beams = None
    if beam == "uvbeam":
        if beam_file is None:
            raise ValueError("beam 'uvbeam' needs beam_file (config beam.uvbeam_file)")
        uv = UVBeamBeams.from_file(beam_file, n_ant=layout.n_ant)
        uv_beams = uv.with_perturbations(poly_beams.xstretch, poly_beams.ystretch, poly_beams.rotation_deg)
        poly_beams = None
        if log is not None:
            log.info("beam file %s (%s, sha256 %s)", uv.source, uv.beam_type, uv.sha256[:12])
    return Instrument(antennas, poly_beams, gain, smooth, structure, uv_beams)


def simulate_snapshot(
    layout: Layout,
    catalog: xr.Dataset,
    instrument: Instrument,
    *,
    freqs: np.ndarray,
    beam: str,
    field: str,
    beam_model: BeamModel,
    lat_deg: float,
    noise: NoiseLevel | None = None,
    diffuse: xr.Dataset | None = None,
    noise_integration_s: float | None = None,
    rng: np.random.Generator | None = None,
    attrs: Mapping[str, Any] | None = None,
    log: Any = None,
) -> xr.Dataset:
    """Simulate one snapshot of a scenario at ``field`` (the ``simulate`` rule's second half).

    Parameters
    ----------
    layout, catalog, instrument
        The nominal layout, the source catalogue and :func:`draw_instrument`'s draw.
    freqs, beam
        Channel frequencies (Hz) and the beam kind.
    field : str
        ``lst{H}h``: the zenith's LST.
    beam_model : nonred.settings.BeamModel
        Nominal aperture and the baseline beam.
    lat_deg : float
        The array's latitude, deg.
    noise : nonred.settings.NoiseLevel, optional
        The thermal-noise level (None: no noise, the paper's).
    diffuse : xarray.Dataset, optional
        The diffuse sky (``results/sky/diffuse-{name}.nc``), or None.
    noise_integration_s : float, optional
        The noise integration time, s (default: the noise level's; a
        track's snapshot passes :func:`nonred.study.tracks.track_integration_s`).
    rng : numpy.random.Generator, optional
        The noise's generator (:func:`nonred.instrument.noise.noise_rng` of the seed; needed with noise).
    attrs : mapping, optional
        Attributes written before the sky's (the scenario's, :func:`nonred.workflow.jobs.scenario_attrs`).

    Returns
    -------
    xarray.Dataset
        The vis dataset of :func:`nonred.simulate.visibilities.simulate_scenario` with ``gain_structure``, ``attrs``
        and the sky attributes.
    """
    ra0 = parse_field(field)
    lat = float(lat_deg)
    lmn, flux, _ = field_sources(catalog, freqs=freqs, ra0_deg=ra0, lat_deg=lat)
    if log is not None:
        log.info("field %s: %d of %d sources above the horizon", field, lmn.shape[0], catalog.sizes["source"])
    n_points = lmn.shape[0]
    lmn, flux, kind, diffuse_attrs = with_diffuse(lmn, flux, diffuse, freqs=freqs, ra0_deg=ra0, lat_deg=lat)
    if diffuse is not None and log is not None:
        log.info("diffuse %s: %d pixels above the horizon", diffuse_attrs["diffuse"], diffuse_attrs["n_diffuse_pixels"])
    extra: dict[str, Any] = {}
    if instrument.uv_beams is not None:
        extra["uv_beams"] = instrument.uv_beams
    elif instrument.poly_beams is not None:
        extra["poly_beams"] = instrument.poly_beams
    if noise is not None:
        t = float(noise.integration_s if noise_integration_s is None else noise_integration_s)
        std = noise_std(sefd_jy=noise.sefd_jy, channel_width_hz=float(freqs[1] - freqs[0]), integration_s=t)
        if rng is None:
            raise ValueError(
                "a noisy snapshot needs rng (nonred.instrument.noise.noise_rng or "
                "nonred.study.tracks.snapshot_noise_rng)"
            )
        extra.update(noise_std=std, rng=rng, noise_sefd_jy=noise.sefd_jy, noise_integration_s=t)
        if log is not None:
            log.info("thermal noise: %.4g Jy per real component (SEFD %g Jy, %g s)", std, noise.sefd_jy, t)
    ds = simulate_scenario(
        layout,
        freqs=freqs,
        lmn=lmn,
        flux=flux,
        beam=beam,
        antennas=instrument.antennas,
        gains=instrument.gains,
        nominal_aperture=float(beam_model.aperture),
        baseline_beam=beam_model.baseline,
        source_kind=kind,
        **extra,
    )
    if instrument.structure is not None:
        ds["gain_structure"] = (
            ("freq", "ant"),
            instrument.gains / instrument.smooth,
            {"units": "1", "long_name": "spectral structure multiplied into gain_true"},
        )
        ds.attrs.update(gain_structure_tracked=int(bool(instrument.structure.tracked)))
    ds.attrs.update(
        **(attrs or {}),
        sky_origin=str(catalog.attrs.get("origin", "")),
        sky_label=sky_label(catalog, n_above=n_points),
        **{k: v for k, v in diffuse_attrs.items() if k != "diffuse"},
    )
    if diffuse is not None:
        ds.attrs["sky_label"] += (
            f" + diffuse {diffuse_attrs['diffuse_model']} (nside {diffuse_attrs['diffuse_nside']}, "
            f"{diffuse_attrs['n_diffuse_pixels']} pixels above the horizon)"
        )
    return ds


def read_vis_for(path: str | Path, step: str, *, band: Band | None = None) -> xr.Dataset:
    """Read the variables of a vis file that ``step`` (``calibrate`` or ``pspec``) uses.

    With thermal noise (attribute ``noise_std > 0``) the power spectrum also
    needs ``vis_true`` and ``gain_true`` (see :func:`pspec_of`), which are
    then read as well. With ``band`` (the rules pass it), a file whose
    frequency grid is not the band's is refused (:meth:`nonred.settings.Band.check_grid`):
    it was written under another config.
    """
    if step not in ("calibrate", "pspec"):
        raise ValueError(f"unknown step {step!r}: expected 'calibrate' or 'pspec'")
    vis = read_dataset(path, variables=STEP_VARIABLES[step])
    if band is not None:
        band.check_grid(vis["freq"].values, what=f"vis file {Path(path).name}")
    if step == "pspec" and float(vis.attrs.get("noise_std", 0.0)) > 0:
        vis = vis.merge(read_dataset(path, variables=STEP_VARIABLES["pspec_noise"]), combine_attrs="override")
    return vis


def calibrate_vis(
    vis: xr.Dataset,
    layout: Layout,
    cut: str,
    *,
    tol: float,
    max_iter: int,
    vis_file: str | Path = "",
    weights: np.ndarray | None = None,
) -> xr.Dataset:
    """Redundantly calibrate one vis dataset with one weighting (paper Sec. 2.2-3.1).

    Lincal starts from the true gains and the error-free unique visibilities,
    and the degeneracies are fixed to the true gains (as in the paper). The
    weights are the weighting's finished ones
    (:meth:`nonred.calibrate.weighting.Weighting.baseline_weights`, over the noise
    variance when the data are noisy, zero outside a binary cutoff), returned by
    :func:`nonred.calibrate.redcal.calibrate` as ``bl_weight``. If the
    true gains carry a spectral structure that the calibration does not track (``gain_structure`` with
    ``gain_structure_tracked = 0``), only the smooth part is kept in the
    solution, so that the structure stays in the calibrated data.

    Parameters
    ----------
    vis : xarray.Dataset
        A ``results/vis`` dataset.
    layout : Layout
        Its nominal layout.
    cut : str
        The weighting: ``nocut``, ``cut{X}`` or ``gauss{X}``.
    tol, max_iter
        lincal's convergence tolerance and iteration cap.
    vis_file : str or path
        Recorded (base name) as the attribute ``vis_file``.
    weights : ndarray, shape (n_bl,), optional
        The weighting's finished weights for this layout and noise, computed
        once for many snapshots of a track; default: computed here.

    Returns
    -------
    xarray.Dataset
        The cal dataset of :func:`nonred.calibrate.redcal.calibrate` (``bl_weight`` in Jy-2 for noisy data).
    """
    noise = float(vis.attrs.get("noise_std", 0.0))
    weighting = Weighting.from_name(cut)
    if weights is None:
        weights = weighting.baseline_weights(layout, noise_std=noise)
    cal = calibrate(
        vis["vis_obs"].values,
        layout,
        weighting=weighting,
        weights=weights,
        gain0=vis["gain_true"].values,
        vis0=vis["vis_redundant"].values,
        gain_ref=vis["gain_true"].values,
        tol=tol,
        max_iter=max_iter,
    )
    cal = cal.assign_coords(freq=vis["freq"])
    cal["bl_weight"].attrs["units"] = "Jy-2" if noise else "1"
    if "gain_structure" in vis and not int(vis.attrs.get("gain_structure_tracked", 0)):
        cal["gain"] = cal["gain"] / vis["gain_structure"].transpose("freq", "ant").values
        cal["gain"].attrs.update(units="1", long_name="gain solution (smooth part), degeneracies fixed to gain_ref")
    cal.attrs.update(
        vis_file=Path(vis_file).name,
        sky_origin=vis.attrs.get("sky_origin", ""),
        sky_label=vis.attrs.get("sky_label", ""),
    )
    return cal


def smooth_cal(cal: xr.Dataset, smoother: Smoother) -> xr.Dataset:
    """Smooth a snapshot's gains as HERA does (:func:`nonred.calibrate.smoothing.smoothed_calibration`).

    Parameters
    ----------
    cal : xarray.Dataset
        A ``results/cal`` dataset (degeneracies already fixed).
    smoother : nonred.settings.Smoother
        Its frequency part (``freq_scale_mhz`` and ``eigenval_cutoff``) and/or ``time_fwhm_s``.

    Returns
    -------
    xarray.Dataset
        The cal dataset with ``gain`` smoothed and ``gain_unsmoothed``,
        ``smooth_delay_s``, ``smooth_weight`` and the ``smooth_*``
        attributes added. Every channel has weight 1 (nothing is flagged
        in the simulations). A single snapshot has one time sample, which
        the Gaussian time smoothing leaves as it is (:mod:`nonred.study.tracks`):
        ``time_fwhm_s`` is only recorded (attribute ``smooth_time_fwhm_s``),
        and a time-only smoother returns the raw gains (delays 0, weights 1,
        ``smooth_n_modes`` 0, ``smooth_freq_scale_mhz`` and
        ``smooth_eigenval_cutoff`` 0: no frequency fit).
    """
    freq, fwhm = smoother.freq_part, smoother.time_fwhm_s
    name = str(smoother.name)
    if freq is not None:
        out = smoothed_calibration(cal, cal["freq"].values, name=name, **freq)
    else:
        out = cal.copy()
        raw = dict(cal["gain"].attrs)
        out["gain_unsmoothed"] = (("freq", "ant"), cal["gain"].values, {**raw, "units": raw.get("units", "1")})
        out["gain"] = (("freq", "ant"), cal["gain"].values, {**raw, "units": "1", "long_name": "gain solution"})
        out["smooth_delay_s"] = ("ant", np.zeros(cal.sizes["ant"]), {"units": "s", "long_name": "no frequency fit"})
        out["smooth_weight"] = ("freq", np.ones(cal.sizes["freq"]), {"units": "1", "long_name": "weights (unused)"})
        out.attrs.update(smoothing=name, smooth_freq_scale_mhz=0.0, smooth_eigenval_cutoff=0.0, smooth_n_modes=0)
    if fwhm is not None:
        out.attrs.update(smooth_time_fwhm_s=fwhm, smooth_time_note="one snapshot: the time smoothing is the identity")
    return out


def nominal_omega_pp(beam: str, freq: float, *, aperture: float = 6.0, uv_beam: Any = None) -> float:
    """``Omega_pp`` (sr) of a beam's nominal pattern at ``freq`` (Hz): the power-spectrum normalisation.

    ``airy`` and ``gaussian``: :func:`nonred.instrument.beams.omega_pp` with the nominal
    ``aperture`` (m); ``poly``: :func:`nonred.instrument.polybeam.poly_omega_pp` of the
    unperturbed fitted beam (``aperture`` ignored); ``uvbeam``: the file's
    unperturbed pattern ``uv_beam`` (a :class:`nonred.instrument.uvbeam.UVBeamBeams`)
    integrated numerically (:meth:`~nonred.instrument.uvbeam.UVBeamBeams.omega`).
    """
    if beam == "uvbeam":
        if uv_beam is None:
            raise ValueError("beam 'uvbeam' needs uv_beam, the beam read from its file")
        return float(uv_beam.omega(np.array([float(freq)]), 4)[0])
    if beam == "poly":
        return float(poly_omega_pp(np.array([float(freq)]))[0])

    return float(omega_pp(beam, np.array([float(freq)]), aperture=float(aperture))[0])


def _omega_pp(vis: xr.Dataset, beam: str, centre: float, aperture: float) -> float:
    """The normalisation of :func:`pspec_of`: :func:`nominal_omega_pp`, or a uvbeam vis file's record of it."""
    if beam != "uvbeam":
        return nominal_omega_pp(beam, centre, aperture=aperture)
    if "beam_omega_pp_sr" not in vis.attrs:
        raise ValueError("a uvbeam vis file must record beam_omega_pp_sr (written by simulate_scenario); rerun it")
    recorded = float(vis.attrs["beam_omega_freq_hz"])
    if not np.isclose(recorded, centre, rtol=1e-12, atol=0):
        raise ValueError(f"the vis file's beam_omega_pp_sr is for {recorded} Hz, not the band centre {centre} Hz")
    return float(vis.attrs["beam_omega_pp_sr"])


def noise_free_observed(vis: xr.Dataset, layout: Layout) -> np.ndarray:
    """The noise-free observation ``g_i g_j* V_true`` (freq, bl) whose calibration :func:`pspec_of` transforms.

    ``vis_obs`` itself for noise-free data; with thermal noise, the true
    visibilities with the true gains applied (the noise stays out of the
    spectrum; it enters only through the gain solutions).
    """
    if float(vis.attrs.get("noise_std", 0.0)) > 0:
        return apply_gains(vis["vis_true"].values, vis["gain_true"].values, layout.ant1, layout.ant2)
    return vis["vis_obs"].values


def mean_inverse_gain_power(gain: np.ndarray, ant1: np.ndarray, ant2: np.ndarray) -> np.ndarray:
    """The mean over baselines of ``|g_i g_j|^-2`` per channel (freq,): how calibration scales the noise power.

    Computed as ``x C x^T / n_bl`` with ``x = |g|^-2`` (freq, ant) and ``C``
    the (ant, ant) count of baselines per antenna pair, instead of over the
    (freq, bl) array: the same sum, in ``n_ant^2`` rather than ``n_bl``
    operations per channel.
    """
    gain = np.asarray(gain)
    n_ant = gain.shape[1]
    a1, a2 = np.asarray(ant1), np.asarray(ant2)
    pairs = np.bincount(a1 * n_ant + a2, minlength=n_ant * n_ant).reshape(n_ant, n_ant).astype(float)
    inv = np.abs(gain) ** -2.0
    return np.einsum("fi,ij,fj->f", inv, pairs, inv) / a1.size


def pspec_of(
    vis: xr.Dataset,
    cal: xr.Dataset,
    layout: Layout,
    *,
    beam: str,
    aperture: float,
    taper: str,
    cosmology: str,
    delay_filter: DelayFilter | None = None,
    observed: np.ndarray | None = None,
) -> xr.Dataset:
    """The cylindrical delay power spectrum of a calibrated scenario (paper Sec. 2.4).

    With thermal noise, the gains come from the noisy data but the spectrum
    is formed from the noise-free observation ``g g* vis_true`` calibrated
    with them: the foreground bias that the noisy calibration leaves, which
    does not average down. The expected power of the calibrated noise
    (``N / |g_i g_j|`` averaged in power over baselines) is recorded as the
    attribute ``noise_power``.

    Parameters
    ----------
    vis, cal : xarray.Dataset
        The vis dataset and its calibration.
    layout : Layout
    beam : {"airy", "gaussian", "poly", "uvbeam"}
        Beam whose nominal ``Omega_pp`` at the band centre normalises the spectrum (:func:`nominal_omega_pp`);
        for ``uvbeam`` the value the simulation computed from the beam file and recorded in the vis
        file (attribute ``beam_omega_pp_sr`` at ``beam_omega_freq_hz``), so that the file is read once.
    aperture : float
        Nominal aperture radius, m.
    taper, cosmology : str
        As in :func:`nonred.analyse.pspec.cylindrical_power`.
    delay_filter : nonred.settings.DelayFilter, optional
        A foreground filter applied to the calibrated visibilities before
        the delay transform: ``horizon``, ``standoff_ns`` and ``tol`` of
        :func:`nonred.analyse.delay_filter.dayenu_filter`. None (the paper): no filter.
        The window metrics are then measured on what the filter leaves.
    observed : numpy.ndarray, optional
        :func:`noise_free_observed` of ``vis`` (freq, bl), computed once by a
        caller that forms many spectra of one snapshot; ``vis`` then needs
        only its ``freq`` coordinate and attributes. Default: computed here.
    """
    freqs = vis["freq"].values
    std = float(vis.attrs.get("noise_std", 0.0))
    gain = cal["gain"].transpose("freq", "ant").values
    if observed is None:
        observed = noise_free_observed(vis, layout)
    calibrated = calibrated_visibilities(observed, gain, layout.ant1, layout.ant2)
    if delay_filter is not None:
        calibrated = dayenu_filter(
            calibrated,
            freqs,
            layout.bl_length,
            horizon=float(delay_filter.horizon),
            standoff_ns=float(delay_filter.standoff_ns),
            tol=float(delay_filter.tol),
        )
    opp = _omega_pp(vis, beam, float(np.mean(freqs)), float(aperture))
    ps = cylindrical_power(calibrated, freqs, layout.bl_length, omega_pp=opp, taper=taper, cosmology=cosmology)
    ps.attrs.update(sky_origin=vis.attrs.get("sky_origin", ""), sky_label=vis.attrs.get("sky_label", ""))
    if delay_filter is not None:
        ps.attrs.update(
            filter=str(delay_filter.name),
            filter_kind="dayenu",
            filter_horizon=float(delay_filter.horizon),
            filter_standoff_ns=float(delay_filter.standoff_ns),
            filter_tol=float(delay_filter.tol),
        )
    if "smoothing" in cal.attrs:
        ps.attrs.update(smoothing=str(cal.attrs["smoothing"]))
    if std > 0:
        std_cal = std * np.sqrt(mean_inverse_gain_power(gain, layout.ant1, layout.ant2))
        ps.attrs.update(
            noise_std=std,
            noise_power=noise_power(std_cal, freqs=freqs, omega_pp=opp, taper=taper, cosmology=cosmology),
            noise_power_units="mK^2 (Mpc/h)^3",
            noise_note="power formed from noise-free vis_obs calibrated with the noisy-data gains"
            + ("; noise_power ignores the delay filter (an upper bound)" if delay_filter is not None else ""),
        )
    return ps


def _task_pspec(
    vis: xr.Dataset,
    cal: xr.Dataset,
    layout: Layout,
    filt: str,
    *,
    beam: str,
    aperture: float,
    pspec: PowerSpectrum,
    filters: Mapping[str, DelayFilter],
    observed: np.ndarray | None = None,
) -> xr.Dataset:
    """:func:`pspec_of` for one study task: the taper and cosmology, filter ``filt`` (``none``: no filter)."""
    return pspec_of(
        vis,
        cal,
        layout,
        beam=beam,
        aperture=float(aperture),
        taper=pspec.taper,
        cosmology=pspec.cosmology,
        delay_filter=None if filt == "none" else filters[filt],
        observed=observed,
    )


def _task_row(weighting: str, smoother: str, filt: str, values: Mapping[str, Any], **extra: Any) -> dict[str, Any]:
    """One row of a study job: the task's names, its window metrics, then ``extra`` (iterations, noise power ...)."""
    return {
        "weighting": weighting,
        "weighting_kind": weighting_kind(weighting),
        "smoothing": smoother,
        "filter": filt,
        **values,
        **extra,
    }


def study_rows(
    simulate: Callable[[int], xr.Dataset],
    times_s: np.ndarray,
    layout: Layout,
    signal: xr.Dataset,
    tasks: list[list[str]] | list[tuple[str, str, str]],
    *,
    beam: str,
    aperture: float,
    calibration: Calibration,
    pspec: PowerSpectrum,
    metrics: WindowMetrics,
    smoothers: Mapping[str, Smoother],
    filters: Mapping[str, DelayFilter],
    log: Any = None,
    gains_out: dict[tuple[str, str], np.ndarray] | None = None,
    cache_bytes: int = TRACK_CACHE_BYTES,
) -> list[dict[str, Any]]:
    """The window metrics of every ``(weighting, smoothing, filter)`` task of one study scenario (the study's job).

    A scenario is a series of snapshots: a time track's, or one snapshot (``times_s = [0]``) at a field, which
    is the same computation with the time smoothing the identity (:func:`nonred.study.tracks.smooth_track_gains`).
    Two passes over the snapshots: (1) each snapshot is simulated
    (``simulate(k)``), calibrated per weighting (:func:`calibrate_vis`, the
    weights computed once) and its gain solutions kept, with its
    noise-free observation (:func:`noise_free_observed`) if the whole
    series' fit in ``cache_bytes``; the solutions are smoothed over the
    series (time, then frequency); (2) each snapshot's noise-free observation, kept or simulated again
    (deterministic: same antennas, gains, sky and noise draws), is
    calibrated with its smoothed gains (:func:`pspec_of`, the filter applied
    there); the power spectra are averaged over the snapshots and reduced by
    :func:`nonred.analyse.metrics.window_metrics`. Memory: the kept observations
    (at most ``cache_bytes``) plus one snapshot. Nothing is written.

    Parameters
    ----------
    simulate : callable
        ``k -> vis dataset`` of snapshot ``k`` (:func:`simulate_snapshot` at
        the snapshot's field with its noise generator); must give the same
        dataset each time it is called with the same ``k``.
    times_s : numpy.ndarray
        The snapshots' times, s (:attr:`nonred.settings.Track.times_s`; ``[0]`` for a single snapshot); its
        length is the number of snapshots.
    layout, signal
        The layout and the 21 cm signal.
    tasks : list of [weighting, smoothing, filter]
        As :func:`nonred.study.plan.study_vis_tasks` lists them.
    beam, aperture
        Beam kind and nominal aperture (the power-spectrum normalisation).
    calibration, pspec, metrics : nonred.settings.Calibration, PowerSpectrum, WindowMetrics
        lincal's ``tol``/``max_iter``; ``taper``/``cosmology``; ``lowk_kperp``/``lowk_kpar``.
    smoothers, filters : mapping
        The smoothers and delay filters the tasks name: name -> :class:`nonred.settings.Smoother`,
        :class:`nonred.settings.DelayFilter`.
    log : logging.Logger, optional
    gains_out : dict, optional
        If given, filled with ``(weighting, smoothing) -> gains`` (n_time, n_freq, n_ant) as applied.
    cache_bytes : int
        Keep the snapshots' noise-free observations between the passes if
        all of them fit in this many bytes (default :data:`TRACK_CACHE_BYTES`);
        otherwise pass 2 simulates each snapshot again. The rows are the same either way.

    Returns
    -------
    list of dict
        One per task, in task order: ``weighting, weighting_kind, smoothing, filter``, the window metrics,
        ``n_iter_max``, ``converged``, ``noise_power`` (the mean over snapshots of each snapshot's expected
        calibrated-noise power; the average of ``n`` independent snapshots has ``1 / sqrt(n)`` of a
        snapshot's noise fluctuation about it) and ``n_snapshots``.
    """
    times = np.asarray(times_s, dtype=float)
    n_snap = times.size
    if n_snap < 1:
        raise ValueError("a study scenario needs at least one snapshot")
    tasks = [(str(w), str(sm), str(fl)) for w, sm, fl in tasks]
    weightings = list(dict.fromkeys(w for w, _, _ in tasks))
    tol, max_iter = float(calibration.tol), int(calibration.max_iter)
    # pass 1: the gain solutions of every snapshot and weighting
    raw: dict[str, list[np.ndarray]] = {w: [] for w in weightings}
    n_iter = dict.fromkeys(weightings, 0)
    converged = dict.fromkeys(weightings, True)
    weights: dict[str, np.ndarray] = {}
    freqs = None
    kept: list[tuple[xr.Dataset, np.ndarray] | None] = []  # per snapshot: (coords and attrs, noise-free observation)
    keep = True  # whether the track's observations fit in cache_bytes (decided on the first snapshot)
    for k in range(n_snap):
        vis = simulate(k)
        freqs = vis["freq"].values
        if keep:
            observed = noise_free_observed(vis, layout)
            keep = n_snap * observed.nbytes <= cache_bytes
            if keep:
                kept.append((xr.Dataset(coords={"freq": vis["freq"]}, attrs=dict(vis.attrs)), observed))
        for w in weightings:
            if w not in weights:
                weights[w] = Weighting.from_name(w).baseline_weights(
                    layout, noise_std=float(vis.attrs.get("noise_std", 0.0))
                )
            cal = calibrate_vis(vis, layout, w, tol=tol, max_iter=max_iter, weights=weights[w])
            raw[w].append(cal["gain"].transpose("freq", "ant").values)
            n_iter[w] = max(n_iter[w], int(cal["n_iter"].max()))
            converged[w] = converged[w] and bool(cal["converged"].all())
        del vis
        if log is not None:
            log.info("pass 1: snapshot %d of %d calibrated (%d weightings)", k + 1, n_snap, len(weightings))
    smoothed: dict[tuple[str, str], np.ndarray] = {}
    for w, sm, _ in tasks:
        if (w, sm) not in smoothed:
            smoother = None if sm == "none" else smoothers[sm]
            smoothed[w, sm] = smooth_track_gains(np.stack(raw[w]), freqs, times, smoother)
    if gains_out is not None:
        gains_out.update(smoothed)
    # pass 2: each snapshot calibrated with its smoothed gains; the power spectra summed
    power: dict[tuple[str, str, str], np.ndarray] = {}
    noise_power = dict.fromkeys(tasks, 0.0)
    template: dict[tuple[str, str, str], xr.Dataset] = {}
    for k in range(n_snap):
        if kept:
            vis, observed = kept[k]  # type: ignore[misc]  # not None: each entry is read once
            kept[k] = None  # freed once used
        else:
            vis = simulate(k)
            observed = noise_free_observed(vis, layout)
        for task in tasks:
            w, sm, fl = task
            cal = xr.Dataset(
                {"gain": (("freq", "ant"), smoothed[w, sm][k])},
                coords={"freq": vis["freq"]},
                attrs={} if sm == "none" else {"smoothing": sm},
            )
            ps = _task_pspec(
                vis, cal, layout, fl, beam=beam, aperture=aperture, pspec=pspec, filters=filters, observed=observed
            )
            p = ps["power"].transpose("kperp", "kpar").values
            power[task] = p.copy() if k == 0 else power[task] + p
            noise_power[task] += float(ps.attrs.get("noise_power", 0.0))
            template.setdefault(task, ps)
        del vis, observed
        if log is not None:
            log.info("pass 2: snapshot %d of %d: %d power spectra", k + 1, n_snap, len(tasks))
    rows: list[dict[str, Any]] = []
    for task in tasks:
        w, sm, fl = task
        ps = template[task].copy()
        ps["power"] = (("kperp", "kpar"), power[task] / n_snap, ps["power"].attrs)
        values = window_metrics(ps, signal, lowk_kperp=metrics.lowk_kperp, lowk_kpar=metrics.lowk_kpar)
        rows.append(
            _task_row(
                w,
                sm,
                fl,
                values,
                n_iter_max=n_iter[w],
                converged=int(converged[w]),
                noise_power=noise_power[task] / n_snap,
                n_snapshots=n_snap,
            )
        )
        if log is not None:
            log.info("track %s %s %s: %s", w, sm, fl, values)
    return rows

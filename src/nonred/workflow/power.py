"""The power-spectrum step of one scenario: data calibrated with a solution, filtered, transformed.

Rule ``pspec`` and the study's ``study_rows`` run it: the data calibrated with a cal file's gains,
optionally delay-filtered, and their cylindrical delay power spectrum.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from nonred.analyse.delay_filter import dayenu_filter
from nonred.analyse.pspec import cylindrical_power, noise_power
from nonred.calibrate.redcal.model import calibrated_visibilities
from nonred.instrument.beams import omega_pp
from nonred.instrument.gains import apply_gains
from nonred.instrument.layout import Layout
from nonred.instrument.polybeam import poly_omega_pp
from nonred.settings import (
    DelayFilter,
)

__all__ = ["noise_free_observed", "nominal_omega_pp", "mean_inverse_gain_power", "pspec_of"]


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


def noise_free_observed(vis: xr.Dataset, layout: Layout) -> np.ndarray:
    """The noise-free observation ``g_i g_j* V_true`` (freq, bl) whose calibration :func:`pspec_of` transforms.

    ``vis_obs`` itself for noise-free data; with thermal noise, the true
    visibilities with the true gains applied (the noise stays out of the
    spectrum; it enters only through the gain solutions).
    """
    if float(vis.attrs.get("noise_std", 0.0)) > 0:
        return apply_gains(vis["vis_true"].values, vis["gain_true"].values, layout.ant1, layout.ant2)
    return vis["vis_obs"].values

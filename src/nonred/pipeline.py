"""The calibration and power-spectrum steps of one scenario, as the rules run them.

The ``calibrate`` and ``pspec`` rules, and the study's one-job-per-vis-file
rule, call these two functions, so that a scenario computed in the study is
computed exactly as in the paper's run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from nonred.layout import Layout

__all__ = ["calibrate_vis", "pspec_of", "read_vis_for"]

#: The variables of a vis file each step reads (the others, e.g. ``vis_true``
#: for a noise-free calibration, are not needed).
STEP_VARIABLES = {
    "calibrate": ("vis_obs", "gain_true", "vis_redundant", "gain_structure"),
    "pspec": ("vis_obs",),
    "pspec_noise": ("vis_true", "gain_true"),
}


def read_vis_for(path: str | Path, step: str) -> xr.Dataset:
    """Read the variables of a vis file that ``step`` (``calibrate`` or ``pspec``) uses.

    With thermal noise (attribute ``noise_std > 0``) the power spectrum also
    needs ``vis_true`` and ``gain_true`` (see :func:`pspec_of`), which are
    then read as well.
    """
    from nonred.io import read_dataset

    if step not in ("calibrate", "pspec"):
        raise ValueError(f"unknown step {step!r}: expected 'calibrate' or 'pspec'")
    vis = read_dataset(path, variables=STEP_VARIABLES[step])
    if step == "pspec" and float(vis.attrs.get("noise_std", 0.0)) > 0:
        vis = vis.merge(read_dataset(path, variables=STEP_VARIABLES["pspec_noise"]), combine_attrs="override")
    return vis


def calibrate_vis(
    vis: xr.Dataset, layout: Layout, cut: str, *, tol: float, max_iter: int, vis_file: str | Path = ""
) -> xr.Dataset:
    """Redundantly calibrate one vis dataset with one weighting (paper Sec. 2.2-3.1).

    Lincal starts from the true gains and the error-free unique visibilities,
    and the degeneracies are fixed to the true gains (as in the paper). The
    weights come from :func:`nonred.weighting.solve_weights` (over the noise
    variance when the data are noisy); :func:`nonred.redcal.calibrate`
    applies the cutoff to them and returns them as ``bl_weight``. If the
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

    Returns
    -------
    xarray.Dataset
        The cal dataset of :func:`nonred.redcal.calibrate` (``bl_weight`` in Jy-2 for noisy data).
    """
    from nonred.redcal import calibrate
    from nonred.weighting import solve_weights

    noise = float(vis.attrs.get("noise_std", 0.0))
    cutoff, weights = solve_weights(layout, cut, noise_std=noise)
    cal = calibrate(
        vis["vis_obs"].values,
        layout,
        cutoff=cutoff,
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


def pspec_of(
    vis: xr.Dataset, cal: xr.Dataset, layout: Layout, *, beam: str, aperture: float, taper: str, cosmology: str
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
    beam : {"airy", "gaussian"}
        Beam whose nominal ``Omega_pp`` at the band centre normalises the spectrum.
    aperture : float
        Nominal aperture radius, m.
    taper, cosmology : str
        As in :func:`nonred.pspec.cylindrical_power`.
    """
    from nonred.beams import omega_pp
    from nonred.pspec import cylindrical_power, noise_power
    from nonred.redcal import calibrated_visibilities
    from nonred.simulate import apply_gains

    freqs = vis["freq"].values
    std = float(vis.attrs.get("noise_std", 0.0))
    gain = cal["gain"].transpose("freq", "ant").values
    observed = vis["vis_obs"].values
    if std > 0:
        observed = apply_gains(vis["vis_true"].values, vis["gain_true"].values, layout.ant1, layout.ant2)
    calibrated = calibrated_visibilities(observed, gain, layout.ant1, layout.ant2)
    opp = float(omega_pp(beam, np.array([float(np.mean(freqs))]), aperture=float(aperture))[0])
    ps = cylindrical_power(calibrated, freqs, layout.bl_length, omega_pp=opp, taper=taper, cosmology=cosmology)
    ps.attrs.update(sky_origin=vis.attrs.get("sky_origin", ""), sky_label=vis.attrs.get("sky_label", ""))
    if std > 0:
        amp = np.abs(gain[:, layout.ant1] * gain[:, layout.ant2])
        std_cal = std * np.sqrt(np.mean(amp**-2.0, axis=1))
        ps.attrs.update(
            noise_std=std,
            noise_power=noise_power(std_cal, freqs=freqs, omega_pp=opp, taper=taper, cosmology=cosmology),
            noise_power_units="mK^2 (Mpc/h)^3",
            noise_note="power formed from noise-free vis_obs calibrated with the noisy-data gains",
        )
    return ps

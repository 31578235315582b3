"""The smoothing step of one scenario: a snapshot's gain solutions smoothed as HERA smooths them (rule ``smooth``)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from nonred.calibrate.smoothing import smoothed_calibration
from nonred.settings import Smoother

__all__ = ["smooth_cal"]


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

"""Time tracks: a scenario observed as a series of snapshots over an LST range.

A *track* (config ``tracks``: name -> ``{start_h, stop_h, step_min}``) is a
scenario axis, ``_track-{name}`` in the stem in place of the field
``_lst{H}h``. Its snapshots are at the LSTs of the zenith
``start_h + k step_min / 60`` for ``k = 0, 1, ...`` up to ``stop_h``
(inclusive, to 1e-9 h; :func:`snapshot_lsts`), at most
:data:`MAX_SNAPSHOTS`. Every snapshot has the same antennas (errors), the
same gains and the same noise level; only the sky moves (each snapshot sees
the sources of its own field). Each snapshot is calibrated on its own (per
weighting), the gains are smoothed over time and/or frequency
(:func:`nonred.calibrate.smoothing.smooth_track_gains`), and the power spectrum of the track is the
average over its snapshots of their delay power spectra, each formed from
the snapshot's data calibrated with its smoothed gains
(:func:`nonred.workflow.study_rows.study_rows`, which computes a single snapshot as a track of one).

Noise
-----
A snapshot stands for all the integrations of its step: the sky it sees
drifts by ``step_min`` between snapshots, and the integrations in between
would be averaged into it. Its noise integration time is therefore

    ``t = step_s * n_nights``,  ``n_nights = integration_s / 10.7 s``,

where ``integration_s`` is the noise level's (config ``noise.levels``; the
``season`` level, one 10.7 s LST bin over 100 nights, gives 100 nights) and
10.7 s is HERA's integration (:data:`nonred.instrument.noise.HERA_T_INT_S`). A 30 min
step of a season track has ``t = 1800 s x 100 = 1.8e5 s`` per snapshot
(:func:`track_integration_s`): a track's noise is then right however sparse
its snapshots, and its total integration is ``n_snapshots x t``. Snapshot
``k`` draws its noise from the scenario's noise stream jumped ahead ``k``
times (:func:`snapshot_noise_rng`, PCG64 ``jumped``: ``k x 2^127`` draws
apart), so snapshot 0 is the single-snapshot scenario's noise bit for bit,
the snapshots are independent, and any one can be redrawn on its own.

Smoothing
---------
A smoother (config ``smoothing``) may have a frequency part
(``freq_scale_mhz``, ``eigenval_cutoff``: the DPSS fit of
:func:`nonred.calibrate.smoothing.smooth_gains_freq`), a time part (``time_fwhm_s``:
the Gaussian running average of :func:`nonred.calibrate.smoothing.smooth_gains_time`,
hera_cal ``time_filter``'s ``filter_scale``) or both. On a track both
are applied *time first, then frequency*, as hera_cal's ``smooth_cal_run.py``
does ("frequency smoothing is performed second to ensure frequency
smoothness of calibration solutions"; the two do not commute because of the
per-antenna delay fit). On a single snapshot the time part is the identity
(the Gaussian kernel of one sample is 1), so ``dpss30t`` on a snapshot is
``dpss30`` and a time-only smoother leaves a snapshot's gains unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from nonred.instrument.noise import HERA_T_INT_S, noise_rng
from nonred.names import ConfigError, format_field

__all__ = [
    "MAX_SNAPSHOTS",
    "snapshot_lsts",
    "snapshot_fields",
    "snapshot_times_s",
    "track_integration_s",
    "snapshot_noise_rng",
]

#: The most snapshots a track may have (memory and run time grow with it).
MAX_SNAPSHOTS = 48
#: Slack on the last snapshot: ``stop_h`` counts as reached within this many hours.
_STOP_SLACK_H = 1e-9


def _number(spec: Mapping[str, Any], key: str, where: str) -> float:
    value = spec.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise ConfigError(f"{where}.{key} must be a finite number, got {value!r}")
    return float(value)


def snapshot_lsts(spec: Mapping[str, Any], *, where: str = "track") -> np.ndarray:
    """The LSTs of the zenith of a track's snapshots, hours in [0, 24).

    Parameters
    ----------
    spec : mapping
        ``start_h`` (0 <= start < 24), ``stop_h`` (start < stop <= start + 24)
        and ``step_min`` (> 0): a config ``tracks`` entry.
    where : str, optional
        The key named in errors (``tracks.<name>``).

    Returns
    -------
    numpy.ndarray
        ``(start_h + k step_min / 60) mod 24`` for ``k = 0 .. n-1``,
        ``n = floor((stop - start) 60 / step + 1e-9) + 1`` (the stop included
        when the steps reach it), each rounded to 1e-6 h (the precision of a
        field name).

    Raises
    ------
    ConfigError
        Naming the key: a missing or non-numeric value, ``start_h`` outside
        [0, 24), ``stop_h`` not after ``start_h`` (or more than 24 h after),
        ``step_min`` not positive, or more than :data:`MAX_SNAPSHOTS` snapshots.
    """
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where} must be a mapping with start_h, stop_h, step_min, got {spec!r}")
    unknown = sorted(set(spec) - {"start_h", "stop_h", "step_min"})
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]} is not a track key (allowed: start_h, stop_h, step_min)")
    start, stop, step = (_number(spec, k, where) for k in ("start_h", "stop_h", "step_min"))
    if not 0 <= start < 24:
        raise ConfigError(f"{where}.start_h must be in [0, 24) (the LST of the zenith, hours), got {start:g}")
    if not stop > start:
        raise ConfigError(f"{where}.stop_h ({stop:g}) must be after {where}.start_h ({start:g})")
    if stop - start > 24:
        raise ConfigError(f"{where}.stop_h ({stop:g}) is more than 24 h after {where}.start_h ({start:g})")
    if not step > 0:
        raise ConfigError(f"{where}.step_min must be positive (minutes between snapshots), got {step:g}")
    n = int(math.floor((stop - start) * 60.0 / step + _STOP_SLACK_H * 60.0 / step)) + 1
    if n > MAX_SNAPSHOTS:
        raise ConfigError(
            f"{where}: {stop - start:g} h in steps of {where}.step_min = {step:g} min make {n} snapshots, "
            f"more than {MAX_SNAPSHOTS}; take a longer step or a shorter track"
        )
    return np.round(np.mod(start + np.arange(n) * step / 60.0, 24.0), 6)


def snapshot_fields(spec: Mapping[str, Any], *, where: str = "track") -> list[str]:
    """The field names (``lst{H}h``, :func:`nonred.names.format_field`) of a track's snapshots."""
    return [format_field(15.0 * h) for h in snapshot_lsts(spec, where=where)]


def snapshot_times_s(spec: Mapping[str, Any], *, where: str = "track") -> np.ndarray:
    """The snapshots' times from the first, s (``k step_min 60``): the axis of the time smoothing."""
    n = snapshot_lsts(spec, where=where).size
    return np.arange(n) * float(spec["step_min"]) * 60.0


def track_integration_s(step_min: float, integration_s: float, *, t_int_s: float | None = None) -> float:
    """The noise integration time of one snapshot of a track, s: ``step_s * integration_s / t_int_s``.

    A snapshot stands for the ``step_s / t_int_s`` integrations of its step,
    each accumulated over the ``integration_s / t_int_s`` nights of the noise
    level (``season``: 1070 s / 10.7 s = 100 nights). Written as
    ``integration_s * (step_s / t_int_s)`` so that a step of one integration
    gives ``integration_s`` exactly.

    Parameters
    ----------
    step_min : float
        The track's step, minutes.
    integration_s : float
        The noise level's integration time (config ``noise.levels``), s.
    t_int_s : float, optional
        One integration (LST bin), s; default :data:`nonred.instrument.noise.HERA_T_INT_S` (10.7 s).
    """
    t_int = HERA_T_INT_S if t_int_s is None else float(t_int_s)
    step_s = float(step_min) * 60.0
    if not (step_s > 0 and float(integration_s) > 0 and t_int > 0):
        raise ValueError("step_min, integration_s and t_int_s must be positive")
    return float(integration_s) * (step_s / t_int)


def snapshot_noise_rng(seed: int, k: int) -> np.random.Generator:
    """The noise generator of snapshot ``k`` of a track: the scenario's noise stream jumped ``k`` times.

    ``k = 0`` is :func:`nonred.instrument.noise.noise_rng` itself (a single snapshot's
    noise); ``k > 0`` is its PCG64 state advanced by ``k x 2^127`` draws,
    so the snapshots' noises are independent and each is reproducible alone.
    """
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
        raise ValueError(f"snapshot index must be a non-negative integer, got {k!r}")
    rng = noise_rng(seed)
    return rng if k == 0 else np.random.Generator(rng.bit_generator.jumped(int(k)))

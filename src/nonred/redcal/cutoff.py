"""Deprecated name of :mod:`nonred.redcal.calibration` (which holds :func:`calibrate`).

Import ``calibrate`` from :mod:`nonred.redcal` instead; this shim will be removed.
"""

import warnings

from nonred.redcal.calibration import MEAN_BLOCK, calibrate

__all__ = ["MEAN_BLOCK", "calibrate"]

warnings.warn(
    "nonred.redcal.cutoff is now nonred.redcal.calibration; import calibrate from nonred.redcal",
    DeprecationWarning,
    stacklevel=2,
)

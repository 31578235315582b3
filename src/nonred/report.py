"""Deprecated name of :mod:`nonred.manuscript` (the manuscript's LaTeX macros).

The Snakemake report's captions are in :mod:`nonred.captions`. Import from
:mod:`nonred.manuscript`; this shim will be removed.
"""

import warnings

from nonred.manuscript import *  # noqa: F403
from nonred.manuscript import __all__  # noqa: F401

warnings.warn("nonred.report is now nonred.manuscript", DeprecationWarning, stacklevel=2)

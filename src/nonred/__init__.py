"""nonred: redundant-baseline calibration of a not-quite-redundant array.

A reproduction, as a tested Python package driven by Snakemake, of
Orosz et al. (2019, MNRAS 487, 537), "Mitigating the effects of
antenna-to-antenna variation on redundant-baseline calibration for 21 cm
cosmology".
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("nonred")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.1.0"

__all__ = ["__version__"]

"""Glue between Snakemake rule scripts and the package.

The rule scripts in ``workflow/scripts`` stay thin: they call
:func:`start` to route logging and warnings to the rule's log file and to
get the config hash, then one function of the package, then write.
"""

from __future__ import annotations

import logging
import sys
import warnings
from typing import Any

from nonred.io import config_sha256

__all__ = ["start"]


def start(snakemake: Any) -> tuple[logging.Logger, str]:
    """Set up a rule script: logging to ``snakemake.log[0]`` and the config hash.

    Parameters
    ----------
    snakemake : snakemake.script.Snakemake
        The object Snakemake injects into a ``script:``.

    Returns
    -------
    logger : logging.Logger
    config_hash : str
        SHA-256 of the resolved configuration the run uses (stamped as the
        ``config_sha256`` attribute of every output).
    """
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if len(snakemake.log) > 0:
        handlers.append(logging.FileHandler(snakemake.log[0], mode="w"))
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s: %(message)s", handlers=handlers, force=True
    )
    for noisy in ("fontTools", "matplotlib"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    logging.captureWarnings(True)
    warnings.simplefilter("default")
    logger = logging.getLogger(f"nonred.rule.{snakemake.rule}")
    logger.info("rule %s, wildcards %s", snakemake.rule, dict(snakemake.wildcards))
    return logger, config_sha256(snakemake.config)

"""Named random streams: one reproducible generator per random quantity of a scenario.

Every random draw of the pipeline comes from
``numpy.random.default_rng([seed, STREAM[name]])``: the scenario's seed and
a fixed identifier of what is drawn (the antenna errors of each type, the
gains, their spectral structure, the thermal noise). No two quantities
share a stream, so adding or changing one leaves the others bit for bit
as they were, and nothing reads global random state.
"""

from __future__ import annotations

import numpy as np

__all__ = ["STREAM", "standard_deviates", "stream_rng"]

#: Fixed identifiers of the random streams (second entry of the seed
#: sequence). Every random quantity of a scenario has its own entry here,
#: including the thermal noise of :mod:`nonred.instrument.noise`, so that no two share
#: a stream. Never renumber an entry: that would change every output.
STREAM: dict[str, int] = {
    "position": 1,
    "beamsize": 2,
    "pointing": 3,
    "gain": 4,
    "ripple": 5,
    "reflection": 6,
    "noise": 7,
    "diffuse": 21,  # the statistical diffuse sky (seeded by its config entry, not the scenario)
    "polybeam": 20,  # the poly beam's per-antenna perturbations (nonred.instrument.antennas.draw_scenario_antennas)
}


def stream_rng(seed: int, stream: str) -> np.random.Generator:
    """The generator of one named random stream, ``default_rng([seed, STREAM[stream]])``.

    Parameters
    ----------
    seed : int
        Non-negative scenario seed.
    stream : str
        A key of :data:`STREAM`.

    Returns
    -------
    numpy.random.Generator

    Raises
    ------
    ValueError
        For an unknown stream or a seed that is not a non-negative integer.
    """
    if stream not in STREAM:
        raise ValueError(f"unknown random stream {stream!r}; expected one of {tuple(STREAM)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return np.random.default_rng([int(seed), STREAM[stream]])


def standard_deviates(seed: int, stream: str, shape: tuple[int, ...]) -> np.ndarray:
    """Standard-normal deviates of one named random stream.

    Parameters
    ----------
    seed : int
        Non-negative scenario seed.
    stream : str
        A key of :data:`STREAM`.
    shape : tuple of int

    Returns
    -------
    ndarray
        Drawn from ``numpy.random.default_rng([seed, STREAM[stream]])``.
    """
    return stream_rng(seed, stream).standard_normal(shape)

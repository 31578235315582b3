"""An offline default sky: a synthetic GLEAM-like catalogue of bright point sources.

The model, drawn from published GLEAM statistics:

* positions uniform on the sphere within the GLEAM extragalactic footprint,
  approximated as Dec < +30 deg and Galactic |b| > 10 deg (:func:`gleam_mask`);
* 151 MHz fluxes following the differential counts ``dN/dS ∝ S**-slope``
  (GLEAM, valid above ~10 Jy), sampled by inverting the cumulative
  distribution above ``min_flux`` (optionally truncated at ``max_flux``);
* spectral indices normal, ``N(alpha_mean, alpha_std)``.

The number of sources is tied to the catalogue, not to the exact area of the
footprint: the expected count above ``min_flux`` is ``n_ref (min_flux /
s_ref)**(1 - slope)`` with ``n_ref = 157`` components above 15 Jy in GLEAM's
7.56 sr survey area (the footprint used here is slightly larger, ~7.9 sr, as
it ignores GLEAM's smaller excised regions). With ``count="poisson"`` the
number is a Poisson draw with that mean, as for a random patch of a real sky;
with ``count="expected"`` it is fixed at the rounded expectation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr
from astropy import units as u
from astropy.coordinates import Angle, SkyCoord

from nonred.sky.catalog import catalog_dataset, describe_selection
from nonred.sky.constants import GLEAM_N_ABOVE_15JY


def gleam_mask(
    ra_deg: np.ndarray,
    dec_deg: np.ndarray,
    *,
    dec_max: float = 30.0,
    b_min: float = 10.0,
) -> np.ndarray:
    """Return True where a J2000 position lies in the GLEAM extragalactic footprint.

    The footprint is approximated as ``Dec < dec_max`` and Galactic
    ``|b| > b_min`` (the Galactic latitude from astropy.coordinates).
    """
    ra_deg = np.asarray(ra_deg, float)
    dec_deg = np.asarray(dec_deg, float)
    b = SkyCoord(ra=ra_deg * u.deg, dec=dec_deg * u.deg, frame="icrs").galactic.b.deg
    return (dec_deg < dec_max) & (np.abs(b) > b_min)


def _synthetic_name(ra: float, dec: float) -> str:
    """Return an IAU-style name, ``SYN Jhhmmss+ddmmss``, that cannot be mistaken for a real source."""
    hms = Angle(ra, u.deg).to_string(unit=u.hourangle, sep="", precision=0, pad=True)
    dms = Angle(dec, u.deg).to_string(unit=u.deg, sep="", precision=0, pad=True, alwayssign=True)
    return f"SYN J{hms}{dms}"


@dataclass(frozen=True)
class _Model:
    """The parameters of the synthetic sky (see :func:`synthetic_catalog`)."""

    min_flux: float
    max_flux: float | None
    n_ref: float
    s_ref: float
    slope: float
    alpha_mean: float
    alpha_std: float
    count: str
    dec_max: float
    b_min: float

    def check(self) -> None:
        """Reject parameters for which the model is undefined or outside its validity."""
        if self.slope <= 1.0:
            raise ValueError(f"slope must exceed 1 for a normalisable power law, got {self.slope}")
        if not (self.min_flux > 0 and np.isfinite(self.min_flux)):
            raise ValueError(f"min_flux must be positive and finite, got {self.min_flux}")
        if self.min_flux < 10.0 and self.s_ref >= 10.0:
            raise ValueError(
                f"min_flux = {self.min_flux} Jy is below 10 Jy, where the S^-{self.slope} counts of "
                "bright GLEAM sources no longer apply"
            )
        if self.max_flux is not None and not self.max_flux > self.min_flux:
            raise ValueError(f"max_flux ({self.max_flux}) must exceed min_flux ({self.min_flux})")
        if self.alpha_std < 0:
            raise ValueError(f"alpha_std must be non-negative, got {self.alpha_std}")
        if self.count not in ("poisson", "expected"):
            raise ValueError(f"count must be 'poisson' or 'expected', got {self.count!r}")
        if self.n_ref <= 0:
            raise ValueError(f"n_ref must be positive, got {self.n_ref}")

    def expected_count(self) -> float:
        """Return the mean number of sources between the flux limits, from ``n_ref (S / s_ref)**(1 - slope)``."""
        gamma = self.slope - 1.0
        expected = self.n_ref * (self.min_flux / self.s_ref) ** (-gamma)
        if self.max_flux is not None:
            expected -= self.n_ref * (self.max_flux / self.s_ref) ** (-gamma)
        return expected

    def draw_fluxes(self, rng: np.random.Generator, n_src: int) -> np.ndarray:
        """Draw fluxes by inverse CDF of the (possibly truncated) power law ``dN/dS ∝ S**-slope``."""
        gamma = self.slope - 1.0
        u = rng.uniform(0.0, 1.0, n_src)
        if self.max_flux is None:
            return self.min_flux * (1.0 - u) ** (-1.0 / gamma)
        lo, hi = self.min_flux ** (-gamma), self.max_flux ** (-gamma)
        return (lo - u * (lo - hi)) ** (-1.0 / gamma)

    def origin(self, n_src: int, seed_text: str) -> str:
        """Describe the technical provenance: every model parameter, and that the sources are not real."""
        return (
            f"Synthetic GLEAM-like catalogue ({seed_text}): {n_src} point sources "
            f"above {self.min_flux:g} Jy at 151 MHz, uniform over Dec < {self.dec_max:g} deg and "
            f"|b| > {self.b_min:g} deg, dN/dS ∝ S^-{self.slope:g}, "
            f"{'Poisson' if self.count == 'poisson' else 'fixed'} count with mean "
            f"{self.expected_count():.1f} ({self.n_ref:g} above {self.s_ref:g} Jy), spectral index "
            f"N({self.alpha_mean:g}, {self.alpha_std:g}). Not real sources."
        )

    def label(self, n_src: int, seed_text: str) -> str:
        """Say what the sky is, in words: ``"synthetic GLEAM-like sky (seed 0), 162 sources > 15 Jy at 151 MHz"``."""
        selection = describe_selection(n_src, min_flux=self.min_flux, max_flux=self.max_flux)
        return f"synthetic GLEAM-like sky ({seed_text}), {selection}"


def _draw_positions(rng: np.random.Generator, n_src: int, *, dec_max: float, b_min: float) -> tuple:
    """Draw ``n_src`` positions uniform on the sphere below ``dec_max``, rejecting ``|b| <= b_min``."""
    ra = np.empty(0)
    dec = np.empty(0)
    z_max = np.sin(np.radians(dec_max))
    while ra.size < n_src:
        n_try = max(64, int(1.3 * (n_src - ra.size)) + 16)
        z = rng.uniform(-1.0, z_max, n_try)
        ra_try = rng.uniform(0.0, 360.0, n_try)
        dec_try = np.degrees(np.arcsin(z))
        ok = gleam_mask(ra_try, dec_try, dec_max=dec_max, b_min=b_min)
        ra = np.concatenate([ra, ra_try[ok]])
        dec = np.concatenate([dec, dec_try[ok]])
    return ra[:n_src], dec[:n_src]


def synthetic_catalog(
    *,
    rng: np.random.Generator,
    min_flux: float = 15.0,
    max_flux: float | None = None,
    n_ref: float = GLEAM_N_ABOVE_15JY,
    s_ref: float = 15.0,
    slope: float = 3.1,
    alpha_mean: float = -0.80,
    alpha_std: float = 0.17,
    count: str = "poisson",
    dec_max: float = 30.0,
    b_min: float = 10.0,
    seed_label: str | int | None = None,
) -> xr.Dataset:
    """Draw a GLEAM-like catalogue of bright point sources (the model of :mod:`nonred.sky.synthetic`).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of all randomness; the result is a deterministic function of its state.
    min_flux : float, optional
        Lower flux limit at 151 MHz, Jy (must be >= 10 Jy, where the counts
        law applies, unless ``s_ref`` is lowered accordingly).
    max_flux : float, optional
        Upper flux limit, Jy (the power law is truncated there; default none).
    n_ref, s_ref : float, optional
        Expected number of sources above ``s_ref`` Jy.
    slope : float, optional
        Index of the differential counts, ``dN/dS ∝ S**-slope`` (> 1).
    alpha_mean, alpha_std : float, optional
        Mean and standard deviation of the spectral indices.
    count : {"poisson", "expected"}, optional
        Poisson-drawn or fixed (rounded expected) number of sources.
    dec_max, b_min : float, optional
        Footprint limits, deg.
    seed_label : str or int, optional
        Seed (or other label) to name in ``origin`` and ``label``; the caller
        passes the seed it used to build ``rng``.

    Returns
    -------
    xarray.Dataset
        Catalogue with dim ``source`` sorted by decreasing flux; ``origin``
        states that it is synthetic with all parameters, ``label`` reads e.g.
        "synthetic GLEAM-like sky (seed 0), 162 sources > 15 Jy at 151 MHz".
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator")
    model = _Model(min_flux, max_flux, n_ref, s_ref, slope, alpha_mean, alpha_std, count, dec_max, b_min)
    model.check()
    expected = model.expected_count()
    n_src = int(rng.poisson(expected)) if count == "poisson" else int(round(expected))
    ra, dec = _draw_positions(rng, n_src, dec_max=dec_max, b_min=b_min)
    flux = model.draw_fluxes(rng, n_src)
    alpha = rng.normal(alpha_mean, alpha_std, n_src)

    order = np.argsort(-flux, kind="stable")
    ra, dec, flux, alpha = ra[order], dec[order], flux[order], alpha[order]
    names = [_synthetic_name(r, d) for r, d in zip(ra, dec)]
    seed_text = "unspecified seed" if seed_label is None else f"seed {seed_label}"
    return catalog_dataset(
        ra,
        dec,
        flux,
        alpha,
        names,
        origin=model.origin(n_src, seed_text),
        label=model.label(n_src, seed_text),
        min_flux=float(min_flux),
        synthetic=1,
        expected_count=float(expected),
    )

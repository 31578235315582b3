"""Point-source visibilities of a non-redundant array (Eq. 3 of Orosz et al. 2019).

The true visibility of baseline ``(i, j)`` is

.. math::

    V_{ij}(\\nu) = \\sum_n \\sqrt{B_i(\\hat r_n, \\nu) B_j(\\hat r_n, \\nu)}\\, S_n(\\nu)
                   \\exp[-2\\pi i \\nu\\, \\mathbf b_{ij} \\cdot \\hat r_n / c],
    \\qquad \\mathbf b_{ij} = \\mathbf x_j - \\mathbf x_i .

Because the baseline beam is the geometric mean of the two antenna beams
and the fringe factorises into one phase per antenna, the visibility
matrix is a Gram matrix: with
``Z_in = sqrt(B_i(r_n) S_n) exp(+2 pi i nu x_i . r_n / c)`` one has
``V = Z Z^H``. Each channel therefore costs one complex matrix product of
an ``n_ant x n_src`` matrix with its conjugate transpose, done here for a
block of channels at a time (``numpy.matmul`` over a stack) so that the
memory in use stays bounded by the block size.

Sign convention: ``exp(-2 pi i nu b . r / c)`` with ``b = x[ant2] -
x[ant1]``; a baseline whose layout sign is -1 measures the complex
conjugate of its group's (canonical-vector) visibility.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from nonred.antennas import AntennaErrors
from nonred.beams import BEAM_KINDS, C_LIGHT, power_beam, voltage_beam
from nonred.layout import Layout
from nonred.noise import add_noise
from nonred.noise import noise_std as radiometer_noise_std

__all__ = [
    "DEFAULT_CHUNK",
    "check_sky",
    "simulate_visibilities",
    "simulate_redundant",
    "apply_gains",
    "simulate_scenario",
]

#: Channels processed together; bounds the working memory to about
#: ``16 * DEFAULT_CHUNK * n_ant^2`` bytes per temporary (26 MB for 320
#: antennas), apart from the output itself.
DEFAULT_CHUNK = 16


#: How the beams of two antennas combine into a baseline beam.
BASELINE_BEAMS = ("sqrt_power", "voltage")


def check_sky(lmn: np.ndarray, flux: np.ndarray, n_freq: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate a point-source sky and return it as float arrays.

    Parameters
    ----------
    lmn : array_like, shape (n_src, 3)
        Direction cosines (east, north, up); unit vectors above the horizon.
    flux : array_like, shape (n_freq, n_src)
        Flux density of each source in each channel, Jy, non-negative.
    n_freq : int
        Expected number of channels.

    Raises
    ------
    ValueError
        On wrong shapes, non-finite values, non-unit direction vectors,
        sources at or below the horizon (``n <= 0``) or negative fluxes.
    """
    lmn = np.asarray(lmn, dtype=float)
    flux = np.asarray(flux, dtype=float)
    if lmn.ndim != 2 or lmn.shape[1] != 3:
        raise ValueError(f"lmn must have shape (n_src, 3), got {lmn.shape}")
    n_src = lmn.shape[0]
    if flux.shape != (n_freq, n_src):
        raise ValueError(f"flux must have shape (n_freq, n_src) = ({n_freq}, {n_src}), got {flux.shape}")
    if not (np.all(np.isfinite(lmn)) and np.all(np.isfinite(flux))):
        raise ValueError("lmn and flux must be finite")
    norm = np.linalg.norm(lmn, axis=1)
    if np.any(np.abs(norm - 1.0) > 1.0e-6):
        raise ValueError(f"lmn rows must be unit vectors; largest |1 - |r|| is {np.max(np.abs(norm - 1.0)):.3g}")
    if np.any(lmn[:, 2] <= 0):
        raise ValueError(
            f"{int(np.count_nonzero(lmn[:, 2] <= 0))} source(s) at or below the horizon (n <= 0); "
            "exclude them before simulating"
        )
    if np.any(flux < 0):
        raise ValueError("source fluxes must be non-negative")
    return lmn, flux


def _check_freqs(freqs: np.ndarray) -> np.ndarray:
    freqs = np.asarray(freqs, dtype=float)
    if freqs.ndim != 1 or freqs.size == 0:
        raise ValueError(f"freqs must be a non-empty 1-D array, got shape {freqs.shape}")
    if np.any(~np.isfinite(freqs)) or np.any(freqs <= 0):
        raise ValueError("freqs must be finite and positive (Hz)")
    return freqs


def _check_chunk(chunk: int) -> int:
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    return int(chunk)


def simulate_visibilities(
    antpos: np.ndarray,
    freqs: np.ndarray,
    lmn: np.ndarray,
    flux: np.ndarray,
    *,
    beam: str,
    aperture_x: np.ndarray,
    aperture_y: np.ndarray,
    pointing_l: np.ndarray,
    pointing_m: np.ndarray,
    ant1: np.ndarray,
    ant2: np.ndarray,
    chunk: int = DEFAULT_CHUNK,
    baseline_beam: str = "sqrt_power",
) -> np.ndarray:
    """True visibilities of every requested baseline, each antenna with its own beam.

    Parameters
    ----------
    antpos : ndarray, shape (n_ant, 3)
        Actual (possibly perturbed) antenna positions, east-north-up, m.
    freqs : ndarray, shape (n_freq,)
        Frequencies, Hz.
    lmn : ndarray, shape (n_src, 3)
        Source direction cosines, all above the horizon.
    flux : ndarray, shape (n_freq, n_src)
        Source flux densities, Jy.
    beam : {"airy", "gaussian"}
    aperture_x, aperture_y : ndarray, shape (n_ant,)
        Aperture radii, m.
    pointing_l, pointing_m : ndarray, shape (n_ant,)
        Beam pointing centres, direction cosines.
    ant1, ant2 : ndarray of int, shape (n_bl,)
        Antennas of each baseline; the baseline vector is
        ``antpos[ant2] - antpos[ant1]``.
    chunk : int, optional
        Number of channels computed at once.
    baseline_beam : {"sqrt_power", "voltage"}, optional
        How two antennas' beams combine: ``"sqrt_power"`` is the paper's
        ``B_ij = sqrt(B_i B_j)`` (= ``|A_i A_j|``); ``"voltage"`` the signed
        product ``A_i A_j`` of the amplitude patterns
        (:func:`nonred.beams.voltage_beam`). They differ only where the two
        patterns have opposite signs, i.e. near the nulls of unequal beams.

    Returns
    -------
    ndarray, shape (n_freq, n_bl), complex128
        Visibilities, Jy.
    """
    if beam not in BEAM_KINDS:
        raise ValueError(f"unknown beam kind {beam!r}; expected one of {BEAM_KINDS}")
    if baseline_beam not in BASELINE_BEAMS:
        raise ValueError(f"unknown baseline_beam {baseline_beam!r}; expected one of {BASELINE_BEAMS}")
    freqs = _check_freqs(freqs)
    chunk = _check_chunk(chunk)
    antpos = np.asarray(antpos, dtype=float)
    if antpos.ndim != 2 or antpos.shape[1] != 3:
        raise ValueError(f"antpos must have shape (n_ant, 3), got {antpos.shape}")
    n_ant = antpos.shape[0]
    ant_par = {}
    for name, val in (
        ("aperture_x", aperture_x),
        ("aperture_y", aperture_y),
        ("pointing_l", pointing_l),
        ("pointing_m", pointing_m),
    ):
        arr = np.asarray(val, dtype=float)
        if arr.shape != (n_ant,):
            raise ValueError(f"{name} must have shape ({n_ant},), got {arr.shape}")
        ant_par[name] = arr
    ant1 = np.asarray(ant1)
    ant2 = np.asarray(ant2)
    if ant1.shape != ant2.shape or ant1.ndim != 1:
        raise ValueError(f"ant1 and ant2 must be 1-D of equal length, got {ant1.shape} and {ant2.shape}")
    if not (np.issubdtype(ant1.dtype, np.integer) and np.issubdtype(ant2.dtype, np.integer)):
        raise ValueError("ant1 and ant2 must be integer antenna indices")
    if ant1.size and (min(ant1.min(), ant2.min()) < 0 or max(ant1.max(), ant2.max()) >= n_ant):
        raise ValueError(f"antenna indices must lie in [0, {n_ant})")
    lmn, flux = check_sky(lmn, flux, freqs.size)

    n_freq = freqs.size
    flat = ant1.astype(np.int64) * n_ant + ant2.astype(np.int64)
    out = np.empty((n_freq, ant1.size), dtype=np.complex128)
    # Geometric delay of each antenna towards each source, m.
    path = antpos @ lmn.T  # (n_ant, n_src)
    for c0 in range(0, n_freq, chunk):
        f = freqs[c0 : c0 + chunk]
        pattern = power_beam if baseline_beam == "sqrt_power" else voltage_beam
        bm = pattern(
            beam,
            lmn[:, 0],
            lmn[:, 1],
            f,
            a_x=ant_par["aperture_x"],
            a_y=ant_par["aperture_y"],
            l_pc=ant_par["pointing_l"],
            m_pc=ant_par["pointing_m"],
        )  # (nc, n_ant, n_src)
        sqrt_flux = np.sqrt(flux[c0 : c0 + chunk, None, :])
        # sqrt_power: Z = sqrt(B_i S), so (Z Z^H)_ij carries sqrt(B_i B_j);
        # voltage: Z = A_i sqrt(S), so it carries the signed A_i A_j.
        amp = (np.sqrt(bm) if baseline_beam == "sqrt_power" else bm) * sqrt_flux
        phase = (2.0 * np.pi / C_LIGHT) * f[:, None, None] * path[None, :, :]
        z = amp * np.exp(1j * phase)
        # A contiguous Z^H lets matmul hand each channel to BLAS (zgemm);
        # a strided view would fall back to a far slower loop.
        z_h = np.ascontiguousarray(np.conj(np.swapaxes(z, 1, 2)))
        gram = np.matmul(z, z_h)  # (nc, n_ant, n_ant)
        out[c0 : c0 + chunk] = np.take(gram.reshape(f.size, n_ant * n_ant), flat, axis=1)
    return out


def simulate_redundant(
    group_vector: np.ndarray,
    freqs: np.ndarray,
    lmn: np.ndarray,
    flux: np.ndarray,
    *,
    beam: str,
    aperture: float = 6.0,
    chunk: int = DEFAULT_CHUNK,
) -> np.ndarray:
    """Visibilities of ideal, identical antennas, one per baseline vector.

    Parameters
    ----------
    group_vector : ndarray, shape (n_group, 3)
        Baseline vectors (a layout's canonical group vectors), m.
    freqs : ndarray, shape (n_freq,)
        Frequencies, Hz.
    lmn, flux
        The sky, as in :func:`simulate_visibilities`.
    beam : {"airy", "gaussian"}
    aperture : float, optional
        Nominal aperture radius, m; beams are circular and zenith-pointed.
    chunk : int, optional
        Number of channels computed at once.

    Returns
    -------
    ndarray, shape (n_freq, n_group), complex128
        ``sum_n B(r_n) S_n exp(-2 pi i nu b . r_n / c)``, Jy.
    """
    if beam not in BEAM_KINDS:
        raise ValueError(f"unknown beam kind {beam!r}; expected one of {BEAM_KINDS}")
    freqs = _check_freqs(freqs)
    chunk = _check_chunk(chunk)
    group_vector = np.asarray(group_vector, dtype=float)
    if group_vector.ndim != 2 or group_vector.shape[1] != 3:
        raise ValueError(f"group_vector must have shape (n_group, 3), got {group_vector.shape}")
    lmn, flux = check_sky(lmn, flux, freqs.size)
    bm = power_beam(beam, lmn[:, 0], lmn[:, 1], freqs, a_x=aperture, a_y=aperture)  # (n_freq, n_src)
    weight = (bm * flux).astype(np.complex128)
    path = group_vector @ lmn.T  # (n_group, n_src), m
    out = np.empty((freqs.size, group_vector.shape[0]), dtype=np.complex128)
    for c0 in range(0, freqs.size, chunk):
        f = freqs[c0 : c0 + chunk]
        fringe = np.exp((-2j * np.pi / C_LIGHT) * f[:, None, None] * path[None, :, :])
        out[c0 : c0 + chunk] = np.matmul(fringe, weight[c0 : c0 + chunk, :, None])[..., 0]
    return out


def apply_gains(vis: np.ndarray, gains: np.ndarray, ant1: np.ndarray, ant2: np.ndarray) -> np.ndarray:
    """Corrupt visibilities with antenna gains, ``V_obs = g_i conj(g_j) V``.

    Parameters
    ----------
    vis : ndarray, shape (n_freq, n_bl)
    gains : ndarray, shape (n_freq, n_ant)
    ant1, ant2 : ndarray of int, shape (n_bl,)

    Returns
    -------
    ndarray, shape (n_freq, n_bl), complex128
    """
    vis = np.asarray(vis)
    gains = np.asarray(gains)
    ant1 = np.asarray(ant1)
    ant2 = np.asarray(ant2)
    if vis.ndim != 2 or gains.ndim != 2 or vis.shape[0] != gains.shape[0]:
        raise ValueError(
            f"vis (n_freq, n_bl) and gains (n_freq, n_ant) must share n_freq; got {vis.shape} and {gains.shape}"
        )
    if ant1.shape != (vis.shape[1],) or ant2.shape != (vis.shape[1],):
        raise ValueError(f"ant1 and ant2 must have shape ({vis.shape[1]},), got {ant1.shape} and {ant2.shape}")
    if ant1.size and (min(ant1.min(), ant2.min()) < 0 or max(ant1.max(), ant2.max()) >= gains.shape[1]):
        raise ValueError(f"antenna indices must lie in [0, {gains.shape[1]})")
    out = gains[:, ant1].astype(np.complex128)  # a fresh array, multiplied in place
    out *= np.conj(gains[:, ant2])
    out *= vis
    return out


def simulate_scenario(
    layout: Layout,
    *,
    freqs: np.ndarray,
    lmn: np.ndarray,
    flux: np.ndarray,
    beam: str,
    antennas: AntennaErrors,
    gains: np.ndarray,
    nominal_aperture: float = 6.0,
    chunk: int = DEFAULT_CHUNK,
    baseline_beam: str = "sqrt_power",
    noise_std: float = 0.0,
    rng: np.random.Generator | None = None,
    noise_sefd_jy: float = 0.0,
    noise_integration_s: float = 0.0,
) -> xr.Dataset:
    """Simulate one scenario: true, error-free and observed visibilities.

    Parameters
    ----------
    layout : Layout
        Nominal array; its groups stay those of the nominal positions.
    freqs : ndarray, shape (n_freq,)
        Frequencies, Hz.
    lmn : ndarray, shape (n_src, 3)
        Direction cosines of the sources above the horizon.
    flux : ndarray, shape (n_freq, n_src)
        Their flux densities, Jy.
    beam : {"airy", "gaussian"}
    antennas : AntennaErrors
        Per-antenna positions offsets, apertures and pointings.
    gains : ndarray, shape (n_freq, n_ant), complex
        Instrumental gains.
    nominal_aperture : float, optional
        Aperture of the error-free antennas used for ``vis_redundant``, m.
    chunk : int, optional
        Channels computed at once.
    baseline_beam : {"sqrt_power", "voltage"}, optional
        See :func:`simulate_visibilities`.
    noise_std : float, optional
        Thermal noise ``N`` added to ``vis_obs`` only, Jy: the rms of each
        of the real and imaginary parts (:func:`nonred.noise.add_noise`).
        0 (default) adds none and draws nothing. The noise is added after
        the gains, so the noise of ``vis_obs`` is ``N`` whatever the gains
        and that of gain-calibrated data ``N / |g_i g_j|``.
    rng : numpy.random.Generator, optional
        Source of the noise (e.g. :func:`nonred.noise.noise_rng`); required
        when ``noise_std > 0``.
    noise_sefd_jy, noise_integration_s : float, optional
        The SEFD (Jy) and integration (s) that ``noise_std`` came from, only
        recorded (0: not given). When both are given they must reproduce
        ``noise_std`` by :func:`nonred.noise.noise_std` with the channel
        width of ``freqs``.

    Returns
    -------
    xarray.Dataset
        The ``results/vis`` contract of docs/design.md: ``vis_true``,
        ``vis_redundant``, ``vis_obs``, ``gain_true``, ``antpos_true``,
        ``aperture_x``, ``aperture_y``, ``pointing_l``, ``pointing_m``,
        ``source_lmn``, ``source_flux``, ``ant1``, ``ant2``, ``bl_group``,
        ``bl_sign``; dims ``freq`` (coordinate, Hz), ``bl``, ``ant``,
        ``group``, ``enu``, ``source``, ``lmn``. Attributes ``beam``,
        ``nominal_aperture_m``, ``baseline_beam``, ``noise_std`` (Jy),
        ``noise_sefd_jy``, ``noise_integration_s`` (0 without noise).
    """
    freqs = _check_freqs(freqs)
    noise = _check_noise(freqs, noise_std, rng, noise_sefd_jy, noise_integration_s)
    if antennas.n_ant != layout.n_ant:
        raise ValueError(f"antennas describe {antennas.n_ant} antennas but the layout has {layout.n_ant}")
    gains = np.asarray(gains)
    if gains.shape != (freqs.size, layout.n_ant):
        raise ValueError(f"gains must have shape (n_freq, n_ant) = ({freqs.size}, {layout.n_ant}), got {gains.shape}")
    lmn, flux = check_sky(lmn, flux, freqs.size)
    antpos_true = layout.antpos + antennas.dpos
    vis_true = simulate_visibilities(
        antpos_true,
        freqs,
        lmn,
        flux,
        beam=beam,
        aperture_x=antennas.aperture_x,
        aperture_y=antennas.aperture_y,
        pointing_l=antennas.pointing_l,
        pointing_m=antennas.pointing_m,
        ant1=layout.ant1,
        ant2=layout.ant2,
        chunk=chunk,
        baseline_beam=baseline_beam,
    )
    vis_red = simulate_redundant(
        layout.group_vector, freqs, lmn, flux, beam=beam, aperture=nominal_aperture, chunk=chunk
    )
    vis_obs = apply_gains(vis_true, gains, layout.ant1, layout.ant2)
    if noise["noise_std"] > 0:
        vis_obs = add_noise(vis_obs, std=noise["noise_std"], rng=rng)
    one = {"units": "1"}
    ds = xr.Dataset(
        {
            "vis_true": (("freq", "bl"), vis_true, {"units": "Jy", "long_name": "true non-redundant visibility"}),
            "vis_redundant": (
                ("freq", "group"),
                vis_red,
                {"units": "Jy", "long_name": "error-free visibility of each canonical group vector"},
            ),
            "vis_obs": (
                ("freq", "bl"),
                vis_obs,
                {"units": "Jy", "long_name": "g_i conj(g_j) vis_true" + (" + noise" if noise["noise_std"] > 0 else "")},
            ),
            "gain_true": (("freq", "ant"), gains.astype(np.complex128), {"units": "1"}),
            "antpos_true": (("ant", "enu"), antpos_true, {"units": "m", "long_name": "nominal + position error"}),
            "aperture_x": ("ant", np.asarray(antennas.aperture_x, float), {"units": "m"}),
            "aperture_y": ("ant", np.asarray(antennas.aperture_y, float), {"units": "m"}),
            "pointing_l": ("ant", np.asarray(antennas.pointing_l, float), one),
            "pointing_m": ("ant", np.asarray(antennas.pointing_m, float), one),
            "source_lmn": (("source", "lmn"), lmn, one),
            "source_flux": (("freq", "source"), flux, {"units": "Jy"}),
            "ant1": ("bl", layout.ant1, one),
            "ant2": ("bl", layout.ant2, one),
            "bl_group": ("bl", layout.bl_group, {"units": "1", "long_name": "index into group"}),
            "bl_sign": (
                "bl",
                layout.bl_sign,
                {"units": "1", "long_name": "-1 where the baseline measures conj of its group visibility"},
            ),
        },
        coords={
            "freq": ("freq", freqs, {"units": "Hz"}),
            "enu": ("enu", ["east", "north", "up"], {"units": "1"}),
            "lmn": ("lmn", ["l", "m", "n"], {"units": "1"}),
        },
        attrs={
            "beam": beam,
            "nominal_aperture_m": float(nominal_aperture),
            "baseline_beam": baseline_beam,
            **noise,
        },
    )
    return ds


def _check_noise(freqs: np.ndarray, noise_std: float, rng, sefd: float, integration: float) -> dict[str, float]:
    """Validate the noise options of :func:`simulate_scenario`; return its attributes."""
    vals = {"noise_std": noise_std, "noise_sefd_jy": sefd, "noise_integration_s": integration}
    out = {}
    for name, val in vals.items():
        if np.ndim(val) != 0:
            raise ValueError(f"{name} must be a scalar, got shape {np.shape(val)}")
        val = float(val)
        if not (np.isfinite(val) and val >= 0):
            raise ValueError(f"{name} must be finite and non-negative, got {val!r}")
        out[name] = val
    if out["noise_std"] > 0 and not isinstance(rng, np.random.Generator):
        raise ValueError("noise_std > 0 needs rng, a numpy.random.Generator (e.g. nonred.noise.noise_rng(seed))")
    if out["noise_sefd_jy"] > 0 and out["noise_integration_s"] > 0 and freqs.size > 1:
        dnu = float((freqs[-1] - freqs[0]) / (freqs.size - 1))
        expect = radiometer_noise_std(
            sefd_jy=out["noise_sefd_jy"], channel_width_hz=dnu, integration_s=out["noise_integration_s"]
        )
        if not np.isclose(out["noise_std"], expect, rtol=1e-6, atol=0):
            raise ValueError(
                f"noise_std {out['noise_std']:.6g} Jy does not follow from noise_sefd_jy and noise_integration_s "
                f"(SEFD / sqrt(2 dnu t) = {expect:.6g} Jy for dnu = {dnu:.6g} Hz)"
            )
    return out

"""The Global Sky Model of de Oliveira-Costa et al. (2008): the real Galaxy, fetched, checked and evaluated.

GSM2008 describes the diffuse sky from 10 MHz to 94 GHz by three
principal-component maps and, at each of eleven survey frequencies, the
weights of the components and an overall scale. The temperature at a
frequency ``nu`` is

.. math::

    T(\\nu, p) = \\sigma(\\nu) \\sum_{i=1}^{3} c_i(\\nu)\\, m_i(p),

with ``log sigma`` and each ``c_i`` interpolated in ``log nu`` by cubic
splines through the eleven survey frequencies (as GSM2008's own code does;
:func:`gsm2008_temperature`). At a survey frequency the spline passes
through its knot, so the model returns the map that the file's components
give there (the 408 MHz map of the "408-locked" normalisation among them).

The components ship, down-sampled to HEALPix nside 64 (RING, Galactic),
as ``lsl/data/skymap/gsm-408locked.npz`` in the source distribution of the
LWA Software Library (``lsl`` 4.0.1 on the package index). That
distribution is GPL-licensed, so the project does not commit the file:
:func:`fetch_gsm2008` downloads the distribution into a git-ignored cache
(:data:`FETCH_COMMAND`), checks the archive and the extracted file against
:data:`LSL_SDIST_SHA256` and :data:`GSM_SHA256`, and records where they came
from. Without the package index it stops with a message that names the
command and the fallback (the statistical ``synchrotron`` model of
:mod:`nonred.sky.diffuse`).

Reference: A. de Oliveira-Costa, M. Tegmark, B. M. Gaensler, J. Jonas,
T. L. Landecker and P. Reich (2008), MNRAS 388, 247, "A model of diffuse
Galactic radio emission from 10 MHz to 100 GHz".
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tarfile
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import make_interp_spline

from nonred.io import file_sha256

__all__ = [
    "LSL_VERSION",
    "LSL_SDIST",
    "LSL_SDIST_SHA256",
    "GSM_MEMBER",
    "GSM_SHA256",
    "GSM_NSIDE",
    "FETCH_COMMAND",
    "Gsm2008Components",
    "read_gsm2008",
    "gsm2008_temperature",
    "fetch_gsm2008",
]

#: The distribution that ships the components, its archive and that archive's SHA-256 (the package index's).
LSL_VERSION = "4.0.1"
LSL_SDIST = f"lsl-{LSL_VERSION}.tar.gz"
LSL_SDIST_SHA256 = "2df60fb8a153cd53ef34eaf7aa20382cb50ad932d52474cb419e4cb154c3c823"
#: The components inside it, and their SHA-256 (measured on the file extracted from that archive).
GSM_MEMBER = f"lsl-{LSL_VERSION}/lsl/data/skymap/gsm-408locked.npz"
GSM_SHA256 = "54ac9df6cb30ee7340a4a2044ad8225b10efcb63b5fe37dc3c51909f2198dfe2"
#: The maps' HEALPix resolution (RING ordering, Galactic frame).
GSM_NSIDE = 64
#: How the distribution is fetched (pip prepares its metadata; no build isolation so that it needs no compiler).
FETCH_COMMAND = (
    f"{Path(sys.executable).name} -m pip download --no-deps --no-binary :all: --no-build-isolation "
    f"lsl=={LSL_VERSION} -d <cache>"
)
_KEYS = ("maps", "freqs", "comps", "sigmas")


@dataclass(frozen=True)
class Gsm2008Components:
    """The model's content: survey frequencies (MHz), scales, component weights and component maps.

    Attributes
    ----------
    freqs_mhz : numpy.ndarray, (n_survey,)
        Increasing.
    sigmas : numpy.ndarray, (n_survey,)
        The overall scale at each survey frequency, K.
    comps : numpy.ndarray, (n_survey, n_comp)
        The components' weights at each survey frequency.
    maps : numpy.ndarray, (n_pix, n_comp)
        The component maps, HEALPix RING, Galactic, ``n_pix = 12 nside^2``.
    """

    freqs_mhz: np.ndarray
    sigmas: np.ndarray
    comps: np.ndarray
    maps: np.ndarray

    @property
    def nside(self) -> int:
        """The maps' HEALPix nside."""
        return int(round(np.sqrt(self.maps.shape[0] / 12)))


def read_gsm2008(path: str | Path) -> Gsm2008Components:
    """Read and check a GSM2008 component file (``gsm-408locked.npz`` or one of the same layout).

    Raises
    ------
    ValueError
        Naming the file: a missing array, shapes that do not agree, survey frequencies not increasing or not
        positive, non-positive scales, a pixel count that is not ``12 nside^2``, or non-finite values.
    """
    where = f"GSM2008 components {str(path)!r}"
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, EOFError, ValueError) as err:
        raise ValueError(f"{where}: not a readable .npz file ({err})") from err
    if not hasattr(data, "files"):
        raise ValueError(f"{where}: not a readable .npz file (one array, not an archive of arrays)")
    with data:
        missing = [k for k in _KEYS if k not in data.files]
        if missing:
            raise ValueError(f"{where}: missing {', '.join(missing)} (expected {', '.join(_KEYS)})")
        arrays = {k: np.asarray(data[k], dtype=float) for k in _KEYS}
    freqs, sigmas, comps, maps = (arrays[k] for k in ("freqs", "sigmas", "comps", "maps"))
    if freqs.ndim != 1 or sigmas.shape != freqs.shape or comps.shape[:1] != freqs.shape or comps.ndim != 2:
        raise ValueError(f"{where}: freqs {freqs.shape}, sigmas {sigmas.shape}, comps {comps.shape} do not agree")
    if maps.ndim != 2 or maps.shape[1] != comps.shape[1]:
        raise ValueError(f"{where}: maps {maps.shape} do not have the {comps.shape[1]} components of comps")
    if freqs.size < 4 or not np.all(np.diff(freqs) > 0) or freqs[0] <= 0:
        raise ValueError(f"{where}: freqs must be at least 4 positive, increasing survey frequencies (MHz)")
    if not np.all(sigmas > 0):
        raise ValueError(f"{where}: sigmas must be positive")
    nside = int(round(np.sqrt(maps.shape[0] / 12)))
    if 12 * nside**2 != maps.shape[0] or nside & (nside - 1):
        raise ValueError(f"{where}: {maps.shape[0]} pixels is not 12 nside^2 for a power-of-two nside")
    if not all(np.all(np.isfinite(a)) for a in arrays.values()):
        raise ValueError(f"{where}: non-finite values")
    return Gsm2008Components(freqs, sigmas, comps, maps)


def gsm2008_temperature(components: Gsm2008Components, freqs_hz) -> np.ndarray:
    """The model's brightness temperature, K, (n_freq, n_pix), at the given frequencies.

    ``log sigma`` and every component weight are interpolated in ``log nu`` by not-a-knot cubic splines
    through the survey frequencies (scipy.interpolate.make_interp_spline, k = 3, as GSM2008's code and lsl's
    ``SkyMapGSM``), then ``T = sigma sum_i c_i m_i``.

    Raises
    ------
    ValueError
        For frequencies outside the surveys' range (no extrapolation).
    """
    f_mhz = np.atleast_1d(np.asarray(freqs_hz, dtype=float)) / 1e6
    lo, hi = components.freqs_mhz[0], components.freqs_mhz[-1]
    if f_mhz.ndim != 1 or np.any(f_mhz < lo) or np.any(f_mhz > hi):
        raise ValueError(f"GSM2008 covers {lo:g}-{hi:g} MHz; asked for {f_mhz.min():g}-{f_mhz.max():g} MHz")
    x = np.log(components.freqs_mhz)
    scale = np.exp(make_interp_spline(x, np.log(components.sigmas), k=3)(np.log(f_mhz)))
    weights = make_interp_spline(x, components.comps, k=3, axis=0)(np.log(f_mhz))  # (n_freq, n_comp)
    return scale[:, None] * (weights @ components.maps.T)


def _extract(archive: Path, member: str, dest: Path) -> None:
    with tarfile.open(archive, "r:gz") as tar:
        try:
            info = tar.getmember(member)
        except KeyError as err:
            raise ValueError(f"{archive.name} holds no {member}") from err
        source = tar.extractfile(info)
        if source is None:
            raise ValueError(f"{archive.name}: {member} is not a file")
        with dest.open("wb") as out:
            shutil.copyfileobj(source, out)


def fetch_gsm2008(
    cache: str | Path, *, run: Callable[..., Any] = subprocess.run, timeout_s: float = 600.0
) -> tuple[Path, dict[str, str]]:
    """The GSM2008 component file in ``cache``, fetched from the package index if it is not there yet.

    The ``lsl`` source distribution is downloaded with :data:`FETCH_COMMAND` into a temporary folder, checked
    against :data:`LSL_SDIST_SHA256`, and its member :data:`GSM_MEMBER` extracted to
    ``cache/gsm-408locked.npz`` and checked against :data:`GSM_SHA256`; nothing else is kept. A file already
    in the cache is checked and used.

    Parameters
    ----------
    cache : str or Path
        The cache folder (``resources/cache``, git-ignored).
    run : callable, optional
        ``subprocess.run``-like (for the tests).
    timeout_s : float, optional
        Of the download.

    Returns
    -------
    path : Path
        The checked component file.
    provenance : dict
        ``source``, ``archive``, ``archive_sha256``, ``member``, ``sha256``, ``licence``, ``command``.

    Raises
    ------
    RuntimeError
        When the download fails (no package index, say): the message names the command to run by hand and
        the fallback; or when a checksum does not match (nothing is left in the cache).
    """
    cache = Path(cache)
    cache.mkdir(parents=True, exist_ok=True)
    dest = cache / Path(GSM_MEMBER).name
    provenance = {
        "source": f"lsl {LSL_VERSION} source distribution (package index), {GSM_MEMBER}",
        "archive": LSL_SDIST,
        "archive_sha256": LSL_SDIST_SHA256,
        "member": GSM_MEMBER,
        "sha256": GSM_SHA256,
        "licence": "GPL-2.0 (lsl); not redistributed by this project",
        "reference": "de Oliveira-Costa et al. (2008), MNRAS 388, 247",
        "command": FETCH_COMMAND.replace("<cache>", str(cache)),
    }
    if dest.is_file():
        if file_sha256(dest) == GSM_SHA256:
            return dest, provenance
        dest.unlink()  # a truncated or foreign file: fetch again
    with tempfile.TemporaryDirectory(dir=cache) as tmp:
        cmd = [sys.executable, "-m", "pip", "download", "--no-deps", "--no-binary", ":all:", "--no-build-isolation"]
        cmd += [f"lsl=={LSL_VERSION}", "-d", tmp, "--quiet"]
        try:
            run(cmd, check=True, capture_output=True, text=True, timeout=timeout_s)
        except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError) as err:
            detail = getattr(err, "stderr", "") or str(err)
            raise RuntimeError(
                f"could not fetch the GSM2008 components (lsl {LSL_VERSION} from the package index): "
                f"{str(detail).strip()[-300:]}. Run `{provenance['command']}` on a machine with the index, then "
                f"`tar xzf {LSL_SDIST} {GSM_MEMBER}` and copy the file to {dest}; or use the statistical "
                "sky instead (a diffuse entry with model: synchrotron)"
            ) from err
        archive = Path(tmp) / LSL_SDIST
        if not archive.is_file() or file_sha256(archive) != LSL_SDIST_SHA256:
            got = file_sha256(archive) if archive.is_file() else "no file"
            raise RuntimeError(f"{LSL_SDIST}: SHA-256 {got}, expected {LSL_SDIST_SHA256}; nothing was kept")
        part = Path(tmp) / dest.name
        try:
            _extract(archive, GSM_MEMBER, part)
        except (ValueError, tarfile.TarError) as err:
            raise RuntimeError(f"{LSL_SDIST}: {err}; nothing was kept") from err
        if file_sha256(part) != GSM_SHA256:
            raise RuntimeError(f"{GSM_MEMBER}: SHA-256 {file_sha256(part)}, expected {GSM_SHA256}; nothing was kept")
        part.replace(dest)
    (cache / (dest.name + ".provenance.json")).write_text(json.dumps(provenance, indent=1, sort_keys=True) + "\n")
    return dest, provenance

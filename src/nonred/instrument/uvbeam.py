"""Measured or simulated beams from a beam FITS file (pyuvdata ``UVBeam``), per antenna.

The file holds an az-za beam (``pixel_coordinate_system = "az_za"``), E-field
or power. From it we keep one real amplitude pattern of the X (east) feed:
for an E-field beam the modulus over the two basis-vector components,
``sqrt(|E_az|^2 + |E_za|^2)``; for a power beam ``sqrt(|P_xx|)``. The sign of
a voltage pattern is therefore not kept (``A >= 0``).

The pattern is interpolated linearly in frequency between the file's
channels and by cubic splines (``scipy.ndimage.map_coordinates``, order 3)
in zenith angle and azimuth, the azimuth periodic. The per-antenna stretch
and rotation of hera_sim's ``PerturbedPolyBeam`` (see :mod:`nonred.instrument.polybeam`)
are applied to the coordinates: a direction at ``(za, az)`` is looked up at
``(za_s, az_s)``, the polar coordinates of
``((X cos a - Y sin a) / xstretch, (X sin a + Y cos a) / ystretch)``,
``X = za cos az``, ``Y = za sin az``, ``za_s`` clipped at ``pi/2``; an
antenna with both stretches 1 is looked up at ``(za, az)`` unchanged.
Azimuth is east through north, ``az = atan2(m, l)``.

As a beam of the pipeline (``beam: uvbeam``, config ``beam.uvbeam_file``)
the file is checked once when the config is read (:func:`check_uvbeam_file`),
each antenna's factor in the simulator is ``|A_i|`` (so ``A_i A_j`` and the
paper's ``sqrt(B_i B_j)`` coincide), the power-spectrum normalisation is the
file beam's own ``Omega_pp = int A^4 dOmega`` (:meth:`UVBeamBeams.omega`,
recorded in the vis file), and the vis file records every antenna's
``beam_xstretch``, ``beam_ystretch``, ``beam_rotation_deg`` with the file's
name and SHA-256 (:meth:`UVBeamBeams.to_dataset_vars`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import scipy.ndimage
import scipy.special

from nonred.instrument.polybeam import direction_angles
from nonred.io import file_sha256

__all__ = ["UVBeamBeams", "read_uvbeam_amplitude", "check_uvbeam_file"]

_PAD = 4  # azimuth cells wrapped onto each side for the periodic spline


def _uniform_step(grid: np.ndarray, name: str) -> float:
    steps = np.diff(grid)
    if grid.size < 4 or not np.allclose(steps, steps[0], rtol=1e-9, atol=0):
        raise ValueError(f"the beam's {name} grid must be uniform with at least 4 points")
    return float(steps[0])


def _read_uvbeam(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str]:
    """:func:`read_uvbeam_amplitude` and the file's ``beam_type``."""
    from pyuvdata import UVBeam  # optional dependency (the "uvdata" extra)

    beam = UVBeam.from_file(str(path))
    if beam.pixel_coordinate_system != "az_za":
        raise ValueError(f"need an az_za beam, got pixel_coordinate_system {beam.pixel_coordinate_system!r}")
    freqs = np.asarray(beam.freq_array, dtype=float).reshape(-1)
    if beam.beam_type == "efield":
        feeds = [str(f).lower() for f in beam.feed_array]
        feed = next((i for i, f in enumerate(feeds) if f in ("x", "e")), None)
        if feed is None:
            raise ValueError(f"the beam has no X/east feed, only {feeds}")
        amp = np.sqrt(np.sum(np.abs(beam.data_array[:, feed]) ** 2, axis=0))
    elif beam.beam_type == "power":
        pols = [int(p) for p in np.asarray(beam.polarization_array)]
        pol = next((i for i, p in enumerate(pols) if p in (-5, 1)), None)  # xx or pI
        if pol is None:
            raise ValueError(f"the power beam has no xx polarisation, only {pols}")
        amp = np.sqrt(np.abs(beam.data_array[0, pol]))
    else:
        raise ValueError(f"unknown beam_type {beam.beam_type!r}")
    order = np.argsort(freqs)
    za, az = np.asarray(beam.axis2_array, dtype=float), np.asarray(beam.axis1_array, dtype=float)
    return freqs[order], za, az, np.asarray(amp[order], dtype=float), str(beam.beam_type)


def read_uvbeam_amplitude(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Read the X-feed amplitude pattern from a beam file.

    Parameters
    ----------
    path : str or Path
        A file pyuvdata's ``UVBeam.from_file`` reads (e.g. beamfits), az-za pixels.

    Returns
    -------
    freqs : ndarray, shape (n_freq,)
        Hz, increasing.
    za : ndarray, shape (n_za,)
        rad, uniform, from 0.
    az : ndarray, shape (n_az,)
        rad, uniform.
    amplitude : ndarray, shape (n_freq, n_za, n_az)
        Voltage amplitude of the X feed.
    """
    return _read_uvbeam(path)[:4]


@dataclass(frozen=True, eq=False)
class UVBeamBeams:
    """Per-antenna beams interpolated from one tabulated amplitude pattern.

    Parameters
    ----------
    freq_grid : ndarray, shape (n_f,)
        Channels of the pattern, Hz, increasing.
    za_grid : ndarray, shape (n_za,)
        Zenith angles of the pattern, rad, uniform, starting at 0 and reaching pi/2.
    az_grid : ndarray, shape (n_az,)
        Azimuths, rad, uniform, covering the full circle (``n_az * step = 2 pi``).
    amplitude : ndarray, shape (n_f, n_za, n_az)
        Voltage amplitude.
    xstretch, ystretch, rotation_deg : ndarray, shape (n_ant,)
        hera_sim ``PerturbedPolyBeam`` stretch factors and rotation (deg).
    source, sha256, beam_type : str, optional
        The file the pattern came from (as given), its SHA-256 and its
        ``beam_type`` (``efield`` or ``power``); recorded, not used.
    """

    freq_grid: np.ndarray
    za_grid: np.ndarray
    az_grid: np.ndarray
    amplitude: np.ndarray
    xstretch: np.ndarray
    ystretch: np.ndarray
    rotation_deg: np.ndarray
    source: str = ""
    sha256: str = ""
    beam_type: str = ""

    def __post_init__(self) -> None:
        f, za, az = (np.asarray(getattr(self, k), dtype=float) for k in ("freq_grid", "za_grid", "az_grid"))
        amp = np.asarray(self.amplitude, dtype=float)
        if amp.shape != (f.size, za.size, az.size):
            raise ValueError(
                f"amplitude must have shape (n_f, n_za, n_az) = {(f.size, za.size, az.size)}, got {amp.shape}"
            )
        if f.size > 1 and np.any(np.diff(f) <= 0):
            raise ValueError("freq_grid must increase")
        _uniform_step(za, "zenith-angle")
        daz = _uniform_step(az, "azimuth")
        if abs(za[0]) > 1e-12 or za[-1] < np.pi / 2 - 1e-9:
            raise ValueError("the zenith-angle grid must run from 0 to at least pi/2")
        if abs(az.size * daz - 2 * np.pi) > 1e-6:
            raise ValueError("the azimuth grid must cover the full circle once (last point one step before 2 pi)")
        ant = [np.asarray(getattr(self, k), dtype=float) for k in ("xstretch", "ystretch", "rotation_deg")]
        if any(a.ndim != 1 or a.shape != ant[0].shape for a in ant) or ant[0].size < 1:
            raise ValueError("xstretch, ystretch, rotation_deg must be 1-D of one length n_ant >= 1")
        if np.any(ant[0] <= 0) or np.any(ant[1] <= 0):
            raise ValueError("stretches must be positive")
        for k, v in zip(("freq_grid", "za_grid", "az_grid", "amplitude"), (f, za, az, amp)):
            object.__setattr__(self, k, v)
        for k, v in zip(("xstretch", "ystretch", "rotation_deg"), ant):
            object.__setattr__(self, k, v)

    @property
    def n_ant(self) -> int:
        """Number of antennas."""
        return int(self.xstretch.size)

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        *,
        n_ant: int,
        xstretch: np.ndarray | None = None,
        ystretch: np.ndarray | None = None,
        rotation_deg: np.ndarray | None = None,
    ) -> UVBeamBeams:
        """Read a beam file (see :func:`read_uvbeam_amplitude`); perturbations default to none."""
        freqs, za, az, amp, beam_type = _read_uvbeam(path)
        ones = np.ones(n_ant)
        return cls(
            freqs,
            za,
            az,
            amp,
            ones if xstretch is None else xstretch,
            ones if ystretch is None else ystretch,
            np.zeros(n_ant) if rotation_deg is None else rotation_deg,
            source=str(path),
            sha256=file_sha256(path),
            beam_type=beam_type,
        )

    def with_perturbations(self, xstretch: np.ndarray, ystretch: np.ndarray, rotation_deg: np.ndarray) -> UVBeamBeams:
        """The same pattern with other per-antenna stretches and rotations (their length sets ``n_ant``)."""
        return UVBeamBeams(
            self.freq_grid,
            self.za_grid,
            self.az_grid,
            self.amplitude,
            xstretch,
            ystretch,
            rotation_deg,
            source=self.source,
            sha256=self.sha256,
            beam_type=self.beam_type,
        )

    def nominal(self, n_ant: int = 1) -> UVBeamBeams:
        """``n_ant`` antennas with the file's pattern unperturbed."""
        return self.with_perturbations(np.ones(n_ant), np.ones(n_ant), np.zeros(n_ant))

    def omega(self, freqs: np.ndarray, power: int = 2, *, n_za: int = 1024) -> np.ndarray:
        """``int A^power dOmega`` of the unperturbed pattern over the upper hemisphere, sr.

        ``power = 2`` is the beam solid angle ``Omega_p`` of the power beam
        ``B = A^2``, ``power = 4`` the ``Omega_pp`` of the power-spectrum
        normalisation. The interpolated pattern (:meth:`voltage`) is
        integrated by Gauss-Legendre quadrature in the zenith angle
        (``n_za`` nodes on ``[0, pi/2]``, weight ``sin(za)``) and by the
        trapezoidal rule in azimuth on twice the file's azimuth grid (exact
        for a periodic band-limited integrand). For a file sampling the poly
        beam every 0.5 deg in zenith angle and 2 deg in azimuth this reproduces
        :func:`nonred.instrument.polybeam.poly_omega_p` to 2e-5 and
        :func:`nonred.instrument.polybeam.poly_omega_pp` to 1e-4 relative (measured 1.8e-5
        and 9.3e-5 at 140-160 MHz; tests).

        Parameters
        ----------
        freqs : array_like, shape (n_freq,)
            Hz, within the file's band.
        power : int, optional
        n_za : int, optional

        Returns
        -------
        ndarray, shape (n_freq,)
        """
        freqs = np.atleast_1d(np.asarray(freqs, dtype=float))
        nodes, weights = _legendre(int(n_za))
        za = (nodes + 1.0) * (np.pi / 4.0)
        w_za = weights * (np.pi / 4.0) * np.sin(za)
        n_az = 2 * self.az_grid.size
        az = np.arange(n_az) * (2.0 * np.pi / n_az)
        zz, aa = np.meshgrid(za, az, indexing="ij")
        l, m = (np.sin(zz) * np.cos(aa)).ravel(), (np.sin(zz) * np.sin(aa)).ravel()
        one = self.nominal(1)
        out = np.empty(freqs.size)
        for i, f in enumerate(freqs):
            a = one.voltage(l, m, f)[0, 0].reshape(za.size, n_az)
            out[i] = (2.0 * np.pi / n_az) * float(np.sum(w_za[:, None] * a**power))
        return out

    def to_dataset_vars(self) -> dict[str, Any]:
        """The per-antenna parameters and the file, as vis-file variables and attributes (hera_sim's names).

        Returns
        -------
        dict
            ``"data_vars"``: ``beam_xstretch``, ``beam_ystretch``,
            ``beam_rotation_deg`` (``ant``) as ``{name: (dims, array)}``;
            ``"attrs"``: ``beam_file`` (the path as given), ``beam_file_sha256``,
            ``beam_file_type`` (``efield`` or ``power``).
        """
        data_vars = {
            "beam_xstretch": (("ant",), np.array(self.xstretch)),
            "beam_ystretch": (("ant",), np.array(self.ystretch)),
            "beam_rotation_deg": (("ant",), np.array(self.rotation_deg)),
        }
        attrs = {"beam_file": self.source, "beam_file_sha256": self.sha256, "beam_file_type": self.beam_type}
        return {"data_vars": data_vars, "attrs": attrs}

    def _stretched(self, l: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(za_s, az_s)`` per antenna, shape (n_ant, n_src)."""
        za, az = direction_angles(l, m)
        za_s = np.broadcast_to(za, (self.n_ant, za.size)).copy()
        az_s = np.broadcast_to(az, (self.n_ant, za.size)).copy()
        idx = np.flatnonzero((self.xstretch != 1.0) | (self.ystretch != 1.0))
        if idx.size:
            a = np.radians(self.rotation_deg[idx])[:, None]
            x, y = za * np.cos(az), za * np.sin(az)
            xs = (x * np.cos(a) - y * np.sin(a)) / self.xstretch[idx, None]
            ys = (x * np.sin(a) + y * np.cos(a)) / self.ystretch[idx, None]
            za_s[idx] = np.minimum(np.hypot(xs, ys), np.pi / 2)
            az_s[idx] = np.arctan2(ys, xs)
        return za_s, az_s

    def _planes(self, freqs: np.ndarray) -> np.ndarray:
        """The pattern linearly interpolated to ``freqs``, azimuth padded periodically: (n_freq, n_za, n_az + 2 pad)."""
        fg = self.freq_grid
        if np.any(freqs < fg[0] * (1 - 1e-12)) or np.any(freqs > fg[-1] * (1 + 1e-12)):
            raise ValueError(f"frequencies must lie within the beam file's {fg[0] / 1e6:.3f}-{fg[-1] / 1e6:.3f} MHz")
        if fg.size == 1:
            planes = np.repeat(self.amplitude, freqs.size, axis=0)
        else:
            j = np.clip(np.searchsorted(fg, freqs) - 1, 0, fg.size - 2)
            t = np.clip((freqs - fg[j]) / (fg[j + 1] - fg[j]), 0.0, 1.0)[:, None, None]
            planes = (1 - t) * self.amplitude[j] + t * self.amplitude[j + 1]
        return np.concatenate([planes[..., -_PAD:], planes, planes[..., :_PAD]], axis=-1)

    def voltage(self, l: np.ndarray, m: np.ndarray, freqs: np.ndarray) -> np.ndarray:
        """Voltage amplitude of every antenna towards every source.

        Parameters
        ----------
        l, m : ndarray, shape (n_src,)
            Direction cosines (east, north).
        freqs : ndarray, shape (n_freq,)
            Hz, within the file's band.

        Returns
        -------
        ndarray, shape (n_freq, n_ant, n_src), float64
        """
        l, m = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (l, m))
        freqs = np.atleast_1d(np.asarray(freqs, dtype=float))
        if l.ndim != 1 or l.shape != m.shape or freqs.ndim != 1:
            raise ValueError(f"l, m must be 1-D of one length and freqs 1-D; got {l.shape}, {m.shape}, {freqs.shape}")
        za_s, az_s = self._stretched(l, m)
        dza = self.za_grid[1] - self.za_grid[0]
        daz = self.az_grid[1] - self.az_grid[0]
        i_za = (za_s - self.za_grid[0]) / dza
        i_az = np.mod(az_s - self.az_grid[0], 2 * np.pi) / daz + _PAD
        coords = np.stack([i_za.ravel(), i_az.ravel()])
        out = np.empty((freqs.size, self.n_ant, l.size))
        for f, plane in enumerate(self._planes(freqs)):
            out[f] = scipy.ndimage.map_coordinates(plane, coords, order=3, mode="nearest").reshape(za_s.shape)
        return out


@cache
def _legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    return scipy.special.roots_legendre(n)


def check_uvbeam_file(path: str | Path, freqs: np.ndarray) -> UVBeamBeams:
    """Read a beam file as the pipeline will and check that it covers the band.

    Parameters
    ----------
    path : str or Path
        The file (config ``beam.uvbeam_file``).
    freqs : ndarray
        The channels to be simulated, Hz.

    Returns
    -------
    UVBeamBeams
        One unperturbed antenna.

    Raises
    ------
    ValueError
        Saying what is wrong: no such file, pyuvdata missing, not readable
        by ``UVBeam`` (the reader's own message), not an az-za beam with an X
        feed on the grids :class:`UVBeamBeams` needs, or channels outside the
        file's band.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no such file: {str(path)!r}")
    try:
        import pyuvdata  # noqa: F401
    except ImportError as err:  # pragma: no cover - the package is in the environment
        raise ValueError(f"reading {str(path)!r} needs pyuvdata (pip install 'nonred[uvdata]')") from err
    try:
        beams = UVBeamBeams.from_file(path, n_ant=1)
    except Exception as err:  # noqa: BLE001 - pyuvdata/astropy raise many kinds for a bad file
        raise ValueError(
            f"{str(path)!r} is not a beam file pyuvdata's UVBeam can use here: {type(err).__name__}: {err}"
        ) from err
    freqs = np.atleast_1d(np.asarray(freqs, dtype=float))
    fg = beams.freq_grid
    if np.any(freqs < fg[0] * (1 - 1e-12)) or np.any(freqs > fg[-1] * (1 + 1e-12)):
        raise ValueError(
            f"{str(path)!r} covers {fg[0] / 1e6:.3f}-{fg[-1] / 1e6:.3f} MHz, not the simulated "
            f"{freqs.min() / 1e6:.3f}-{freqs.max() / 1e6:.3f} MHz"
        )
    return beams

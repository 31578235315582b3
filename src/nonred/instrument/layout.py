"""Array layouts, baselines, redundant groups and baseline-length cutoffs.

The HERA core is a hexagon of side ``hex_num`` antennas with one edge row
removed and its three sectors shifted against each other by a third of a
lattice vector, so that their sub-lattices interleave and the number of
distinct baseline vectors almost triples (Dillon & Parsons 2016; Orosz et
al. 2019, Fig. 1). For ``hex_num = 11`` this gives the 320-antenna core.

Redundancy is always decided on the *nominal* positions built here.
Positions are east-north-up metres.

The logcal ("logarithmic") linearisation of redundant calibration is used
here for two things that depend only on the layout: the rank test that
finds the smallest calibratable baseline-length cutoff, and the
thermal-noise gain covariance ``(A^T A)^-1`` of Orosz et al. (2019),
Table 2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import xarray as xr

__all__ = [
    "Layout",
    "hex_core",
    "hex_sectors",
    "build_layout",
    "layout_to_dataset",
    "layout_from_dataset",
    "cutoff_group_mask",
    "logcal_schur",
    "degeneracy_rank_ok",
    "minimum_cutoff",
    "thermal_gain_error",
]

#: Relative tolerance (in units of the separation) used to decide that two
#: baseline vectors are equal, and to keep baselines that lie exactly on a
#: cutoff.
GROUP_TOL = 1.0e-6


@dataclass(frozen=True)
class Layout:
    """Nominal antenna positions and their redundant baseline groups.

    Attributes
    ----------
    antpos : ndarray, shape (n_ant, 3)
        Nominal east-north-up positions, m.
    sep : float
        Shortest antenna separation of the lattice, m.
    ant1, ant2 : ndarray of int, shape (n_bl,)
        Antenna indices of each baseline, ``ant1 < ant2`` in array order.
    bl_group : ndarray of int, shape (n_bl,)
        Index of the redundant group of each baseline.
    bl_sign : ndarray of int, shape (n_bl,)
        +1 where ``antpos[ant2] - antpos[ant1]`` equals the group's canonical
        vector, -1 where it equals its negative (then the baseline measures
        the complex conjugate of the group's visibility).
    group_vector : ndarray, shape (n_group, 3)
        Canonical vector of each group (mean over its members, oriented), m.
    group_count : ndarray of int, shape (n_group,)
        Number of baselines in each group.
    """

    antpos: np.ndarray
    sep: float
    ant1: np.ndarray
    ant2: np.ndarray
    bl_group: np.ndarray
    bl_sign: np.ndarray
    group_vector: np.ndarray
    group_count: np.ndarray

    @property
    def n_ant(self) -> int:
        """Number of antennas."""
        return int(self.antpos.shape[0])

    @property
    def n_bl(self) -> int:
        """Number of baselines (antenna pairs)."""
        return int(self.ant1.size)

    @property
    def n_group(self) -> int:
        """Number of unique (redundant) baselines."""
        return int(self.group_count.size)

    @property
    def group_length(self) -> np.ndarray:
        """Length of each group's vector, m."""
        return np.linalg.norm(self.group_vector, axis=1)

    @property
    def bl_length(self) -> np.ndarray:
        """Length of each baseline (that of its group), m."""
        return self.group_length[self.bl_group]

    @property
    def bl_vector(self) -> np.ndarray:
        """Nominal vector ``x[ant2] - x[ant1]`` of each baseline, m."""
        return self.antpos[self.ant2] - self.antpos[self.ant1]


def _hex_grid(hex_num: int, sep: float, split: bool) -> tuple[np.ndarray, np.ndarray]:
    """Positions and sector labels (0 unshifted, 1 east, 2 north-west)."""
    if hex_num < 2:
        raise ValueError(f"hex_num must be at least 2, got {hex_num}")
    if not sep > 0:
        raise ValueError(f"sep must be positive, got {sep}")
    rows = range(-hex_num + 1 + int(split), hex_num)
    pos = []
    for row in rows:
        ncol = 2 * hex_num - abs(row) - 1
        x = sep * (np.arange(ncol) - (ncol - 1) / 2.0)
        y = np.full(ncol, row * sep * np.sqrt(3.0) / 2.0)
        pos.append(np.column_stack([x, y, np.zeros(ncol)]))
    antpos = np.concatenate(pos)
    sector = np.zeros(antpos.shape[0], dtype=np.int64)
    if split:
        up_right = sep * np.array([0.5, np.sqrt(3.0) / 2.0, 0.0])
        up_left = sep * np.array([-0.5, np.sqrt(3.0) / 2.0, 0.0])
        theta = np.arctan2(antpos[:, 1], antpos[:, 0])
        centre = (antpos[:, 0] == 0.0) & (antpos[:, 1] == 0.0)
        east = ~centre & (theta > -np.pi / 3) & (theta < np.pi / 3)
        north_west = ~centre & (theta >= np.pi / 3) & (theta < np.pi)
        # A third of a lattice step moves each sector onto its own
        # sub-lattice of the triangular grid.
        antpos[east] += (up_right + up_left) / 3.0
        antpos[north_west] += up_left - (up_right + up_left) / 3.0
        sector[east] = 1
        sector[north_west] = 2
    return antpos, sector


def hex_core(hex_num: int, sep: float, *, split: bool = True) -> np.ndarray:
    """Positions of a (split) hexagonal core.

    Parameters
    ----------
    hex_num : int
        Number of antennas along one side of the hexagon (11 for HERA).
    sep : float
        Lattice spacing, m (14.6 for HERA).
    split : bool, optional
        Remove the southernmost row and shift two of the three sectors by a
        third of a lattice step so that the sectors interleave, as in
        HERA's design. Without it the full hexagon of ``3 N^2 - 3 N + 1``
        antennas is returned.

    Returns
    -------
    ndarray, shape (n_ant, 3)
        East-north-up positions, m, ordered row by row from south to
        north and west to east, so that most baselines ``x[j] - x[i]``
        (``i < j``) point north like their group's canonical vector.
        ``3 N^2 - 4 N + 1`` antennas when split.
    """
    return _hex_grid(hex_num, sep, split)[0]


def hex_sectors(hex_num: int, *, split: bool = True) -> np.ndarray:
    """Sector of each antenna of :func:`hex_core` (0 unshifted, 1 east, 2 north-west)."""
    return _hex_grid(hex_num, 1.0, split)[1]


def _group_baselines(
    antpos: np.ndarray, sep: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pair every two antennas once and group the pairs by vector."""
    ant1, ant2 = np.triu_indices(antpos.shape[0], k=1)
    vec = antpos[ant2] - antpos[ant1]
    # Quantise on a grid far finer than any real difference between
    # distinct vectors but far coarser than round-off.
    key = np.round(vec / (sep * GROUP_TOL * 100.0)).astype(np.int64)
    # Canonical orientation: north component positive; east positive on
    # the east-west line (and up positive for a purely vertical vector).
    flip = (key[:, 1] < 0) | ((key[:, 1] == 0) & (key[:, 0] < 0))
    flip |= (key[:, 1] == 0) & (key[:, 0] == 0) & (key[:, 2] < 0)
    key[flip] *= -1
    sign = np.where(flip, -1, 1)
    _, inverse, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    oriented = vec * sign[:, None]
    gvec = np.zeros((count.size, 3))
    np.add.at(gvec, inverse, oriented)
    gvec /= count[:, None]
    spread = np.linalg.norm(oriented - gvec[inverse], axis=1).max()
    if spread > sep * GROUP_TOL:
        raise ValueError(
            f"baselines of one group differ by {spread:.3g} m, more than the grouping tolerance {sep * GROUP_TOL:.3g} m"
        )
    # Order groups by length, then by angle, so index 0 is the shortest.
    length = np.linalg.norm(gvec, axis=1)
    angle = np.arctan2(gvec[:, 1], gvec[:, 0])
    order = np.lexsort((np.round(angle, 9), np.round(length / sep, 9)))
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return ant1, ant2, rank[inverse], sign, gvec[order], count[order]


def build_layout(hex_num: int, sep: float, *, split: bool = True, antpos: np.ndarray | None = None) -> Layout:
    """Build a layout and its redundant groups.

    Parameters
    ----------
    hex_num : int
        Hexagon side (ignored when ``antpos`` is given).
    sep : float
        Lattice spacing, m; also the unit of baseline-length cutoffs.
    split : bool, optional
        Split the core into three sectors (HERA's design).
    antpos : ndarray, shape (n_ant, 3), optional
        Explicit nominal positions, m, instead of a hexagon.

    Returns
    -------
    Layout
    """
    pos = hex_core(hex_num, sep, split=split) if antpos is None else np.asarray(antpos, float)
    ant1, ant2, group, sign, gvec, count = _group_baselines(pos, sep)
    return Layout(
        antpos=pos,
        sep=float(sep),
        ant1=ant1.astype(np.int64),
        ant2=ant2.astype(np.int64),
        bl_group=group.astype(np.int64),
        bl_sign=sign.astype(np.int64),
        group_vector=gvec,
        group_count=count.astype(np.int64),
    )


def layout_to_dataset(layout: Layout, *, sector: np.ndarray | None = None) -> xr.Dataset:
    """Express a layout as the ``results/layout/{array}.nc`` dataset.

    Parameters
    ----------
    layout : Layout
    sector : ndarray of int, shape (n_ant,), optional
        Sector of each antenna (:func:`hex_sectors`), stored as ``sector``.
    """
    ds = xr.Dataset(
        {
            "antpos": (("ant", "enu"), layout.antpos, {"units": "m", "long_name": "nominal position"}),
            "ant1": ("bl", layout.ant1, {"units": "1"}),
            "ant2": ("bl", layout.ant2, {"units": "1"}),
            "bl_group": ("bl", layout.bl_group, {"units": "1", "long_name": "index into group"}),
            "bl_sign": (
                "bl",
                layout.bl_sign,
                {"units": "1", "long_name": "+1 if x[ant2]-x[ant1] is the group vector, -1 if its negative"},
            ),
            "bl_length": ("bl", layout.bl_length, {"units": "m"}),
            "group_vector": (("group", "enu"), layout.group_vector, {"units": "m"}),
            "group_length": ("group", layout.group_length, {"units": "m"}),
            "group_count": ("group", layout.group_count, {"units": "1"}),
        },
        coords={"enu": ("enu", ["east", "north", "up"], {"units": "1"})},
        attrs={"sep": layout.sep, "sep_units": "m"},
    )
    if sector is not None:
        ds["sector"] = (
            "ant",
            np.asarray(sector, np.int64),
            {"units": "1", "long_name": "0 unshifted, 1 east, 2 north-west"},
        )
    return ds


def layout_from_dataset(ds: xr.Dataset) -> Layout:
    """Rebuild a :class:`Layout` from its dataset (inverse of :func:`layout_to_dataset`)."""
    return Layout(
        antpos=np.asarray(ds["antpos"].values, float),
        sep=float(ds.attrs["sep"]),
        ant1=np.asarray(ds["ant1"].values, np.int64),
        ant2=np.asarray(ds["ant2"].values, np.int64),
        bl_group=np.asarray(ds["bl_group"].values, np.int64),
        bl_sign=np.asarray(ds["bl_sign"].values, np.int64),
        group_vector=np.asarray(ds["group_vector"].values, float),
        group_count=np.asarray(ds["group_count"].values, np.int64),
    )


def cutoff_group_mask(layout: Layout, cutoff: float | None) -> np.ndarray:
    """Groups kept by a baseline-length cutoff.

    Parameters
    ----------
    layout : Layout
    cutoff : float or None
        Largest kept length in units of ``layout.sep`` (inclusive, within
        ``GROUP_TOL``); ``None`` keeps every group.

    Returns
    -------
    ndarray of bool, shape (n_group,)
    """
    if cutoff is None:
        return np.ones(layout.n_group, dtype=bool)
    if not cutoff > 0:
        raise ValueError(f"a cutoff must be positive, got {cutoff}")
    return layout.group_length <= (cutoff + GROUP_TOL) * layout.sep


def logcal_schur(layout: Layout, group_mask: np.ndarray, *, phase: bool) -> np.ndarray:
    """Gain block of the logcal normal matrix with the group unknowns eliminated.

    The logcal amplitude system is ``ln|V_ij| = eta_i + eta_j + ln|V_g|``
    and the phase system ``arg V_ij = phi_i - phi_j + s psi_g`` (``s`` the
    baseline's ``bl_sign``). Writing
    ``A = [P | G]`` (antenna and group columns), ``G^T G`` is diagonal, so
    the Schur complement ``S = P^T P - P^T G (G^T G)^-1 G^T P`` is an
    ``n_ant x n_ant`` matrix whose pseudo-inverse is the gain block of
    ``(A^T A)^-1`` with the degenerate directions removed, and
    ``rank(A) = n_groups_used + rank(S)``.

    Parameters
    ----------
    layout : Layout
    group_mask : ndarray of bool, shape (n_group,)
        Groups whose baselines enter the system.
    phase : bool
        Phase system (``-1`` on ``ant2``) instead of the amplitude one.

    Returns
    -------
    ndarray, shape (n_ant, n_ant)
    """
    bl = np.flatnonzero(group_mask[layout.bl_group])
    nb = bl.size
    rows = np.arange(nb)
    s2 = -1.0 if phase else 1.0
    p = sp.csr_matrix(
        (np.r_[np.ones(nb), np.full(nb, s2)], (np.r_[rows, rows], np.r_[layout.ant1[bl], layout.ant2[bl]])),
        shape=(nb, layout.n_ant),
    )
    # A baseline measuring the conjugate of its group (bl_sign = -1) enters
    # the phase system with -psi_g; its amplitude equation is unchanged.
    gval = layout.bl_sign[bl].astype(float) if phase else np.ones(nb)
    g = sp.csr_matrix((gval, (rows, layout.bl_group[bl])), shape=(nb, layout.n_group))
    count = np.bincount(layout.bl_group[bl], minlength=layout.n_group).astype(float)
    inv_count = np.divide(1.0, count, out=np.zeros_like(count), where=count > 0)
    pg = (p.T @ g).toarray()
    return (p.T @ p).toarray() - (pg * inv_count) @ pg.T


def _rank(matrix: np.ndarray, *, rtol: float = 1.0e-9) -> int:
    eig = np.linalg.eigvalsh(matrix)
    return int(np.count_nonzero(eig > rtol * max(eig.max(), 1.0)))


def degeneracy_rank_ok(layout: Layout, group_mask: np.ndarray) -> bool:
    """Whether a set of groups leaves only the four degeneracies of redcal.

    The amplitude system must have exactly one null direction (overall
    amplitude) and the phase system exactly three (overall phase and the
    two phase gradients). Antennas on no selected baseline make the
    systems more degenerate, so they fail the test too.
    """
    if not group_mask.any():
        return False
    n = layout.n_ant
    return (
        _rank(logcal_schur(layout, group_mask, phase=False)) == n - 1
        and _rank(logcal_schur(layout, group_mask, phase=True)) == n - 3
    )


def minimum_cutoff(layout: Layout) -> float:
    """Smallest baseline-length cutoff (units of ``sep``) that is calibratable.

    Groups are admitted by length shell (every group of one length comes in
    together, as any cutoff would admit them); the answer is the shortest
    shell length at which :func:`degeneracy_rank_ok` holds. Adding groups
    never lowers the rank, so a bisection over the shells suffices.

    Raises
    ------
    ValueError
        If even the full array has more than four degeneracies.
    """
    shells = np.unique(np.round(layout.group_length / layout.sep, 9))
    if not degeneracy_rank_ok(layout, cutoff_group_mask(layout, float(shells[-1]))):
        raise ValueError("the array is not redundantly calibratable even with every baseline")
    lo, hi = -1, shells.size - 1  # shells[hi] works; shells[lo] (if any) does not
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if degeneracy_rank_ok(layout, cutoff_group_mask(layout, float(shells[mid]))):
            hi = mid
        else:
            lo = mid
    return float(shells[hi])


def thermal_gain_error(layout: Layout, group_mask: np.ndarray) -> float:
    """Median thermal-noise gain-amplitude error, in units of visibility N/S.

    Following Orosz et al. (2019, Table 2) and Dillon & Parsons (2016): for
    visibilities of equal signal-to-noise, the logcal amplitude covariance
    is ``(A^T A)^-1 (N/S)^2``; the error of antenna ``i`` is the square
    root of its diagonal element, with the overall-amplitude degeneracy
    projected out (pseudo-inverse of the Schur complement). The median is
    over antennas.
    """
    if not degeneracy_rank_ok(layout, group_mask):
        raise ValueError("the selected baselines leave degeneracies beyond the four of redundant calibration")
    schur = logcal_schur(layout, group_mask, phase=False)
    # The only null direction is the overall amplitude u = 1/sqrt(n); the
    # pseudo-inverse is inv(S + u u^T) - u u^T, better conditioned than an
    # SVD threshold.
    n = layout.n_ant
    uu = np.full((n, n), 1.0 / n)
    cov = np.linalg.inv(schur + uu) - uu
    return float(np.median(np.sqrt(np.clip(np.diag(cov), 0.0, None))))

"""The HERA split core, its redundant groups and Table 2 (Orosz et al. 2019)."""

import numpy as np
import pytest

from nonred.instrument.layout import (
    GROUP_TOL,
    build_layout,
    cutoff_group_mask,
    degeneracy_rank_ok,
    hex_core,
    hex_sectors,
    layout_from_dataset,
    layout_to_dataset,
    minimum_cutoff,
    thermal_gain_error,
)

SEP = 14.6


@pytest.fixture(scope="module")
def hera(hera_layout):
    return hera_layout


def test_antenna_counts():
    for n in (3, 4, 7, 11):
        assert hex_core(n, SEP, split=False).shape == (3 * n * n - 3 * n + 1, 3)
        assert hex_core(n, SEP, split=True).shape == (3 * n * n - 4 * n + 1, 3)


def test_hera_core_counts(hera):
    assert hera.n_ant == 320
    assert hera.n_bl == 51_040
    assert hera.n_group == 1_501
    assert hera.group_count.sum() == 51_040


def test_sectors_are_shifted_by_a_third_of_a_step():
    pos, sector = hex_core(11, SEP), hex_sectors(11)
    assert np.bincount(sector).tolist() == [110, 100, 110]
    # Unshifted antennas sit on the lattice, the others a third of the
    # way along (up_right + up_left)/3 = (0, sep/sqrt(3)) or its images.
    nearest = np.linalg.norm(pos[:, None, :2] - pos[None, :, :2], axis=-1)
    np.fill_diagonal(nearest, np.inf)
    np.testing.assert_allclose(nearest.min(axis=1), SEP, rtol=1e-12)
    assert np.allclose(pos[:, 2], 0.0)


def test_baseline_vectors_match_groups(hera):
    vec = hera.bl_vector * hera.bl_sign[:, None]
    np.testing.assert_allclose(vec, hera.group_vector[hera.bl_group], atol=SEP * GROUP_TOL)
    # b and -b share a group: no two groups are negatives of each other.
    g = np.round(hera.group_vector / SEP, 6)
    keys = {tuple(v) for v in g}
    assert not any(tuple(-v) in keys for v in g)
    # canonical orientation: north component >= 0
    assert (hera.group_vector[:, 1] >= -1e-9).all()


def test_groups_sorted_by_length(hera):
    assert np.all(np.diff(hera.group_length) >= -1e-9)
    np.testing.assert_allclose(hera.group_length[:3], SEP)


# Table 2 of the paper: cutoff -> (baselines, unique baselines, thermal gain error)
TABLE2 = {
    3: (4_595, 45, 0.183),
    6: (14_362, 189, 0.107),
    9: (27_105, 435, 0.079),
    12: (39_075, 751, 0.065),
    15: (47_167, 1_086, 0.058),
    None: (51_040, 1_501, 0.057),
}


@pytest.mark.parametrize("cutoff", list(TABLE2))
def test_table2_counts(hera, cutoff):
    n_bl, n_group, noise = TABLE2[cutoff]
    mask = cutoff_group_mask(hera, cutoff)
    assert mask.sum() == n_group
    assert hera.group_count[mask].sum() == n_bl
    assert round(thermal_gain_error(hera, mask), 3) == noise


def test_minimum_cutoff_is_27_groups(hera):
    m = minimum_cutoff(hera)
    mask = cutoff_group_mask(hera, m)
    assert mask.sum() == 27
    assert hera.group_count[mask].sum() == 2_545
    assert round(thermal_gain_error(hera, mask), 3) == 0.246
    # 4/sqrt(3) separations: the third length shell beyond sqrt(3)
    assert m == pytest.approx(4 / np.sqrt(3), rel=1e-8)
    # one shell fewer leaves extra degeneracies
    shorter = hera.group_length < m * SEP * (1 - 1e-6)
    assert not degeneracy_rank_ok(hera, shorter)
    assert degeneracy_rank_ok(hera, mask)


def test_minimum_is_scale_free():
    assert minimum_cutoff(build_layout(11, 7.3)) == pytest.approx(minimum_cutoff(build_layout(11, 29.2)))


def test_cutoff_is_inclusive_at_exact_multiples(hera):
    # baselines of exactly 3 x sep (e.g. three steps east) are kept by cut3
    exact = np.isclose(hera.group_length, 3 * SEP, rtol=1e-12)
    assert exact.any()
    assert cutoff_group_mask(hera, 3)[exact].all()


def test_unsplit_hexagon_minimum_is_shortest_shell():
    lay = build_layout(4, SEP, split=False)
    assert minimum_cutoff(lay) == pytest.approx(1.0)


def test_uncalibratable_array_raises():
    with pytest.raises(ValueError, match="not redundantly calibratable"):
        minimum_cutoff(build_layout(3, SEP, split=True))


def test_bad_arguments():
    with pytest.raises(ValueError, match="hex_num"):
        hex_core(1, SEP)
    with pytest.raises(ValueError, match="sep"):
        hex_core(4, -1.0)
    with pytest.raises(ValueError, match="positive"):
        cutoff_group_mask(build_layout(4, SEP), 0.0)


def test_dataset_round_trip():
    lay = build_layout(4, SEP)
    ds = layout_to_dataset(lay, sector=hex_sectors(4))
    for name in ("antpos", "ant1", "ant2", "bl_group", "bl_length", "group_vector", "group_length", "group_count"):
        assert "units" in ds[name].attrs
    back = layout_from_dataset(ds)
    np.testing.assert_array_equal(back.bl_group, lay.bl_group)
    np.testing.assert_array_equal(back.antpos, lay.antpos)
    assert back.sep == lay.sep


def test_conjugate_baselines_do_not_change_calibratability():
    # Number the antennas of a hexagon backwards: every baseline then points
    # against its group's canonical vector (bl_sign = -1), which must change
    # neither the groups nor the rank test nor the noise.
    base = build_layout(4, SEP)
    flipped = build_layout(4, SEP, antpos=base.antpos[::-1])
    assert (flipped.bl_sign == -1).sum() > flipped.n_bl // 2
    assert flipped.n_group == base.n_group
    assert minimum_cutoff(flipped) == pytest.approx(minimum_cutoff(base))
    for c in (3, None):
        assert thermal_gain_error(flipped, cutoff_group_mask(flipped, c)) == pytest.approx(
            thermal_gain_error(base, cutoff_group_mask(base, c)), rel=1e-10
        )

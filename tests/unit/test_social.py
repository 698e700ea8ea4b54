"""The social cost map of eq. (2)-(3), after Renault et al. (IROS 2020)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from namo_cli.geometry.grid import GridSpec, rasterize_aabb
from namo_cli.geometry.social import (
    f_conv,
    footprint_social_cost,
    free_space_skeleton,
    social_cost_map,
    social_preference,
)
from namo_cli.params import SocialParams

PARAMS = SocialParams()


def _room_and_passage(res: float) -> tuple[GridSpec, np.ndarray]:
    """A 3 m x 3 m room (x 0.5-3.5, y 0.5-3.5) and a 0.6 m x 2 m passage east of it."""
    spec = GridSpec.covering(6.5, 4.0, res)
    free = rasterize_aabb(spec, 0.5, 0.5, 3.5, 3.5)
    free |= rasterize_aabb(spec, 3.4, 1.7, 5.5, 2.3)
    return spec, ~free


def _at(cost: np.ndarray, spec: GridSpec, x: float, y: float) -> float:
    return float(cost[spec.world_to_cell(x, y)])


def test_f_conv_table_values() -> None:
    table = {
        0.0: 1.0,
        0.275: 1.0,
        0.45: 0.90,
        0.70: 0.78,
        0.90: 0.70,
        1.20: 0.60,
        1.50: 0.50,
        0.575: 0.84,  # halfway between 0.45 and 0.70
        1.35: 0.55,
        2.0: 0.50,  # constant beyond the last breakpoint
        10.0: 0.50,
    }
    got = f_conv(np.array(list(table)), PARAMS)
    np.testing.assert_allclose(got, list(table.values()), atol=1e-12)


def test_f_conv_follows_params() -> None:
    params = dataclasses.replace(PARAMS, f_conv_allowance_m=(0.0, 1.0), f_conv_cost=(0.2, 0.8))
    np.testing.assert_allclose(f_conv(np.array([0.5, 3.0]), params), [0.5, 0.8])


def test_passage_beats_room_middle_beats_wall() -> None:
    spec, static = _room_and_passage(0.025)
    cost = social_cost_map(static, spec.resolution_m, PARAMS)
    passage = _at(cost, spec, 4.5, 2.0)
    middle = _at(cost, spec, 2.0, 2.0)
    wall = _at(cost, spec, 2.0, 0.52)
    corner = _at(cost, spec, 0.52, 0.52)
    assert passage > 0.95  # d_obs ~ 0.3 m: f_conv ~ 0.99
    assert middle == pytest.approx(0.5, abs=0.02)  # d_obs ~ 1.5 m
    assert wall < 0.3  # ~1.5 m from the skeleton at ~0.6 per metre
    assert passage > middle > wall
    assert corner <= wall + 0.05
    assert cost.min() >= 0.0 and cost.max() <= 1.0
    assert (cost[static] == 0.0).all()
    assert (cost[~static] > 0.0).all()


def test_decay_per_metre_off_a_straight_skeleton() -> None:
    # A 1.025 m wide (41 cells) corridor: its skeleton is the centre row.
    res = 0.025
    static = np.ones((45, 200), dtype=bool)
    static[2:43, 2:198] = False
    cost = social_cost_map(static, res, PARAMS)
    centre, col = 22, 100
    skeleton_value = float(f_conv(np.array(21 * res), PARAMS))
    assert cost[centre, col] == pytest.approx(skeleton_value)
    for k in (1, 5, 20):
        expected = skeleton_value * PARAMS.decay_per_m ** (k * res)
        assert cost[centre + k, col] == pytest.approx(expected)
        assert cost[centre - k, col] == pytest.approx(expected)
    faster = dataclasses.replace(PARAMS, decay_per_m=0.1)
    steep = social_cost_map(static, res, faster)
    assert steep[centre + 20, col] == pytest.approx(skeleton_value * 0.1 ** (20 * res))


def test_same_map_at_two_resolutions() -> None:
    spec_a, static_a = _room_and_passage(0.05)
    spec_b, static_b = _room_and_passage(0.025)
    cost_a = social_cost_map(static_a, 0.05, PARAMS)
    cost_b = social_cost_map(static_b, 0.025, PARAMS)
    for x, y in [(4.5, 2.0), (2.0, 2.0), (2.0, 1.0), (1.0, 3.0), (4.5, 2.2)]:
        assert _at(cost_a, spec_a, x, y) == pytest.approx(_at(cost_b, spec_b, x, y), abs=0.04)


def test_allowance_modes() -> None:
    spec, static = _room_and_passage(0.025)
    half = social_cost_map(static, spec.resolution_m, PARAMS)
    double_params = dataclasses.replace(PARAMS, allowance="paper_double")
    double = social_cost_map(static, spec.resolution_m, double_params)
    # The 0.6 m passage: d_obs ~ 0.3 m -> f(0.3) ~ 0.99 vs f(0.6) ~ 0.83.
    assert _at(half, spec, 4.5, 2.0) > 0.95
    assert _at(double, spec, 4.5, 2.0) == pytest.approx(0.83, abs=0.03)
    # The room is wide in either reading: f = 0.5 on its skeleton.
    assert _at(double, spec, 2.0, 2.0) == pytest.approx(_at(half, spec, 2.0, 2.0), abs=1e-9)
    assert (double <= half + 1e-12).all()
    assert _at(double, spec, 4.5, 2.0) > _at(double, spec, 2.0, 2.0) > _at(double, spec, 2.0, 0.52)


def test_spread_does_not_leak_through_walls() -> None:
    # A 0.5 m passage beside a 3 m room, 0.1 m of wall between them.
    res = 0.05
    spec = GridSpec.covering(4.0, 4.6, res)
    free = rasterize_aabb(spec, 0.5, 0.5, 3.5, 3.5) | rasterize_aabb(spec, 0.5, 3.6, 3.5, 4.1)
    cost = social_cost_map(~free, res, PARAMS)
    assert _at(cost, spec, 2.0, 3.85) > 0.95  # the passage
    # Beside the wall, room side: 0.1 m from the passage's skeleton through the wall,
    # but 1.5 m from the room's own skeleton through free space.
    assert _at(cost, spec, 2.0, 3.47) < 0.3


def test_skeleton_methods_agree() -> None:
    _, static = _room_and_passage(0.05)
    a = social_cost_map(static, 0.05, PARAMS, skeleton_method="skeletonize")
    b = social_cost_map(static, 0.05, PARAMS, skeleton_method="thin")
    assert np.abs(a - b).mean() < 0.02
    skel = free_space_skeleton(~static)
    assert skel.any() and not (skel & static).any()


def test_all_obstacle_map_and_preference() -> None:
    assert (social_cost_map(np.ones((10, 10), dtype=bool), 0.05, PARAMS) == 0.0).all()
    spec, static = _room_and_passage(0.05)
    cost = social_cost_map(static, 0.05, PARAMS)
    p_soc = social_preference(cost)
    np.testing.assert_array_equal(p_soc, -cost)
    assert p_soc.max() <= 0.0 and p_soc.min() >= -1.0
    box = rasterize_aabb(spec, 4.0, 1.8, 4.3, 2.2)
    assert footprint_social_cost(cost, box) == pytest.approx(cost[box].sum())
    assert footprint_social_cost(cost, box) > box.sum() * 0.9  # a box in the passage

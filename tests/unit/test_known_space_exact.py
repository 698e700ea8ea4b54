"""The known-space masks computed in windows and by erosion are the whole-grid
transforms they replace, cell for cell, on random maps, boxes and lidar returns."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from scipy.ndimage import distance_transform_edt

from namo_cli.belief import Belief, KnownBox
from namo_cli.geometry.grid import GridSpec
from namo_cli.stock.known_space import (
    EXPLAINED_BY_BOX_M,
    EXPLAINED_M,
    UNMAPPED_REACH_M,
    clear_space,
    return_cells,
    unexplained,
    unmapped_space,
)

SPEC = GridSpec((160, 240), 0.025, 0.0, 0.0)


def random_belief(rng: np.random.Generator) -> Belief:
    static = np.zeros(SPEC.shape, dtype=bool)
    static[:3, :] = static[:, :3] = True
    for _ in range(5):
        r, c = rng.integers(0, 160), rng.integers(0, 240)
        static[r : r + rng.integers(2, 25), c : c + rng.integers(2, 25)] = True
    belief = Belief(SPEC, static, 0.25, 0.03)
    for i in range(int(rng.integers(0, 5))):
        pose = (rng.uniform(0.0, 6.0), rng.uniform(0.0, 4.0), rng.uniform(-3, 3))
        belief.boxes[f"b{i}"] = KnownBox(f"b{i}", pose, (rng.uniform(0.2, 0.7), 0.4))
    return belief


def whole_grid_unexplained(belief: Belief) -> np.ndarray:
    res = belief.spec.resolution_m
    far = distance_transform_edt(~belief.static) * res > EXPLAINED_M
    if not belief.boxes:
        return far
    boxes = belief.obstacles(set(belief.boxes)) & ~belief.static
    return far & (distance_transform_edt(~boxes) * res > EXPLAINED_BY_BOX_M)


def test_unexplained_and_unmapped_space_equal_the_whole_grid_transforms() -> None:
    rng = np.random.default_rng(5)
    for _ in range(10):
        belief = random_belief(rng)
        assert np.array_equal(unexplained(belief), whole_grid_unexplained(belief))
        n = 360
        scan = SimpleNamespace(
            origin_xy=(rng.uniform(1, 5), rng.uniform(1, 3)),
            angles_rad=np.linspace(-np.pi, np.pi, n, endpoint=False),
            ranges_m=rng.uniform(0.2, 4.0, n) * (rng.random(n) < 0.3) + 4.0 * (rng.random(n) < 0.7),
            max_range_m=4.0,
        )
        rows, cols = return_cells(scan, SPEC)
        hits = np.zeros(SPEC.shape, dtype=bool)
        hits[rows, cols] = True
        hits &= whole_grid_unexplained(belief)
        expected = (
            hits
            if not hits.any()
            else distance_transform_edt(~hits) * SPEC.resolution_m <= UNMAPPED_REACH_M
        )
        assert np.array_equal(unmapped_space(scan, belief), expected)


def test_clear_space_equals_the_distance_threshold() -> None:
    rng = np.random.default_rng(6)
    for clearance in (0.0, 0.03, 0.05, 0.1, 0.26):
        for _ in range(4):
            space = ~random_belief(rng).static
            space[rng.integers(0, 160, 200), rng.integers(0, 240, 200)] = False
            expected = space & (distance_transform_edt(space) * SPEC.resolution_m > clearance)
            assert np.array_equal(clear_space(space, SPEC.resolution_m, clearance), expected)

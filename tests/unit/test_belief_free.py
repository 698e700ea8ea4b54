"""The robot's free space is the same set however it is computed.

:meth:`Belief.free` inflates the static map once and each box only within reach of it;
it must equal one distance transform of the static map with the boxes drawn in, for boxes
anywhere: in the open, against walls, over the map's edge, overlapping each other.
"""

from __future__ import annotations

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.geometry.grid import GridSpec
from namo_cli.geometry.inflate import distance_to_obstacles_m


def reference_free(belief: Belief, boxes: list[str]) -> np.ndarray:
    dist = distance_to_obstacles_m(belief.obstacles(boxes), belief.spec.resolution_m)
    return dist > belief.robot_radius_m + belief.margin_m


def test_free_space_equals_one_transform_of_the_whole_map() -> None:
    rng = np.random.default_rng(0)
    spec = GridSpec((160, 240), 0.025, 0.0, 0.0)
    for trial in range(12):
        static = np.zeros(spec.shape, dtype=bool)
        for _ in range(4):
            r, c = rng.integers(0, 160), rng.integers(0, 240)
            static[r : r + rng.integers(2, 30), c : c + rng.integers(2, 30)] = True
        belief = Belief(spec, static, 0.25, float(rng.choice([0.0, 0.03, 0.04])))
        for i in range(int(rng.integers(1, 5))):
            pose = (rng.uniform(-0.2, 6.2), rng.uniform(-0.2, 4.2), rng.uniform(-3, 3))
            size = (rng.uniform(0.2, 0.8), rng.uniform(0.2, 0.8))
            belief.boxes[f"b{i}"] = KnownBox(f"b{i}", pose, size)
        names = list(belief.boxes)
        for subset in (names, names[:1], []):
            assert np.array_equal(belief.free(subset), reference_free(belief, subset)), trial
        assert np.array_equal(belief.free(), reference_free(belief, names))


def test_copies_share_the_inflated_static_map_and_not_the_boxes() -> None:
    spec = GridSpec((80, 80), 0.025, 0.0, 0.0)
    static = np.zeros(spec.shape, dtype=bool)
    static[:, :5] = True
    belief = Belief(spec, static, 0.25, 0.03)
    before = belief.free([])
    trial = belief.with_box(KnownBox("b", (1.0, 1.0, 0.0), (0.4, 0.4)))
    assert not np.array_equal(trial.free(["b"]), before)
    assert np.array_equal(belief.free([]), before)
    assert trial._static_clear is belief._static_clear


def test_one_distance_transform_serves_every_clearance() -> None:
    """Every threshold of :meth:`Belief.static_clear` derives from one distance map per
    edge rule, shared by the copies; each equals its own transform."""
    from scipy.ndimage import distance_transform_edt

    rng = np.random.default_rng(2)
    spec = GridSpec((90, 120), 0.025, 0.0, 0.0)
    static = rng.random(spec.shape) < 0.02
    belief = Belief(spec, static, 0.25, 0.03)
    dist = belief.static_distance_m()
    assert belief.static_distance_m() is dist
    assert belief.with_box(KnownBox("b", (1.0, 1.0, 0.0), (0.4, 0.4))).static_distance_m() is dist
    for d in (0.1, 0.28, 0.32):
        expected = distance_to_obstacles_m(static, spec.resolution_m) > d
        assert np.array_equal(belief.static_clear(d), expected)
        off_edge = distance_transform_edt(~static) * spec.resolution_m > d
        assert np.array_equal(belief.static_clear(d, edge=False), off_edge)

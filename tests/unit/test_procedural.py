"""The seeded procedural generator: determinism, validity, boxes on the path."""

from __future__ import annotations

import numpy as np
import pytest

from namo_cli.errors import SceneError
from namo_cli.params import ProceduralParams
from namo_cli.scenes.procedural import generate_scene
from namo_cli.scenes.properties import scene_properties
from namo_cli.scenes.raster import rasterize_scene, validate_scene
from namo_cli.scenes.scene import Scene

R, RES = 0.25, 0.025


def make(seed: int, **params: float) -> Scene:
    return generate_scene(np.random.default_rng(seed), ProceduralParams(**params), f"p{seed}")


def test_same_seed_same_scene_and_seeds_differ() -> None:
    first = make(5).to_dict()
    np.random.seed(123)  # global numpy state must not matter
    assert make(5).to_dict() == first
    assert make(6).to_dict() != first


@pytest.mark.parametrize("seed", range(20))
def test_scenes_are_valid_with_the_box_on_the_path(seed: int) -> None:
    scene = make(seed)
    assert scene.kind == "procedural" and scene.name == f"p{seed}"
    grid = validate_scene(scene, R, RES)
    assert len(scene.boxes) == 1
    assert scene.static, "a layout has walls"
    for rect in scene.static:
        assert 0.0 <= rect.x_min < rect.x_max <= scene.width_m
        assert 0.0 <= rect.y_min < rect.y_max <= scene.height_m
    assert not scene.start_region.intersects(scene.goal_region)
    assert not (grid.box_masks[0] & grid.static).any()
    box = scene_properties(scene, R, RES)["boxes"][0]
    assert box["on_path"] and box["stock_space"] and box["sight_m"] >= 1.0
    size = max(scene.boxes[0].size_x_m, scene.boxes[0].size_y_m)
    assert 0.3 <= size <= 0.5


def test_several_boxes_on_a_larger_map_in_path_order() -> None:
    for seed in range(3):
        scene = make(seed, width_m=12.0, height_m=9.0, boxes=3, clutter_max=6)
        validate_scene(scene, R, RES)
        boxes = scene_properties(scene, R, RES)["boxes"]
        assert [b["name"] for b in boxes] == ["box1", "box2", "box3"]
        assert all(b["on_path"] for b in boxes)
        positions = [b["path_position_m"] for b in boxes]
        assert positions == sorted(positions)


def test_parameters_shape_the_layout() -> None:
    scene = make(2, width_m=10.0, height_m=4.0, box_size_min_m=0.45, box_size_max_m=0.5)
    assert (scene.width_m, scene.height_m) == (10.0, 4.0)
    assert min(scene.boxes[0].size_x_m, scene.boxes[0].size_y_m) >= 0.45
    # Walls of the requested thickness (furniture blocks are thicker).
    thin = [min(r.size) for r in scene.static if min(r.size) < 0.2]
    assert thin and all(abs(t - 0.1) < 1e-6 for t in thin)
    grid = rasterize_scene(scene, RES)
    assert 0.05 < grid.static.mean() < 0.4


def test_impossible_parameters_raise_a_scene_error() -> None:
    with pytest.raises(SceneError, match="no valid layout"):
        make(0, width_m=2.5, height_m=2.5, boxes=5)

"""The shipped scenes: each validates and has the properties the paper's tables imply.

Design targets (DESIGN.md section 3; a removal costs roughly 6-12 s over the straight
path, a detour (extra length) / 0.5 m/s):

* a, c: removal somewhat faster than the detour (4-7 m longer);
* b, d: a long detour (>= 1.4x the shortest path and >= 10 m longer);
* e: a short detour (<= 1.5 m longer), bypass wins;
* f, B: box 1 with a long detour, box 2 with a short one;
* A: one box, long detour; C: no detour round box 1, a short one round box 2.
"""

from __future__ import annotations

import hashlib
import math
from functools import cache
from typing import Any

import numpy as np
import pytest

from namo_cli.geometry.inflate import inflate
from namo_cli.scenes.properties import plan, region_cell, scene_properties, swept_mask
from namo_cli.scenes.raster import rasterize_scene, validate_scene
from namo_cli.scenes.registry import (
    BUILDING_SCENES,
    PAPER_SCENES,
    expand_scene_sets,
    resolve_scene,
    scene_data_dir,
)
from namo_cli.scenes.scene import Scene, load_scene_file

R, RES = 0.25, 0.025
OFFICE = str(scene_data_dir() / "examples" / "office.yaml")
ALL = [*PAPER_SCENES, OFFICE]
KINDS = {"train": "training", "pybullet": "pybullet"}


@cache
def scene(name: str) -> Scene:
    return resolve_scene(name)


@cache
def props(name: str) -> dict[str, Any]:
    return scene_properties(scene(name), R, RES)


def extra(name: str, k: int = 0) -> float:
    return props(name)["boxes"][k]["detour_extra_m"]


@pytest.mark.parametrize("name", ALL)
def test_every_shipped_scene_validates(name: str) -> None:
    sc = scene(name)
    validate_scene(sc, R, RES)
    assert sc.description and sc.properties and sc.boxes
    if name in PAPER_SCENES:
        assert sc.name == name
        prefix = name.split("_")[0]
        expected_kind = KINDS.get(prefix, "evaluation" if name.islower() else "realistic")
        assert sc.kind == expected_kind


@pytest.mark.parametrize("name", ALL)
def test_every_box_is_met_on_the_shortest_path_seen_and_stockable(name: str) -> None:
    p = props(name)
    assert math.isfinite(p["shortest_m"])
    positions = []
    for box in p["boxes"]:
        assert box["on_path"], f"{name}: {box['name']} is off the shortest path"
        assert box["sight_m"] >= 1.0, f"{name}: {box['name']} is seen too late"
        assert box["stock_space"], f"{name}: {box['name']} has no stock pose within 1 m"
        positions.append(box["path_position_m"])
    assert positions == sorted(positions), "boxes are listed in the order the robot meets them"


@pytest.mark.parametrize("name", ["a", "b", "c", "d", "e", "f"])
def test_evaluation_paths_fit_table_2_totals(name: str) -> None:
    assert 5.5 <= props(name)["shortest_m"] <= 10.0
    assert (scene(name).width_m, scene(name).height_m) == (8.0, 6.0)


@pytest.mark.parametrize("name", ["A", "B", "C"])
def test_realistic_paths_are_longer(name: str) -> None:
    assert 18.0 <= props(name)["shortest_m"] <= 32.0


@pytest.mark.parametrize("name", ["a", "c"])
def test_detour_in_a_and_c_somewhat_slower_than_removal(name: str) -> None:
    assert 4.0 <= extra(name) <= 7.0


@pytest.mark.parametrize("name", ["b", "d", "A"])
def test_long_detour_in_b_d_and_realistic_a(name: str) -> None:
    box = props(name)["boxes"][0]
    assert box["detour_alone_ratio"] >= 1.4
    assert box["detour_extra_m"] >= 10.0


def test_detour_in_e_is_short() -> None:
    assert extra("e") <= 1.5


@pytest.mark.parametrize("name", ["f", "B"])
def test_first_box_long_detour_second_short_in_f_and_realistic_b(name: str) -> None:
    first, second = props(name)["boxes"]
    assert first["detour_alone_ratio"] >= 1.4 and first["detour_extra_m"] >= 5.0
    assert second["detour_extra_m"] <= 1.5


def test_no_detour_round_the_first_box_in_realistic_c() -> None:
    first, second = props("C")["boxes"]
    assert math.isinf(first["detour_alone_m"]) and math.isinf(first["detour_m"])
    assert second["detour_extra_m"] <= 1.5


@pytest.mark.parametrize(("swapped", "base"), [("train_2", "train_1"), ("train_4", "train_3")])
def test_training_pairs_swap_start_and_goal(swapped: str, base: str) -> None:
    a, b = scene(base), scene(swapped)
    assert a.static == b.static
    assert (a.start_region, a.goal_region) == (b.goal_region, b.start_region)
    assert sorted((x.x_m, x.y_m) for x in a.boxes) == sorted((x.x_m, x.y_m) for x in b.boxes)


@pytest.mark.parametrize("name", ["pybullet_1", "pybullet_2"])
def test_pybullet_regions_give_varied_paths_through_the_box(name: str) -> None:
    sc = scene(name)
    for region in (sc.start_region, sc.goal_region):
        assert region.size[0] * region.size[1] >= 4.0
    grid = rasterize_scene(sc, RES)
    free = ~inflate(grid.static, R, RES)
    rng = np.random.default_rng(0)
    ends = []
    for _ in range(6):
        cells = []
        for region in (sc.start_region, sc.goal_region):
            x = rng.uniform(region.x_min, region.x_max)
            y = rng.uniform(region.y_min, region.y_max)
            cells.append(grid.spec.world_to_cell(x, y))
        path = plan(grid.static, None, cells[0], cells[1], R, RES)
        if path is None:  # a draw at the region's edge, inside the inflated wall
            continue
        assert (swept_mask(grid.spec.shape, path, R, RES) & grid.box_masks[0]).any()
        ends.append(cells)
    assert len(ends) >= 4
    assert region_cell(grid.spec, sc.start_region, free) is not None


def test_office_example_uses_the_real_map() -> None:
    sc = load_scene_file(scene_data_dir() / "examples" / "office.yaml")
    assert sc.static_map is not None
    grid = rasterize_scene(sc, RES)
    # Corridor wall at y 3.4-3.5 from the map, and the extra rectangle (coat stand).
    assert grid.static[grid.spec.world_to_cell(3.0, 3.45)]
    assert grid.static[grid.spec.world_to_cell(2.95, 7.2)]
    assert not grid.static[grid.spec.world_to_cell(3.0, 4.1)]
    assert math.isinf(props(OFFICE)["boxes"][0]["detour_m"])


#: SHA-256 (first 16 hex digits) of each shipped scene's rasterisation at 0.025 m/px:
#: static grid, every box footprint, start and goal regions. Recorded before the scene
#: format grew its schema, writer and polygon boxes: loading must not move a single cell.
RASTER_SHA256_16 = {
    "train_1": "88875f73349dfa1c",
    "train_2": "ade29947ea8b47f3",
    "train_3": "1d2544ffb8264a63",
    "train_4": "9e42f3bf1a621816",
    "pybullet_1": "96f920c98581befe",
    "pybullet_2": "1dc47529d64cb909",
    "a": "dd079f1be84e3566",
    "b": "0000ca3505af8c95",
    "c": "a9031a816e3c700d",
    "d": "1fdae6c5f184e32e",
    "e": "0de013018c92ff79",
    "f": "66579e687734d7b8",
    "A": "fc557b25dfa48c81",
    "B": "a3658a6f3e341f3e",
    "C": "505dc5ea14faa0bf",
    OFFICE: "51b56ba913496eac",
}


def raster_digest(sc: Scene) -> str:
    grid = rasterize_scene(sc, RES)
    digest = hashlib.sha256()
    for mask in (grid.static, *grid.box_masks, grid.start_region, grid.goal_region):
        digest.update(np.packbits(mask).tobytes())
        digest.update(str(mask.shape).encode())
    return digest.hexdigest()[:16]


@pytest.mark.parametrize("name", ALL)
def test_shipped_scenes_rasterise_bit_identically(name: str) -> None:
    assert raster_digest(scene(name)) == RASTER_SHA256_16[name]


@pytest.mark.parametrize("name", list(BUILDING_SCENES))
def test_every_building_validates_and_has_a_way_for_our_robot(name: str) -> None:
    sc = scene(name)
    validate_scene(sc, R, RES)
    assert sc.name == name and sc.properties["source"]["format"].startswith("namosim")
    # The floor plans were drawn for namosim's smaller robot: with every movable moved
    # away, ours (0.25 m) must still get from start to goal.
    assert math.isfinite(props(name)["shortest_m"])


def test_the_buildings_set_is_shipped_and_leaves_the_held_out_scenarios_out() -> None:
    assert expand_scene_sets(["buildings"]) == list(BUILDING_SCENES)
    shipped = {p.name for p in (scene_data_dir() / "buildings").iterdir()}
    assert not any("center_small" in f or "intersections" in f for f in shipped)
    assert "LICENSE" in shipped

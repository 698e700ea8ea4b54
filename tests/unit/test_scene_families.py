"""Procedural layout families: properties over whole seeded sets, measured independently.

Every check plans as the rest of the project does (A* on the static map inflated by the
robot radius + clearance, 0.25 + 0.03 m) from the region centres, with its own code
rather than the generator's helpers, so a generator that drifts from its design fails.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from scipy.ndimage import distance_transform_edt

from namo_cli.errors import ParamsError, SceneError
from namo_cli.geometry.astar import shortest_path
from namo_cli.geometry.inflate import inflate
from namo_cli.scenes.families import (
    FAMILIES,
    BorderlineConfig,
    CorridorAlcoveConfig,
    DoorwaysConfig,
    benchmark_set,
    family_scene,
    parse_family_scene_name,
    scene_from_family_name,
    set_scene_names,
)
from namo_cli.scenes.raster import rasterize_scene, rect_mask, validate_scene
from namo_cli.scenes.scene import Rect, Scene, scene_from_dict

R, CLEAR, RES = 0.25, 0.03, 0.025
DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml when present: 10x faster
LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
N = {"borderline": 30, "doorways": 30, "corridor_alcove": 20, "room_behind": 20, "stools": 30}


@pytest.fixture(scope="module")
def sets() -> dict[str, list[Scene]]:
    return {family: benchmark_set(family, n) for family, n in N.items()}


def all_scenes(sets: dict[str, list[Scene]]) -> list[Scene]:
    return [s for family in N for s in sets[family]]


class Planner:
    """A scene on the grid: static map, boxes, region centre cells, static shortest path."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.grid = rasterize_scene(scene, RES)
        self.spec = self.grid.spec
        self.free = ~inflate(self.grid.static, R + CLEAR, RES)
        self.start = self.spec.world_to_cell(*scene.start_region.center)
        self.goal = self.spec.world_to_cell(*scene.goal_region.center)
        assert self.free[self.start] and self.free[self.goal], scene.name
        self.path = shortest_path(self.free, self.start, self.goal, RES)
        assert self.path is not None, scene.name

    def length_with(self, extra: np.ndarray, radius: float = R + CLEAR) -> float:
        free = ~inflate(self.grid.static | extra, radius, RES)
        path = shortest_path(free, self.start, self.goal, RES)
        return path.length_m if path is not None else math.inf

    def static_length(self, radius: float) -> float:
        free = ~inflate(self.grid.static, radius, RES)
        path = shortest_path(free, self.start, self.goal, RES)
        return path.length_m if path is not None else math.inf

    def touches(self, mask: np.ndarray) -> bool:
        """Whether the robot's disc along the static path touches ``mask``."""
        near = distance_transform_edt(~mask)[self.path.cells[:, 0], self.path.cells[:, 1]]
        return bool((near * RES <= R).any())

    def free_run_m(self, x: float, y: float) -> float:
        """Free width [m] through a point: the shorter of the static-free runs along x and y."""
        row, col = self.spec.world_to_cell(x, y)
        static = self.grid.static
        assert not static[row, col]

        def run(line: np.ndarray, i: int) -> int:
            lo = i
            while lo > 0 and not line[lo - 1]:
                lo -= 1
            hi = i
            while hi < len(line) - 1 and not line[hi + 1]:
                hi += 1
            return hi - lo + 1

        return min(run(static[row, :], col), run(static[:, col], row)) * RES

    def arc_at(self, x: float, y: float) -> float:
        """Distance [m] along the static path to its cell nearest ``(x, y)``."""
        pts = self.spec.cells_to_world(self.path.cells)
        arcs = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        return float(arcs[np.argmin(np.hypot(pts[:, 0] - x, pts[:, 1] - y))])

    def square(self, x: float, y: float, side: float) -> np.ndarray:
        h = side / 2
        return rect_mask(self.spec, Rect(x - h, y - h, x + h, y + h))


@pytest.fixture(scope="module")
def planners(sets: dict[str, list[Scene]]) -> dict[str, Planner]:
    return {s.name: Planner(s) for family in N for s in sets[family]}


# --------------------------------------------------------------------------- every family


def test_every_scene_validates_rasterises_and_survives_yaml(sets) -> None:
    for scene in all_scenes(sets):
        family, seed, index = parse_family_scene_name(scene.name)
        assert scene.properties["family"] == family and seed == 0
        assert scene.properties["family_index"] == index
        assert scene.kind == "procedural" and scene.boxes
        grid = validate_scene(scene, R, RES)
        assert not grid.static.all()
        for rect in scene.static:
            assert 0 <= rect.x_min < rect.x_max <= scene.width_m + 1e-9
            assert 0 <= rect.y_min < rect.y_max <= scene.height_m + 1e-9
        for mask in grid.box_masks:
            assert mask.any() and not (mask & grid.static).any()
        text = yaml.dump(scene.to_dict(), Dumper=DUMPER, sort_keys=False)
        assert scene_from_dict(yaml.load(text, Loader=LOADER)).to_dict() == scene.to_dict()


def test_start_and_goal_regions_are_free_with_the_planning_clearance(sets, planners) -> None:
    for scene in all_scenes(sets):
        grid = planners[scene.name].grid
        blocked = inflate(grid.static | grid.boxes_union, R + CLEAR, RES)
        assert not (blocked & (grid.start_region | grid.goal_region)).any(), scene.name
        assert not scene.start_region.intersects(scene.goal_region)


def test_the_first_box_lies_on_the_static_shortest_path(sets, planners) -> None:
    for scene in all_scenes(sets):
        planner = planners[scene.name]
        assert planner.touches(planner.grid.box_masks[0]), scene.name
        assert scene.properties["sight_m"] >= 1.0


def test_same_seed_same_scene_and_sets_are_prefix_stable(sets) -> None:
    np.random.seed(7)  # the global numpy state must not matter
    for family in FAMILIES:
        again = family_scene(family, 2)
        assert again.to_dict() == sets[family][2].to_dict()
        assert again.to_dict() != sets[family][3].to_dict()
    short = benchmark_set("stools", 3)
    assert [s.to_dict() for s in short] == [s.to_dict() for s in sets["stools"][:3]]
    other = family_scene("stools", 2, seed=1)
    assert other.name == "stools_s1_002" and other.to_dict() != sets["stools"][2].to_dict()


def test_sets_hold_every_orientation(sets) -> None:
    # Transposed layouts (taller than wide) and mirrored ones (start on the far side).
    scenes = sets["borderline"]
    assert any(s.height_m > s.width_m for s in scenes)
    assert any(s.width_m > s.height_m for s in scenes)
    assert any(s.start_region.center[0] > s.goal_region.center[0] for s in scenes)
    assert any(s.start_region.center[0] < s.goal_region.center[0] for s in scenes)


# --------------------------------------------------------------------------- borderline


def test_borderline_detour_ratio_is_the_designed_one(sets, planners) -> None:
    ratios = []
    for scene in sets["borderline"]:
        planner = planners[scene.name]
        box = planner.grid.box_masks[0]
        measured = planner.length_with(box) / planner.path.length_m
        designed = scene.properties["detour_ratio"]
        assert abs(measured - designed) <= 0.02, scene.name
        # The box blocks its corridor at the robot's bare radius too, not only with clearance.
        assert planner.length_with(box, R) > 1.02 * planner.static_length(R), scene.name
        ratios.append(designed)
    lo, hi = BorderlineConfig().detour_ratio
    assert min(ratios) >= lo and max(ratios) <= hi
    # Spread over the range (uniform draws): each third of it holds some scenes.
    thirds = np.histogram(ratios, bins=3, range=(lo, hi))[0]
    assert (thirds >= 4).all(), thirds


def test_borderline_makes_removal_sometimes_worth_it(sets) -> None:
    # Removal costs roughly 5-20 s: the detour's extra time must fall on both sides.
    extra = [s.properties["detour_extra_s"] for s in sets["borderline"]]
    assert min(extra) < 5.0 and max(extra) > 20.0
    assert 0.2 < np.mean(np.array(extra) > 12.0) < 0.9


def test_borderline_widths_are_in_range(sets, planners) -> None:
    for scene in sets["borderline"]:
        planner = planners[scene.name]
        width = planner.free_run_m(*Rect(*scene.properties["corridor_probe"]).center)
        assert 0.9 - 1e-9 <= width <= 1.6 + 1e-9, scene.name
        assert abs(width - scene.properties["corridor_width_m"]) < 1e-6
        box = scene.boxes[0]
        passage = planner.free_run_m(box.x_m, box.y_m)
        assert abs(passage - scene.properties["passage_width_m"]) < 1e-6, scene.name
        assert 0.9 - 1e-9 <= passage <= width + 1e-9


def test_borderline_stock_pose_is_in_the_alcove_and_keeps_the_way_open(sets, planners) -> None:
    for scene in sets["borderline"]:
        planner = planners[scene.name]
        alcove = Rect(*scene.properties["alcove"])
        assert not (rect_mask(planner.spec, alcove) & planner.grid.static).any()
        x, y = scene.properties["stock_pose_m"]
        box = scene.boxes[0]
        assert alcove.x_min <= x <= alcove.x_max and alcove.y_min <= y <= alcove.y_max
        assert math.hypot(x - box.x_m, y - box.y_m) <= 1.5
        # Box 1 moved there: the robot still gets through, the short way.
        square = planner.square(x, y, max(box.size_x_m, box.size_y_m))
        assert planner.length_with(square) <= 1.1 * planner.path.length_m, scene.name


# --------------------------------------------------------------------------- corridor + alcove


def test_corridor_alcove_has_no_detour_and_an_alcove_one_metre_past_the_box(sets, planners) -> None:
    for scene in sets["corridor_alcove"]:
        planner = planners[scene.name]
        box = scene.boxes[0]
        assert planner.length_with(planner.grid.box_masks[0]) == math.inf, scene.name
        probe = Rect(*scene.properties["corridor_probe"]).center
        assert abs(planner.free_run_m(*probe) - 0.9) < 1e-6
        alcove = Rect(*scene.properties["alcove"])
        assert not (rect_mask(planner.spec, alcove) & planner.grid.static).any()
        assert alcove.size == pytest.approx((1.0, 1.0))
        # Along the path, the alcove's centre comes ~1 m after the box's.
        along = planner.arc_at(*alcove.center) - planner.arc_at(box.x_m, box.y_m)
        assert along == pytest.approx(1.0, abs=0.1), scene.name
        assert scene.properties["alcove_visible_fraction"] < 0.5  # mostly out of view


def test_corridor_alcove_the_alcove_is_the_only_room(sets, planners) -> None:
    for scene in sets["corridor_alcove"][:5]:
        planner = planners[scene.name]
        box = scene.boxes[0]
        alcove = Rect(*scene.properties["alcove"])
        side = max(box.size_x_m, box.size_y_m)
        # Box-sized static-free squares outside the alcove, 0.5-2.5 m from the box.
        poses = []
        for cell in np.argwhere(~planner.grid.static)[::7]:
            x, y = planner.spec.cell_to_world(*cell)
            if not 0.5 <= math.hypot(x - box.x_m, y - box.y_m) <= 2.5:
                continue
            h = side / 2
            if alcove.intersects(Rect(x - h, y - h, x + h, y + h)):
                continue
            if not (planner.square(x, y, side) & planner.grid.static).any():
                poses.append((x, y))
        assert len(poses) >= 6
        for x, y in poses[:: len(poses) // 6][:6]:  # spread along the corridor
            assert planner.length_with(planner.square(x, y, side)) == math.inf, (scene.name, x, y)
        x, y = alcove.center
        assert planner.length_with(planner.square(x, y, side)) < math.inf


def test_corridor_alcove_config_shapes_the_layout() -> None:
    cfg = CorridorAlcoveConfig(
        corridor_width_m=1.0, alcove_offset_m=1.5, alcove_length_m=1.2, alcove_depth_m=0.8
    )
    scene = family_scene("corridor_alcove", 0, config=cfg)
    assert scene.properties["corridor_width_m"] == 1.0
    assert sorted(Rect(*scene.properties["alcove"]).size) == pytest.approx([0.8, 1.2])
    with pytest.raises(SceneError, match="cross-section"):
        family_scene("corridor_alcove", 0, config=CorridorAlcoveConfig(alcove_offset_m=0.4))


# --------------------------------------------------------------------------- room behind


def test_room_behind_has_room_for_the_box_only_beyond_the_proposers_reach(sets, planners) -> None:
    for scene in sets["room_behind"][:5]:
        planner = planners[scene.name]
        box = scene.boxes[0]
        side = max(box.size_x_m, box.size_y_m)
        assert planner.length_with(planner.grid.box_masks[0]) == math.inf, scene.name
        width = scene.properties["corridor_width_m"]
        probe = Rect(*scene.properties["corridor_probe"]).center
        assert abs(planner.free_run_m(*probe) - width) < 1e-6
        # No pose in the corridor leaves the planner's width beside the box.
        assert width < min(box.size_x_m, box.size_y_m) + 2 * (R + CLEAR)
        assert 1.6 <= scene.properties["box_from_start_m"] <= 3.0
        near, far = [], []
        for cell in np.argwhere(~planner.grid.static)[::5]:
            x, y = planner.spec.cell_to_world(*cell)
            d = math.hypot(x - box.x_m, y - box.y_m)
            h = side / 2
            if (
                d < 0.5
                or d > 4.0
                or scene.start_region.intersects(Rect(x - h, y - h, x + h, y + h))
            ):
                continue
            if not (planner.square(x, y, side) & planner.grid.static).any():
                (near if d <= 1.5 else far).append((x, y))
        assert len(near) >= 4
        for x, y in near[:: max(len(near) // 4, 1)][:4]:
            assert planner.length_with(planner.square(x, y, side)) == math.inf, (scene.name, x, y)
        assert any(
            planner.length_with(planner.square(x, y, side)) < math.inf for x, y in far[::3]
        ), scene.name


# --------------------------------------------------------------------------- doorways


def test_doorways_widths_and_boxes_at_doors(sets, planners) -> None:
    walls_seen = set()
    for scene in sets["doorways"]:
        planner = planners[scene.name]
        doors = scene.properties["doors"]
        walls_seen.add(len(doors))
        for wall, widths in zip(doors, scene.properties["door_widths_m"], strict=True):
            for rect, width in zip(wall, widths, strict=True):
                door = Rect(*rect)
                run = planner.free_run_m(*door.center)
                assert 0.8 - 1e-9 <= width <= 1.2 + 1e-9
                assert abs(run - width) < 1e-6, scene.name
        box = scene.boxes[0]
        door = [Rect(*d) for d in doors[scene.properties["box_doors"][0]]]
        gap = min(
            math.hypot(
                max(d.x_min - box.x_m, 0, box.x_m - d.x_max),
                max(d.y_min - box.y_m, 0, box.y_m - d.y_max),
            )
            for d in door
        )
        assert gap <= (0.0 if scene.properties["in_doorway"][0] else 1.0), scene.name
        x, y = scene.properties["stock_pose_m"]
        square = planner.square(x, y, max(box.size_x_m, box.size_y_m))
        assert planner.length_with(square) <= 1.1 * planner.path.length_m, scene.name
    assert walls_seen == {1, 2, 3}
    in_door = [s.properties["in_doorway"][0] for s in sets["doorways"]]
    assert any(in_door) and not all(in_door)


def test_doorways_box_in_a_doorway_blocks_it_and_several_boxes_fit(sets, planners) -> None:
    scene = family_scene("doorways", 0, config=DoorwaysConfig(doors=(3, 3), boxes=2))
    planner = Planner(scene)
    assert len(scene.properties["doors"]) == 3 and len(scene.boxes) == 2
    assert all(planner.touches(m) for m in planner.grid.box_masks)
    only_one_door = [
        s
        for s in sets["doorways"]
        if s.properties["in_doorway"][0] and all(len(w) == 1 for w in s.properties["doors"])
    ]
    assert only_one_door
    for s in only_one_door:
        p = planners[s.name]
        assert p.length_with(p.grid.box_masks[0]) == math.inf, s.name


# --------------------------------------------------------------------------- stools


def test_stools_many_small_movables_some_on_the_path(sets, planners) -> None:
    for scene in sets["stools"]:
        planner = planners[scene.name]
        assert 6 <= len(scene.boxes) <= 15
        for box in scene.boxes:
            assert 0.3 <= box.size_x_m <= 0.4 and 0.3 <= box.size_y_m <= 0.4
        masks = planner.grid.box_masks
        assert sum(m.sum() for m in masks) == planner.grid.boxes_union.sum()  # no overlaps
        on_path = [planner.touches(m) for m in masks]
        assert sum(on_path) == scene.properties["on_path"] >= 1
        # Named in the order met: those on the path first.
        assert on_path == sorted(on_path, reverse=True)


# --------------------------------------------------------------------------- names, errors


def test_names_resolve_to_family_scenes(sets) -> None:
    assert parse_family_scene_name("borderline_007") == ("borderline", 0, 7)
    assert parse_family_scene_name("borderline_s3_007") == ("borderline", 3, 7)
    assert parse_family_scene_name("corridor_alcove_012") == ("corridor_alcove", 0, 12)
    for name in ("b", "borderline", "borderline_x", "train_1", "kitchen_001"):
        assert parse_family_scene_name(name) is None
        assert scene_from_family_name(name) is None
    scene = scene_from_family_name("doorways_004")
    assert scene is not None and scene.to_dict() == sets["doorways"][4].to_dict()
    names = set_scene_names("corridor_alcove", 3, seed=2)
    assert names == ["corridor_alcove_s2_000", "corridor_alcove_s2_001", "corridor_alcove_s2_002"]
    assert len(set_scene_names("borderline")) == 200  # issue 12: >= 200 episodes per strategy


def test_bad_requests_raise_one_line_errors() -> None:
    with pytest.raises(SceneError, match="unknown scene family"):
        benchmark_set("kitchens", 2)
    with pytest.raises(SceneError, match=">= 0"):
        family_scene("stools", -1)
    with pytest.raises(SceneError, match="takes a BorderlineConfig"):
        family_scene("borderline", 0, config=DoorwaysConfig())
    with pytest.raises(ParamsError, match="detour_ratio"):
        BorderlineConfig(detour_ratio=(2.0, 1.5))

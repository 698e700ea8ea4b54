"""`namo import-scene`: namosim scenarios (both forms) and map_server maps -> scene files.

The scenario files in ``tests/data/namosim`` are namosim's own (MIT, licence beside
them). Every one either becomes a scene that loads and validates, or is refused with one
line that says why, writing nothing. ``NAMOSIM_SOURCE=<namosim checkout>`` extends the
sweep to every scenario file of namosim's repository (held-out ones excepted).
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from namo_cli.errors import NamoInputError
from namo_cli.params import Params, with_overrides
from namo_cli.scenes import polygon as poly
from namo_cli.scenes.raster import rasterize_scene, validate_scene
from namo_cli.scenes.registry import resolve_scene
from namo_cli.scenes.scene import Scene, load_scene_file
from stages import import_scene

DATA = Path(__file__).resolve().parents[1] / "data" / "namosim"
HELD_OUT = ("willow_garage_center_small", "intersections")

#: Each shipped test file and what the import must say: "ok" or a part of the refusal.
VERDICTS = {
    "minimal_stilman_2005.svg": "start_region has no pose where the robot (radius 0.25 m) fits",
    "1_robot_2_obstacles.svg": "ok",
    "1_robot_2_goals.svg": "start_region has no pose where the robot (radius 0.25 m) fits",
    "robot_starts_in_collision.svg": "start_region lies in a static obstacle",
    "two_rooms.svg": "ok",
    "tiny_square_world.svg": "no robot",
    "willow_garage_multi_shape.svg": "ok",
    "citi_ing/namo.yaml": "ok",
    "citi_ing/citi_ing.yaml": "ok",
    "citi_ing/citi_ing.svg": "it is the SVG layer of namo.yaml: import that",
}


def test_no_held_out_scenario_is_in_the_test_data() -> None:
    names = [p.name for p in DATA.rglob("*")]
    assert not [n for n in names if any(h in n for h in HELD_OUT)]
    assert (DATA / "LICENSE").read_text().startswith("MIT License")


def imported(tmp_path: Path, rel: str, params: Params | None = None) -> tuple[Scene, dict]:
    out = tmp_path / "out" / (Path(rel).stem + ".yaml")
    summary = import_scene.run(params or Params(), tmp_path / "art", DATA / rel, out)
    return load_scene_file(out), summary


@pytest.mark.parametrize("rel", sorted(VERDICTS))
def test_each_file_imports_or_is_refused_in_one_line(tmp_path: Path, rel: str) -> None:
    verdict = VERDICTS[rel]
    out = tmp_path / "out" / "scene.yaml"
    if verdict == "ok":
        summary = import_scene.run(Params(), tmp_path / "art", DATA / rel, out)
        scene = load_scene_file(out)
        validate_scene(scene, 0.25, 0.025)
        assert summary["written"][0] == str(out)
        assert all(Path(p).is_file() for p in summary["written"])
        assert scene.properties["source"]["file"] == Path(rel).name
        return
    with pytest.raises(NamoInputError) as info:
        import_scene.run(Params(), tmp_path / "art", DATA / rel, out)
    text = str(info.value)
    assert verdict in text and "\n" not in text
    assert text.startswith(f"cannot import {DATA / rel}: ")
    assert not (tmp_path / "out").exists()  # a refusal writes nothing


def test_an_svg_scenario_in_centimetres_with_y_flipped(tmp_path: Path) -> None:
    small = with_overrides(Params(), ["robot.radius_m=0.07"])
    scene, summary = imported(tmp_path, "minimal_stilman_2005.svg", small)
    # viewBox 151.86 x 147.25 user units = centimetres.
    assert (scene.width_m, scene.height_m) == pytest.approx((1.5186302, 1.4725102))
    # The robot star is centred at (16.75, 28.06) cm, y down: (0.1675, 1.1919) m y up.
    assert scene.start_region.center == pytest.approx((0.1675, 1.1919), abs=2e-3)
    assert summary["source_robot_radius_m"] == pytest.approx(0.0738, abs=1e-3)
    (box,) = scene.boxes
    assert (box.name, box.is_polygon) == ("movable_box", False)
    assert (box.x_m, box.y_m) == pytest.approx((0.55468, 1.18921), abs=1e-4)
    assert (box.size_x_m, box.size_y_m) == pytest.approx((0.1511811, 0.1511811))
    # wall_top, M 151.86,0 H 0 v 5.59: the strip y 1.4166..1.4725 m.
    grid = rasterize_scene(scene, 0.025)
    assert grid.static[grid.spec.world_to_cell(0.75, 1.45)]
    assert not grid.static[grid.spec.world_to_cell(0.75, 1.38)]
    assert scene.static_map is None and scene.static


def test_multi_shape_movables_become_polygons_and_rotated_boxes(tmp_path: Path) -> None:
    scene, summary = imported(tmp_path, "willow_garage_multi_shape.svg")
    assert len(scene.boxes) == 19
    polygons = sorted(b.name for b in scene.boxes if b.is_polygon)
    assert polygons == [
        "pentagon_1", "pentagon_2", "pentagon_3", "triangle_1", "triangle_2", "triangle_3",
    ]  # fmt: skip
    assert any(abs(b.yaw_rad) > 0.1 for b in scene.boxes if not b.is_polygon)
    grid = rasterize_scene(scene, 0.025)
    for box, mask in zip(scene.boxes, grid.box_masks, strict=True):
        area = abs(poly.signed_area(box.footprint()))
        assert mask.sum() * 0.025**2 == pytest.approx(area, rel=0.15), box.name
    assert summary["static_rectangles"] > 0 and summary["static_image"]
    assert (tmp_path / "out" / "willow_garage_multi_shape.map.png").is_file()


def test_a_yaml_scenario_takes_its_map_layers_and_initial_pose(tmp_path: Path) -> None:
    scene, summary = imported(tmp_path, "citi_ing/namo.yaml")
    assert scene.name == "citi_ing" and summary["format"] == "namosim-yaml"
    assert (scene.width_m, scene.height_m) == pytest.approx((215 * 0.05, 242 * 0.05))
    assert scene.start_region.center == pytest.approx((6.6, 9.5))
    # The goal star is centred near pixel (148.1, 145.6): (7.41, 4.82) m.
    assert scene.goal_region.center == pytest.approx((7.41, 4.82), abs=0.02)
    assert [b.name for b in scene.boxes] == ["box_0", "box_0-6"]
    for b in scene.boxes:  # rotated squares, about 11 degrees
        assert not b.is_polygon and math.degrees(abs(b.yaw_rad)) == pytest.approx(11.0, abs=0.5)
    assert scene.static_map is not None and scene.static_map.occupied.shape == (242, 215)


def test_a_map_server_map_with_a_negative_origin_is_taken_whole(tmp_path: Path) -> None:
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(DATA / "citi_ing" / "citi_ing.png", src)
    data = yaml.safe_load((DATA / "citi_ing" / "citi_ing.yaml").read_text())
    data["origin"] = [-3.2, -1.5, 0.0]
    (src / "map.yaml").write_text(yaml.safe_dump(data))
    out = tmp_path / "out" / "map_scene.yaml"
    summary = import_scene.run(Params(), tmp_path, src / "map.yaml", out)
    scene = load_scene_file(out)
    assert summary["format"] == "ros-map"
    assert scene.origin_m == (-3.2, -1.5)
    assert (scene.width_m, scene.height_m) == pytest.approx((10.75, 12.1))
    assert scene.static_map is not None and scene.static_map.extent_m == pytest.approx(
        (0.0, 0.0, 10.75, 12.1)
    )
    # The map is referred to where it is, with its own thresholds.
    assert yaml.safe_load(out.read_text())["static_map"] == str((src / "map.yaml").resolve())
    # Start and goal: far apart through the free space (this map's free_thresh of 0.25
    # makes map_saver's unknown grey free, so the way runs round the building).
    assert scene.properties["source"]["geodesic_m"] > 20.0
    assert math.dist(scene.start_region.center, scene.goal_region.center) > 2.0
    assert summary["boxes"] == 0
    validate_scene(scene, 0.25, 0.025)


def test_transforms_and_basic_shapes_are_applied(tmp_path: Path) -> None:
    svg = tmp_path / "t.svg"
    svg.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 400 300">'
        '<namo_config cell_size_cm="2"><agent agent_id="robot_0"><goal goal_id="goal_0"/>'
        "</agent></namo_config>"
        '<g transform="translate(100,50)">'
        '<rect id="crate" type="movable" x="100" y="100" width="40" height="20"'
        ' transform="rotate(90 120 110)"/></g>'
        '<path id="w" type="wall" d="M 0,0 H 400 V 10 H 0 Z"/>'
        '<circle id="robot_0" cx="50" cy="250" r="20"/>'
        '<circle id="goal_0" cx="350" cy="250" r="20"/></svg>'
    )
    small = with_overrides(Params(), ["robot.radius_m=0.15"])
    import_scene.run(small, tmp_path, svg, tmp_path / "t.yaml")
    scene = load_scene_file(tmp_path / "t.yaml")
    (crate,) = scene.boxes
    # rotate(90) about its centre (120, 110), then translate(100, 50): centre (220, 160) cm,
    # y down; 0.2 m along y now.
    assert (crate.x_m, crate.y_m) == pytest.approx((2.2, 1.4))
    assert sorted([crate.size_x_m, crate.size_y_m]) == pytest.approx([0.2, 0.4])
    assert np.ptp(crate.corners()[:, 1]) == pytest.approx(0.4)
    assert scene.start_region.center == pytest.approx((0.5, 0.5), abs=1e-3)
    assert scene.static == (scene.static[0],) and scene.static[0].y_min == pytest.approx(2.9)


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("a.txt", "x", "unknown format '.txt'"),
        ("b.yaml", "name: x\nsize_m: [1, 1]\nstart_region: [0, 0, 1, 1]\n", "already a namo scene"),
        ("c.yaml", "- 1\n", "neither a namosim scenario"),
        ("d.svg", "<svg", "not well-formed XML"),
        ("e.svg", '<svg xmlns="http://www.w3.org/2000/svg"><namo_config/></svg>', "viewBox"),
        ("f.yaml", "map_yaml: nowhere.yaml\n", "not found"),
    ],
)
def test_bad_sources_are_one_line(tmp_path: Path, name: str, content: str, message: str) -> None:
    (tmp_path / name).write_text(content)
    with pytest.raises(NamoInputError) as info:
        import_scene.run(Params(), tmp_path, tmp_path / name, tmp_path / "o.yaml")
    assert message in str(info.value) and "\n" not in str(info.value)


def _namosim_files() -> list[Path]:
    root = os.environ.get("NAMOSIM_SOURCE")
    if not root:
        return []
    files = sorted(Path(root).glob("tests/**/*.svg")) + sorted(Path(root).glob("tests/**/*.yaml"))
    return [f for f in files if not any(h in str(f) for h in HELD_OUT)]


@pytest.mark.skipif(not _namosim_files(), reason="NAMOSIM_SOURCE (a namosim checkout) unset")
def test_every_namosim_scenario_imports_or_says_why(tmp_path: Path) -> None:
    results = {}
    for i, path in enumerate(_namosim_files()):
        out = tmp_path / f"s{i}.yaml"
        try:
            import_scene.run(Params(), tmp_path, path, out)
            validate_scene(resolve_scene(str(out)), 0.25, 0.025)
            results[path.name] = "ok"
        except NamoInputError as exc:
            assert "\n" not in str(exc)
            results[path.name] = str(exc)
    assert sum(v == "ok" for v in results.values()) >= 20
    assert np.all([isinstance(v, str) for v in results.values()])

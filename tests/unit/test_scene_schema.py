"""The scene YAML schema and geometric validation: each fault is one clear SceneError."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from namo_cli.errors import SceneError
from namo_cli.scenes.raster import rasterize_scene, validate_scene
from namo_cli.scenes.registry import resolve_scene, scene_data_dir
from namo_cli.scenes.scene import load_scene_file, scene_from_dict

R, RES = 0.25, 0.025

GOOD: dict[str, Any] = {
    "name": "tiny",
    "kind": "custom",
    "description": "a wall with a gap",
    "size_m": [4.0, 3.0],
    "static": [[2.0, 0.0, 2.1, 1.8]],
    "boxes": [
        {
            "name": "b1",
            "center_m": [2.05, 2.4],
            "size_m": [0.4, 0.4],
            "yaw_rad": 0.0,
            "mass_kg": 5.0,
        },
    ],
    "start_region": [0.3, 0.3, 1.0, 1.0],
    "goal_region": [3.0, 0.3, 3.7, 1.0],
    "properties": {"detour": "none"},
}


def variant(**changes: Any) -> dict[str, Any]:
    data = copy.deepcopy(GOOD)
    for key, value in changes.items():
        if value is None:
            del data[key]
        else:
            data[key] = value
    return data


def test_good_scene_parses_and_validates() -> None:
    scene = scene_from_dict(GOOD)
    grid = validate_scene(scene, R, RES)
    assert grid.static.shape == (120, 160)
    assert scene.box("b1").x_m == 2.05


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (variant(colour="red"), "scene file t.yaml: unknown key 'colour' (known: name,"),
        (variant(goal_region=None), "scene file t.yaml: missing key 'goal_region'"),
        (variant(size_m=None), "missing key 'size_m'"),
        (variant(static=[[2.0, 0.0, 1.0, 1.8]]), "static[0]: must have x_max > x_min"),
        (variant(static=[[2.0, 0.0, 2.1]]), "static[0]: must be a list of 4 numbers"),
        (variant(static="walls"), "static: must be a list or empty, got 'walls'"),
        (variant(start_region=[0.3, "a", 1.0, 1.0]), "start_region[1]: must be a number, got 'a'"),
        (variant(kind="outdoor"), "kind: must be one of"),
        (variant(name="two words"), "name: must be an identifier"),
        (variant(size_m=[4.0, 0.1]), "size_m[1]: must be >= 0.5, got 0.1"),
        (variant(size_m=[float("nan"), 3.0]), "size_m[0]: must be finite, got nan"),
        (
            variant(boxes=[GOOD["boxes"][0], dict(GOOD["boxes"][0], center_m=[3.0, 2.4])]),
            "boxes[1].name: 'b1' is used twice",
        ),
        (variant(boxes=[dict(GOOD["boxes"][0], colour=1)]), "boxes[0]: unknown key 'colour'"),
        (variant(boxes=[{"name": "b"}]), "boxes[0]: needs exactly one form: center_m + size_m"),
        (
            variant(boxes=[dict(GOOD["boxes"][0], size_m=[0.4, -0.1])]),
            "boxes[0].size_m[1]: must be > 0, got -0.1",
        ),
        (variant(boxes=[dict(GOOD["boxes"][0], mass_kg=0)]), "boxes[0].mass_kg: must be > 0"),
        (
            variant(boxes=[{"polygon_m": [[0, 0], [1, 1], [1, 0], [0, 1]]}]),
            "boxes[0].polygon_m: two edges cross",
        ),
        (
            variant(boxes=[{"polygon_m": [[0, 0], [1, 1]]}]),
            "boxes[0].polygon_m: must have at least 3 vertices, got 2",
        ),
        (
            variant(boxes=[{"polygon_m": [[0, 0], [1, 0], [1, 0], [0, 1]]}]),
            "boxes[0].polygon_m: a vertex is repeated",
        ),
        (
            variant(boxes=[dict(GOOD["boxes"][0], polygon_m=[[0, 0], [1, 0], [0, 1]])]),
            "boxes[0]: needs exactly one form",
        ),
        (variant(properties=[1, 2]), "properties: must be a mapping or empty"),
        (variant(static_map=3), "static_map: must be a string or empty, got 3"),
    ],
)
def test_schema_faults_name_the_file_and_the_key(data: dict[str, Any], message: str) -> None:
    with pytest.raises(SceneError) as info:
        scene_from_dict(data, source="scene file t.yaml")
    text = str(info.value)
    assert message in text
    assert text.startswith("scene file t.yaml: ")
    assert "\n" not in text


def test_a_bad_file_is_named_in_the_error(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    data = variant(boxes=[dict(GOOD["boxes"][0], size_m=[0.4, 0.0])])
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(SceneError, match=r"^scene file .*mine\.yaml: boxes\[0\]\.size_m\[1\]: "):
        load_scene_file(path)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        # The start region overlaps the wall [2.0, 2.1] x [0, 1.8].
        (variant(start_region=[1.8, 0.3, 2.3, 1.0]), "start_region lies in a static obstacle"),
        (variant(goal_region=[3.0, 0.3, 4.2, 1.0]), "goal_region leaves the bounds"),
        (
            variant(boxes=[dict(GOOD["boxes"][0], center_m=[3.9, 2.4])]),
            "box 'b1' leaves the bounds",
        ),
        (
            variant(boxes=[dict(GOOD["boxes"][0], center_m=[2.05, 1.0])]),
            "box 'b1' lies in a static obstacle",
        ),
        (
            variant(boxes=[dict(GOOD["boxes"][0], center_m=[0.6, 0.6])]),
            "start_region overlaps a movable box",
        ),
        # 0.3 m between the outer wall and the static wall: no room for a 0.25 m robot.
        (
            variant(
                static=[[0.0, 0.3, 4.0, 0.4], [2.0, 0.4, 2.1, 1.8]],
                start_region=[0.5, 0.02, 1.0, 0.28],
            ),
            "start_region has no pose where the robot",
        ),
    ],
)
def test_geometric_faults_name_the_problem(data: dict[str, Any], message: str) -> None:
    scene = scene_from_dict(data)
    with pytest.raises(SceneError) as info:
        validate_scene(scene, R, RES)
    assert message in str(info.value)
    assert "scene 'tiny'" in str(info.value)


def test_unknown_scene_name_lists_the_known_ones() -> None:
    with pytest.raises(SceneError, match=r"unknown scene 'g'.*known: train_1") as info:
        resolve_scene("g")
    assert "C" in str(info.value) and "\n" not in str(info.value)


def test_a_yaml_that_is_not_a_mapping_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(SceneError, match="a scene must be a mapping"):
        load_scene_file(path)
    path.write_text("name: [unclosed\n")
    with pytest.raises(SceneError, match=r"list\.yaml: malformed YAML at line"):
        load_scene_file(path)
    with pytest.raises(SceneError, match="not found"):
        load_scene_file(tmp_path / "absent.yaml")


def test_round_trip_through_yaml_gives_the_same_scene() -> None:
    scene = scene_from_dict(GOOD)
    text = yaml.safe_dump(scene.to_dict(), sort_keys=False)
    again = scene_from_dict(yaml.safe_load(text))
    assert again.to_dict() == scene.to_dict()
    assert again.to_dict()["boxes"][0]["center_m"] == [2.05, 2.4]


@pytest.mark.parametrize("name", ["f", "C", "train_3"])
def test_round_trip_of_shipped_scenes(name: str) -> None:
    scene = resolve_scene(name)
    again = scene_from_dict(yaml.safe_load(yaml.safe_dump(scene.to_dict())))
    assert again.to_dict() == scene.to_dict()
    np.testing.assert_array_equal(
        rasterize_scene(again, 0.05).static, rasterize_scene(scene, 0.05).static
    )


def test_round_trip_keeps_a_static_map(tmp_path: Path) -> None:
    scene = load_scene_file(scene_data_dir() / "examples" / "office.yaml")
    assert scene.static_map is not None
    dumped = tmp_path / "copy.yaml"
    dumped.write_text(yaml.safe_dump(scene.to_dict()))
    again = load_scene_file(dumped)
    assert again.static_map is not None
    np.testing.assert_array_equal(again.static_map.occupied, scene.static_map.occupied)
    assert again.to_dict() == scene.to_dict()


def _keys_without_description(node: Any, path: str = "") -> list[str]:
    """Every property of the schema (at any depth) that lacks a description."""
    missing = []
    if isinstance(node, dict):
        for key, sub in node.get("properties", {}).items():
            if not (isinstance(sub, dict) and sub.get("description")):
                missing.append(f"{path}{key}")
            missing += _keys_without_description(sub, f"{path}{key}.")
        for name, sub in node.get("$defs", {}).items():
            missing += _keys_without_description(sub, f"$defs.{name}.")
    return missing


def test_the_shipped_schema_is_valid_and_documents_every_key() -> None:
    from jsonschema import Draft202012Validator

    from namo_cli.scenes.schema import scene_schema

    schema = scene_schema()
    Draft202012Validator.check_schema(schema)
    assert _keys_without_description(schema) == []
    top = schema["properties"]
    assert set(top) == {
        "name", "kind", "description", "size_m", "origin_m", "static", "static_map",
        "boxes", "start_region", "goal_region", "properties",
    }  # fmt: skip
    # The design-intent keys the shipped scenes use are documented too.
    assert {"detour", "expected", "boxes"} <= set(top["properties"]["properties"])
    assert set(schema["$defs"]["box"]["properties"]) == {
        "name", "center_m", "size_m", "yaw_rad", "mass_kg", "polygon_m", "outline_m",
    }  # fmt: skip


def test_every_shipped_scene_file_passes_the_schema() -> None:
    from namo_cli.scenes.registry import PAPER_SCENES
    from namo_cli.scenes.schema import check_scene_data

    files = [scene_data_dir() / f for f in PAPER_SCENES.values()]
    files.append(scene_data_dir() / "examples" / "office.yaml")
    for path in files:
        check_scene_data(yaml.safe_load(path.read_text()), str(path))


def test_polygon_boxes_in_either_frame_load_to_the_same_footprint() -> None:
    tri = [[2.6, 2.2], [3.2, 2.3], [2.8, 2.8]]
    scene = scene_from_dict(variant(boxes=[{"name": "t", "polygon_m": tri}]))
    box = scene.box("t")
    assert box.is_polygon
    np.testing.assert_allclose(sorted(box.footprint().tolist()), sorted(tri), atol=1e-12)
    again = scene_from_dict(yaml.safe_load(yaml.safe_dump(scene.to_dict())))
    assert again == scene
    assert "outline_m" in scene.to_dict()["boxes"][0]

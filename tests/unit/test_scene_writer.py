"""The scene writer: Scene -> YAML text that loads back to the same scene."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from namo_cli.errors import SceneError
from namo_cli.scenes.raster import rasterize_scene
from namo_cli.scenes.registry import PAPER_SCENES, resolve_scene, scene_data_dir
from namo_cli.scenes.rosmap import save_ros_map
from namo_cli.scenes.scene import MovableBox, load_scene_file
from namo_cli.scenes.writer import scene_to_yaml, write_scene_file

OFFICE = scene_data_dir() / "examples" / "office.yaml"


@pytest.mark.parametrize("name", [*PAPER_SCENES, str(OFFICE)])
def test_every_shipped_scene_round_trips_exactly(tmp_path: Path, name: str) -> None:
    scene = resolve_scene(name)
    again = load_scene_file(write_scene_file(scene, tmp_path / "s.yaml"))
    assert again == scene
    assert again is not scene


def test_scenes_differing_in_one_float_are_unequal() -> None:
    scene = resolve_scene("e")
    box = dataclasses.replace(scene.boxes[0], x_m=np.nextafter(scene.boxes[0].x_m, 9.0))
    assert dataclasses.replace(scene, boxes=(box,)) != scene
    assert dataclasses.replace(scene, properties={}) != scene
    assert hash(dataclasses.replace(scene, properties={})) == hash(scene)


def test_polygon_boxes_and_an_origin_round_trip(tmp_path: Path) -> None:
    base = resolve_scene("e")
    concave = [[3.0, 4.0], [3.6, 4.1], [3.55, 4.3], [3.2, 4.25], [3.1, 4.6]]
    boxes = (
        *base.boxes,
        MovableBox.from_polygon("tri", [[1.0, 4.5], [1.5, 4.6], [1.2, 5.1]]),
        MovableBox.from_polygon("hook", concave, mass_kg=3.5),
    )
    scene = dataclasses.replace(base, boxes=boxes, origin_m=(-2.5, 0.75))
    text = scene_to_yaml(scene)
    assert "origin_m: [-2.5, 0.75]" in text
    again = load_scene_file(write_scene_file(scene, tmp_path / "p.yaml"))
    assert again == scene
    for a, b in zip(again.boxes, scene.boxes, strict=True):
        np.testing.assert_array_equal(a.footprint(), b.footprint())
    np.testing.assert_array_equal(
        rasterize_scene(again, 0.025).box_masks[2], rasterize_scene(scene, 0.025).box_masks[2]
    )


def test_the_text_reads_like_the_hand_written_files(tmp_path: Path) -> None:
    text = scene_to_yaml(resolve_scene("a"), header="first line\nsecond line")
    lines = text.splitlines()
    assert lines[:3] == ["# first line", "# second line", "name: a"]
    assert "size_m: [8.0, 6.0]" in lines
    assert "  - [1.3, 1.2, 3.6, 1.3]" in lines  # one rectangle per line
    box = next(line for line in lines if "box1" in line)
    assert box.startswith("  - {name: box1, center_m: [5.0, 0.6], size_m: [0.4, 0.4]")
    assert yaml.safe_load(text)["properties"]["expected"] == "removal"


def test_a_static_map_is_referred_to_relative_to_the_file(tmp_path: Path) -> None:
    occupied = np.zeros((20, 30), dtype=bool)
    occupied[:, 15] = True
    (tmp_path / "maps").mkdir()
    save_ros_map(tmp_path / "maps" / "m.yaml", occupied, 0.1)
    (tmp_path / "s.yaml").write_text(
        "name: onmap\nsize_m: [3.0, 2.0]\nstatic_map: maps/m.yaml\n"
        "start_region: [0.3, 0.3, 0.9, 0.9]\ngoal_region: [2.0, 0.3, 2.6, 0.9]\n"
    )
    scene = load_scene_file(tmp_path / "s.yaml")
    written = write_scene_file(scene, tmp_path / "out" / "copy.yaml")
    assert yaml.safe_load(written.read_text())["static_map"] == str(tmp_path / "maps" / "m.yaml")
    beside = write_scene_file(scene, tmp_path / "copy.yaml")
    assert yaml.safe_load(beside.read_text())["static_map"] == "maps/m.yaml"
    assert load_scene_file(beside) == scene == load_scene_file(written)


def test_the_writer_refuses_what_the_loader_would(tmp_path: Path) -> None:
    bad = dataclasses.replace(resolve_scene("e"), name="two words")
    with pytest.raises(SceneError, match=r"scene 'two words': name: must be an identifier"):
        write_scene_file(bad, tmp_path / "bad.yaml")
    assert not (tmp_path / "bad.yaml").exists()
    with pytest.raises(SceneError, match="is a folder"):
        write_scene_file(resolve_scene("e"), tmp_path)


def test_a_written_scene_file_has_the_usual_permissions(tmp_path: Path) -> None:
    umask = os.umask(0o022)
    try:
        path = write_scene_file(resolve_scene("a"), tmp_path / "s.yaml")
    finally:
        os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o644  # not mkstemp's 0600

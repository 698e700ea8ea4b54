"""`namo scene new`: a seeded procedural layout written as a scene file that loads back."""

from __future__ import annotations

from pathlib import Path

import pytest

from namo_cli.errors import ParamsError, SceneError
from namo_cli.params import Params
from namo_cli.scenes.raster import validate_scene
from namo_cli.scenes.registry import resolve_scene
from namo_cli.scenes.scene import load_scene_file
from stages import scene_new

SMALL = {"width_m": 6.0, "height_m": 5.0}


def test_scene_new_writes_a_scene_that_loads_and_validates(tmp_path: Path) -> None:
    out = tmp_path / "layouts" / "my layout.yaml"
    summary = scene_new.run(Params(), tmp_path / "art", 3, out, boxes=2)
    scene = load_scene_file(out)
    assert summary["scene"] == scene.name == "my_layout"
    assert scene.kind == "procedural" and len(scene.boxes) == 2
    assert (scene.width_m, scene.height_m) == (8.0, 6.0)
    assert scene.properties["generator"]["seed"] == 3
    assert scene.properties["generator"]["options"] == {"boxes": 2}
    validate_scene(scene, 0.25, 0.025)
    # Every command resolves it by its path.
    assert resolve_scene(str(out)) == scene
    assert out.read_text().startswith("# Procedural layout written by `namo scene new --seed 3")
    assert not (tmp_path / "art").exists()


def test_the_same_seed_gives_the_same_scene(tmp_path: Path) -> None:
    a = tmp_path / "a.yaml"
    b = tmp_path / "b.yaml"
    c = tmp_path / "c.yaml"
    scene_new.run(Params(), tmp_path, 5, a, name="s", **SMALL)
    scene_new.run(Params(), tmp_path, 5, b, name="s", **SMALL)
    scene_new.run(Params(), tmp_path, 6, c, name="s", **SMALL)
    assert load_scene_file(a) == load_scene_file(b)
    assert load_scene_file(a).static != load_scene_file(c).static


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"boxes": 9}, ParamsError, "maps.procedural.boxes' must be <= 5"),
        ({"colour": 1}, ParamsError, "unknown parameter 'maps.procedural.colour'"),
        ({"width_m": "wide"}, ParamsError, "maps.procedural.width_m' must be a number"),
        ({"out_path": Path("x.txt")}, SceneError, "ending in .yaml"),
    ],
)
def test_bad_generator_options_are_one_line(
    tmp_path: Path, kwargs: dict, error: type, message: str
) -> None:
    args = {"out_path": tmp_path / "x.yaml", **kwargs}
    with pytest.raises(error) as info:
        scene_new.run(Params(), tmp_path, 1, **args)
    assert message in str(info.value) and "\n" not in str(info.value)

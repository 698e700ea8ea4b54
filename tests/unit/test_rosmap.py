"""ROS map_server maps as static scene parts: thresholds, negate, flip, resampling, faults."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from skimage import io

from namo_cli.errors import SceneError
from namo_cli.scenes.raster import rasterize_scene
from namo_cli.scenes.registry import scene_data_dir
from namo_cli.scenes.rosmap import classify_pixels, load_ros_map, save_ros_map
from namo_cli.scenes.scene import load_scene_file

MAP_KEYS = (
    "resolution: 0.05\norigin: [0.0, 0.0, 0.0]\noccupied_thresh: 0.65\n"
    "free_thresh: 0.196\nnegate: {negate}\n"
)


def write_pgm(path: Path, pixels: np.ndarray) -> Path:
    """A binary PGM with ``pixels`` (uint8, row 0 = top of the picture)."""
    h, w = pixels.shape
    path.write_bytes(f"P5\n{w} {h}\n255\n".encode() + pixels.astype(np.uint8).tobytes())
    return path


def write_map(tmp_path: Path, pixels: np.ndarray, negate: int = 0, extra: str = "") -> Path:
    write_pgm(tmp_path / "m.pgm", pixels)
    yaml_path = tmp_path / "m.yaml"
    yaml_path.write_text("image: m.pgm\n" + MAP_KEYS.format(negate=negate) + extra)
    return yaml_path


def test_classify_pixels_applies_both_thresholds() -> None:
    # p = (255 - v) / 255: 0 -> 1.0, 80 -> 0.69, 100 -> 0.61, 205 -> 0.196, 210 -> 0.18, 254
    values = np.array([[0, 80, 100, 205, 210, 254]], dtype=float)
    occupied, free = classify_pixels(values, "trinary", False, 0.65, 0.196)
    assert occupied.tolist() == [[True, True, False, False, False, False]]
    assert free.tolist() == [[False, False, False, False, True, True]]
    occupied, free = classify_pixels(values, "trinary", False, 0.5, 0.19)
    assert occupied.tolist() == [[True, True, True, False, False, False]]
    assert free.tolist() == [[False, False, False, False, True, True]]


def test_classify_pixels_raw_mode_reads_percent_and_unknown() -> None:
    values = np.array([[0, 10, 50, 90, 100, 255]], dtype=float)
    occupied, free = classify_pixels(values, "raw", False, 0.65, 0.196)
    assert occupied.tolist() == [[False, False, False, True, True, False]]
    assert free.tolist() == [[True, True, False, False, False, False]]


def test_unknown_counts_as_obstacle(tmp_path: Path) -> None:
    pixels = np.array([[254, 205, 0]], dtype=np.uint8)  # free, unknown, occupied
    image = load_ros_map(write_map(tmp_path, pixels))
    assert image.occupied.tolist() == [[False, True, True]]


def test_negate_swaps_black_and_white(tmp_path: Path) -> None:
    pixels = np.array([[0, 255]], dtype=np.uint8)
    assert load_ros_map(write_map(tmp_path, pixels)).occupied.tolist() == [[True, False]]
    assert load_ros_map(write_map(tmp_path, pixels, negate=1)).occupied.tolist() == [[False, True]]


def test_rows_are_flipped_so_row_zero_is_lowest_y(tmp_path: Path) -> None:
    pixels = np.full((3, 4), 254, dtype=np.uint8)
    pixels[0, 1] = 0  # the top row of the picture: highest y
    image = load_ros_map(write_map(tmp_path, pixels))
    assert image.occupied.shape == (3, 4)
    assert np.argwhere(image.occupied).tolist() == [[2, 1]]
    assert image.resolution_m == 0.05
    assert (image.origin_x_m, image.origin_y_m) == (0.0, 0.0)


def test_rgb_png_is_averaged(tmp_path: Path) -> None:
    rgb = np.zeros((1, 2, 3), dtype=np.uint8)
    rgb[0, 0] = (254, 254, 254)
    rgb[0, 1] = (0, 0, 60)
    io.imsave(tmp_path / "c.png", rgb, check_contrast=False)
    (tmp_path / "c.yaml").write_text("image: c.png\n" + MAP_KEYS.format(negate=0))
    assert load_ros_map(tmp_path / "c.yaml").occupied.tolist() == [[False, True]]


def test_save_then_load_round_trips(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    occupied = rng.random((7, 9)) < 0.3
    unknown = (rng.random((7, 9)) < 0.2) & ~occupied
    save_ros_map(tmp_path / "r.yaml", occupied, 0.1, (0.5, 1.0), unknown=unknown)
    image = load_ros_map(tmp_path / "r.yaml")
    np.testing.assert_array_equal(image.occupied, occupied | unknown)
    assert (image.resolution_m, image.origin_x_m, image.origin_y_m) == (0.1, 0.5, 1.0)


def _scene_on_map(tmp_path: Path, map_res: float) -> Path:
    n = round(4.0 / map_res)
    occupied = np.zeros((n, n), dtype=bool)
    occupied[round(2.0 / map_res), round(1.0 / map_res)] = True  # x 1.0.., y 2.0..
    save_ros_map(tmp_path / "map.yaml", occupied, map_res)
    scene = tmp_path / "s.yaml"
    scene.write_text(
        "name: onmap\nsize_m: [4.0, 4.0]\nstatic_map: map.yaml\n"
        "start_region: [3.0, 3.0, 3.6, 3.6]\ngoal_region: [3.0, 0.2, 3.6, 0.8]\n"
    )
    return scene


def _occupied_extent(scene_path: Path) -> tuple[np.ndarray, np.ndarray]:
    grid = rasterize_scene(load_scene_file(scene_path), 0.025)
    world = grid.spec.cells_to_world(np.argwhere(grid.static))
    return world.min(axis=0), world.max(axis=0)


def test_resampling_puts_an_occupied_pixel_at_its_world_place(tmp_path: Path) -> None:
    lo, hi = _occupied_extent(_scene_on_map(tmp_path, 0.05))
    # The 0.05 m pixel [1.0, 1.05] x [2.0, 2.05] covers exactly the 2 x 2 fine cells there.
    np.testing.assert_allclose(lo, [1.0125, 2.0125])
    np.testing.assert_allclose(hi, [1.0375, 2.0375])


def test_resampling_a_coarse_map_puts_the_pixel_at_its_world_place(tmp_path: Path) -> None:
    lo, hi = _occupied_extent(_scene_on_map(tmp_path, 0.1))
    np.testing.assert_allclose(lo, [1.0125, 2.0125])
    np.testing.assert_allclose(hi, [1.0875, 2.0875])


def test_shipped_office_map_is_small_and_has_walls() -> None:
    examples = scene_data_dir() / "examples"
    assert (examples / "office_map.pgm").stat().st_size < 50_000
    image = load_ros_map(examples / "office_map.yaml")
    assert image.occupied.shape == (160, 200)  # 8 m x 10 m at 0.05 m/px
    # Outside the building is unknown, hence obstacle; the corridor (y 3.5-4.7) is free.
    assert image.occupied[0, :].all() and image.occupied[:, 0].all()
    corridor_row = round(4.1 / 0.05)
    assert not image.occupied[corridor_row, round(1.0 / 0.05) : round(9.0 / 0.05)].any()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("- not\n- a mapping\n", "must be a mapping"),
        ("image: m.pgm\n: [\n", "malformed YAML"),
        ("image: m.pgm\nresolution: 0.05\n", "missing map key 'origin'"),
        ("image: m.pgm\n" + MAP_KEYS.format(negate=0) + "colour: red\n", "unknown map key"),
        (
            "image: m.pgm\n" + MAP_KEYS.format(negate=0).replace("0.05", "-1"),
            "'resolution' must be positive",
        ),
        (
            "image: m.pgm\n" + MAP_KEYS.format(negate=0).replace("0.05", "fine"),
            "'resolution' must be a finite number",
        ),
        (
            "image: m.pgm\n" + MAP_KEYS.format(negate=0).replace("[0.0, 0.0, 0.0]", "[1, 2]"),
            "'origin' must be [x, y, yaw]",
        ),
        (
            "image: m.pgm\n" + MAP_KEYS.format(negate=0).replace("[0.0, 0.0, 0.0]", "[0, 0, 0.3]"),
            "rotated map",
        ),
        (
            "image: m.pgm\n"
            + MAP_KEYS.format(negate=0).replace("free_thresh: 0.196", "free_thresh: 0.9"),
            "free_thresh <= occupied_thresh",
        ),
        ("image: m.pgm\n" + MAP_KEYS.format(negate=2), "'negate' must be 0 or 1"),
        ("image: m.pgm\n" + MAP_KEYS.format(negate=0) + "mode: fuzzy\n", "'mode' must be one of"),
        ("image: missing.pgm\n" + MAP_KEYS.format(negate=0), "not found"),
        ("image: 3\n" + MAP_KEYS.format(negate=0), "'image' must be a file name"),
    ],
)
def test_faults_are_one_line_scene_errors(tmp_path: Path, content: str, message: str) -> None:
    write_pgm(tmp_path / "m.pgm", np.full((2, 2), 254, dtype=np.uint8))
    (tmp_path / "m.yaml").write_text(content)
    with pytest.raises(SceneError) as info:
        load_ros_map(tmp_path / "m.yaml")
    assert message in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # imageio probing its plugins
def test_missing_yaml_and_corrupt_image_are_scene_errors(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match="not found"):
        load_ros_map(tmp_path / "absent.yaml")
    (tmp_path / "bad.pgm").write_bytes(b"this is not an image")
    (tmp_path / "bad.yaml").write_text("image: bad.pgm\n" + MAP_KEYS.format(negate=0))
    with pytest.raises(SceneError, match=r"cannot read map image bad\.pgm") as info:
        load_ros_map(tmp_path / "bad.yaml")
    assert "\n" not in str(info.value)


def test_scene_with_a_broken_map_reference_fails_cleanly(tmp_path: Path) -> None:
    scene = tmp_path / "s.yaml"
    scene.write_text(
        "name: s\nsize_m: [4, 4]\nstatic_map: nowhere.yaml\n"
        "start_region: [0.2, 0.2, 0.8, 0.8]\ngoal_region: [3.0, 3.0, 3.6, 3.6]\n"
    )
    with pytest.raises(SceneError, match=r"nowhere\.yaml not found"):
        load_scene_file(scene)


def _negative_origin_map(tmp_path: Path) -> Path:
    occupied = np.zeros((40, 60), dtype=bool)  # 3 m x 2 m at 0.05 m/px
    occupied[10, 5] = True  # map frame x -2.0 + 0.25.., y -1.0 + 0.5..
    save_ros_map(tmp_path / "neg.yaml", occupied, 0.05, (-2.0, -1.0), image_suffix=".png")
    return tmp_path / "neg.yaml"


def test_a_png_map_round_trips(tmp_path: Path) -> None:
    image = load_ros_map(_negative_origin_map(tmp_path))
    assert (tmp_path / "neg.png").is_file()
    assert image.occupied.shape == (40, 60) and np.argwhere(image.occupied).tolist() == [[10, 5]]
    assert (image.origin_x_m, image.origin_y_m) == (-2.0, -1.0)


def test_a_negative_origin_map_is_taken_whole_through_origin_m(tmp_path: Path) -> None:
    _negative_origin_map(tmp_path)
    scene_path = tmp_path / "s.yaml"
    scene_path.write_text(
        "name: neg\nsize_m: [3.0, 2.0]\norigin_m: [-2.0, -1.0]\nstatic_map: neg.yaml\n"
        "start_region: [0.3, 1.2, 0.9, 1.8]\ngoal_region: [2.2, 0.2, 2.8, 0.8]\n"
    )
    scene = load_scene_file(scene_path)
    assert scene.origin_m == (-2.0, -1.0)
    assert scene.static_map is not None
    assert scene.static_map.extent_m == (0.0, 0.0, 3.0, 2.0)
    grid = rasterize_scene(scene, 0.025)
    # The occupied pixel, map frame [-1.75, -1.70] x [-0.5, -0.45], is at scene [0.25, 0.30]
    # x [0.5, 0.55]: nothing was cropped or moved.
    world = grid.spec.cells_to_world(np.argwhere(grid.static))
    np.testing.assert_allclose(world.min(axis=0), [0.2625, 0.5125])
    np.testing.assert_allclose(world.max(axis=0), [0.2875, 0.5375])


def test_a_map_beyond_the_bounds_is_refused_with_the_fix(tmp_path: Path) -> None:
    _negative_origin_map(tmp_path)
    scene_path = tmp_path / "s.yaml"
    scene_path.write_text(
        "name: neg\nsize_m: [3.0, 2.0]\nstatic_map: neg.yaml\n"
        "start_region: [0.3, 1.2, 0.9, 1.8]\ngoal_region: [2.2, 0.2, 2.8, 0.8]\n"
    )
    with pytest.raises(SceneError) as info:
        load_scene_file(scene_path)
    text = str(info.value)
    assert text.startswith(f"scene file {scene_path}: static_map: the map covers x -2.000..1.000")
    assert "set origin_m: [-2, -1] and size_m: [3, 2]" in text and "\n" not in text

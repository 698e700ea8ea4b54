"""Stage ``import-scene``: a floor plan from another tool -> a namo scene file.

``namo import-scene FILE --out PATH`` reads

* a namosim SVG scenario (``.svg`` with ``<namo_config>``), walls as rectangles where
  they are rectilinear and as an occupancy image where not;
* a namosim YAML scenario (``.yaml`` naming ``map_yaml`` and ``svg_file``): its map, its
  SVG layers of movables, goals and robots;
* a ROS map_server map (``.yaml`` with ``image``, ``resolution``, ``origin``), any origin,
  negative included: the scene covers the whole image (``origin_m`` = the map's origin,
  nothing cropped), and its start and goal are the two places of the free space farthest
  apart (:mod:`namo_cli.scenes.endpoints`), since a map alone has no task;

(:mod:`namo_cli.scenes.namosim` says how each is read), checks the scene as every command
will (``validate_scene`` with ``robot.radius_m`` and ``grid.resolution_m``), and only then
writes ``PATH`` and, when the static world is an image, ``<stem>.map.yaml`` + ``.png``
beside it. A scenario that cannot be a valid scene is refused with one line saying why;
nothing is written then.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from namo_cli.errors import SceneError
from namo_cli.params import Params
from namo_cli.scenes.endpoints import farthest_pair
from namo_cli.scenes.namosim import (
    ImportConfig,
    Imported,
    file_digest,
    read_namosim_svg,
    read_namosim_yaml,
    region_around,
    scene_name,
)
from namo_cli.scenes.occupancy import OccupancyImage
from namo_cli.scenes.raster import rasterize_scene, validate_scene
from namo_cli.scenes.rosmap import load_ros_map, save_ros_map
from namo_cli.scenes.scene import Rect, Scene, load_scene_file
from namo_cli.scenes.writer import write_scene_file

STAGE = "import-scene"
FORMATS: tuple[str, ...] = ("namosim-svg", "namosim-yaml", "ros-map")


class ImportRefusedError(SceneError):
    """A scenario that cannot become a valid namo scene (the message says why)."""


def detect_format(source: Path) -> str:
    """``namosim-svg``, ``namosim-yaml`` or ``ros-map``, from the file's suffix and keys.

    Raises:
        ImportRefusedError: Another kind of file.
    """
    suffix = source.suffix.lower()
    if suffix == ".svg":
        return "namosim-svg"
    if suffix in (".yaml", ".yml"):
        try:
            data = yaml.safe_load(source.read_text(encoding="utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError):
            raise ImportRefusedError("malformed YAML") from None
        if isinstance(data, dict) and "map_yaml" in data:
            return "namosim-yaml"
        if isinstance(data, dict) and "image" in data and "resolution" in data:
            return "ros-map"
        if isinstance(data, dict) and "size_m" in data and "start_region" in data:
            raise ImportRefusedError("already a namo scene file: use it as it is")
        raise ImportRefusedError(
            "a YAML that is neither a namosim scenario (map_yaml) nor a map_server map (image)"
        )
    raise ImportRefusedError(
        f"unknown format '{suffix or source.name}' (known: a namosim .svg or .yaml "
        "scenario, a map_server .yaml)"
    )


def _ros_map_parts(source: Path, params: Params) -> Imported:
    """A bare map_server map: the whole image, a start and a goal far apart."""
    image = load_ros_map(source.resolve())
    x0, y0, x1, y1 = image.extent_m
    size = (x1 - x0, y1 - y0)
    # The scene frame's (0, 0) at the image's lower-left corner: origin_m = (x0, y0).
    placed = image.shifted(-x0, -y0)
    full = Rect(0.0, 0.0, *size)
    bare = Scene("bare", "custom", size[0], size[1], full, full, static_map=placed)
    grid = rasterize_scene(bare, params.grid.resolution_m)
    start, goal, dist = farthest_pair(grid.static, grid.spec, params.robot.radius_m)
    return Imported(
        size_m=size,
        static=[],
        occupied=None,
        image_resolution_m=image.resolution_m,
        origin_m=(x0, y0),
        boxes=[],
        start_m=start,
        goal_m=goal,
        robot_radius_m=params.robot.radius_m,
        source={
            "format": "ros-map",
            "file": source.name,
            "sha256_16": file_digest(source),
            "endpoints": "the two places of the free space farthest apart",
            "geodesic_m": round(dist, 3),
        },
        static_map=placed,
    )


def _map_path(out: Path) -> Path:
    return out.with_name(f"{out.stem}.map.yaml")


def assemble(parts: Imported, name: str, out: Path, params: Params, form: str) -> Scene:
    """The scene of imported parts, with its static map (if any) as it will be written.

    Args:
        parts: What the reader found.
        name: Scene name.
        out: The scene file it will be written to (the map goes beside it).
        params: ``grid.resolution_m`` sets the smallest region side.
        form: The source format.
    """
    floor = 2.0 * params.grid.resolution_m
    static_map = parts.static_map
    if parts.occupied is not None:
        ox, oy = parts.origin_m
        # The map as the scene will read it back: its file's origin is the source frame's,
        # shifted into the scene frame by origin_m.
        static_map = OccupancyImage(
            parts.occupied, parts.image_resolution_m, ox, oy, str(_map_path(out).resolve())
        ).shifted(-ox, -oy)
    radius = parts.robot_radius_m
    kind_note = {"namosim-svg": "namosim SVG", "namosim-yaml": "namosim YAML", "ros-map": "ROS map"}
    polygons = sum(b.is_polygon for b in parts.boxes)
    description = (
        f"Imported from the {kind_note[form]} scenario {parts.source['file']}: "
        f"{len(parts.boxes)} movable(s) ({polygons} polygon(s)), "
        f"{len(parts.static)} wall rectangle(s)"
        f"{', walls and map as an occupancy image' if parts.occupied is not None else ''}. "
        f"Start and goal: the squares inscribed in a robot disc of {radius:.3f} m there."
    )
    return Scene(
        name=name,
        kind="custom",
        width_m=parts.size_m[0],
        height_m=parts.size_m[1],
        start_region=region_around(*parts.start_m, radius, floor),
        goal_region=region_around(*parts.goal_m, radius, floor),
        static=tuple(parts.static),
        boxes=tuple(parts.boxes),
        description=description,
        static_map=static_map,
        properties={"source": parts.source},
        origin_m=parts.origin_m,
    )


def run(
    params: Params, root: Path, source: Path, out: Path, name: str | None = None
) -> dict[str, Any]:
    """Import ``source`` and write it as the scene file ``out``.

    Args:
        params: Validated parameters (``robot.radius_m`` and ``grid.resolution_m`` for the
            checks; the resolution of an image made from polygon walls).
        root: Artifacts root (unused: the scene goes where ``out`` says).
        source: A namosim ``.svg`` / ``.yaml`` scenario or a map_server ``.yaml``.
        out: The scene file to write (``.yaml``).
        name: Scene name; from the source's file name when None.

    Returns:
        Summary: format, scene name, written files, counts, namosim's robot radius.

    Raises:
        ImportRefusedError: One line: why the source cannot be a valid scene (nothing written).
    """
    del root
    source, out = Path(source), Path(out)
    if out.suffix not in (".yaml", ".yml"):
        raise ImportRefusedError(f"--out {out}: give a scene file name ending in .yaml")
    if not source.is_file():
        raise ImportRefusedError(f"cannot import {source}: not found")
    where = f"cannot import {source}"
    config = ImportConfig(resolution_m=params.grid.resolution_m)
    try:
        form = detect_format(source)
        if form == "namosim-svg":
            parts = read_namosim_svg(source, config)
        elif form == "namosim-yaml":
            parts = read_namosim_yaml(source, config)
        else:
            parts = _ros_map_parts(source, params)
    except SceneError as exc:
        raise ImportRefusedError(f"{where}: {exc}") from None
    default = source.parent.name if source.stem == "namo" else source.stem
    scene = assemble(parts, name or scene_name(Path(default)), out, params, form)
    try:
        validate_scene(scene, params.robot.radius_m, params.grid.resolution_m)
    except SceneError as exc:
        reason = str(exc).split(": ", 1)[-1]
        hint = ""
        if "fits" in reason and parts.robot_radius_m < params.robot.radius_m:
            r = math.floor(parts.robot_radius_m * 100) / 100
            hint = (
                f" (namosim's robot here: radius {parts.robot_radius_m:.3f} m; "
                f"--set robot.radius_m={r:g} imports it for a robot that small)"
            )
        raise ImportRefusedError(f"{where}: {reason}{hint}") from None
    written = []
    out.parent.mkdir(parents=True, exist_ok=True)
    if parts.occupied is not None:
        save_ros_map(
            _map_path(out),
            parts.occupied,
            parts.image_resolution_m,
            parts.origin_m,
            image_suffix=".png",
        )
        written += [str(_map_path(out)), str(_map_path(out).with_suffix(".png"))]
    header = (
        f"Imported by `namo import-scene {source.name}` ({form}); coordinates in metres,\n"
        "the scene frame's y up (SVG y down flipped). properties.source says from what."
    )
    write_scene_file(scene, out, header=header)
    again = load_scene_file(out)
    if again != scene:  # pragma: no cover - the writer's round trip is tested
        raise AssertionError(f"{out} does not load back to the imported scene")
    written.insert(0, str(out))
    return {
        "format": form,
        "scene": scene.name,
        "written": written,
        "size_m": [scene.width_m, scene.height_m],
        "origin_m": list(scene.origin_m),
        "boxes": len(scene.boxes),
        "polygon_boxes": sum(b.is_polygon for b in scene.boxes),
        "static_rectangles": len(scene.static),
        "static_image": scene.static_map is not None,
        "source_robot_radius_m": parts.robot_radius_m,
        "not_imported": parts.source.get("not_imported", []),
    }

"""namosim scenarios (Renault et al., MIT) as namo scenes: both of its file forms.

**SVG form** (one ``.svg``): user units are centimetres (namosim divides the ``viewBox``
by 100, whatever ``width``/``height`` say); ``<path type="wall">`` are static polygons,
``<path type="movable">`` movable polygons; a ``<namo_config cell_size_cm=...>`` lists
the agents, each with its goals, by the ids of their paths (a ``<g>`` of that id with a
``type="shape"`` path inside is taken too); without agents, the paths whose id starts
with ``robot`` / ``goal`` are used. SVG y points down; scenes have y up, so
``y = (min_y + height - y_svg) / 100``.

**YAML form** (a namo ``.yaml`` naming ``map_yaml`` and ``svg_file``): a ROS map_server
map is the static world, read as namosim reads it (grey <= 220 is an obstacle, ``negate``
swaps; its ``origin`` does not move anything), and the SVG's ``movables_layer``,
``goals_layer`` and ``robots_layer`` give movables, goals and robots, in map pixels
(``x = x_svg * resolution``). An agent's ``initial_pose`` [m] wins over its drawn robot.

namo runs one robot: the first agent and its first goal are imported and the others are
listed in the scene's ``properties.source.not_imported``. The start and goal regions are
the squares inscribed in namosim's robot disc at its start and at its goal, so they are
free wherever namosim's robot fits; whether namo's robot (``robot.radius_m``, larger in
most namosim scenarios) fits there is the scene check's verdict. Movables that are
rectangles become rectangle boxes; the others polygon boxes.

Read here from namosim's documentation and scenario files (not its code): it is not a
dependency, and nothing of it is copied.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from namo_cli.errors import SceneError
from namo_cli.geometry.grid import GridSpec
from namo_cli.scenes import polygon as poly
from namo_cli.scenes.occupancy import OccupancyImage
from namo_cli.scenes.rosmap import read_map_pixels
from namo_cli.scenes.scene import MovableBox, Rect
from namo_cli.scenes.svg import SvgDocument, SvgShape, local, read_svg
from namo_cli.scenes.walls import WallConfig, walls_to_static

NAMOSIM_FREE_ABOVE = 220
"""namosim's map reading: a grey value above this is free, at or below an obstacle."""


@dataclass(frozen=True)
class ImportConfig:
    """What an import needs beyond the file.

    Attributes:
        resolution_m: Resolution of an occupancy image made from walls [m/px].
        mass_kg: Mass of every movable (namosim gives none) [kg].
        curve_step_m: Longest chord when flattening curved outlines [m].
        walls: How polygon walls become rectangles or image cells.
    """

    resolution_m: float = 0.025
    mass_kg: float = 5.0
    curve_step_m: float = 0.01
    walls: WallConfig = field(default_factory=WallConfig)


@dataclass
class Imported:
    """A scenario read into scene parts, before it is a validated scene.

    Attributes:
        size_m: ``(W, H)`` [m].
        static: Rectangles [m].
        occupied: ``(H, W) bool`` image of the static world beyond ``static``, or None.
        image_resolution_m: Its cell side [m/px].
        origin_m: The scene's ``(0, 0)`` in the source's map frame [m].
        boxes: The movables.
        start_m, goal_m: The robot's start and goal positions [m].
        robot_radius_m: namosim's robot radius in the file [m].
        source: What the scene's ``properties.source`` records.
        static_map: A map file the scene refers to as it is (already in the scene frame),
            instead of an image to write.
    """

    size_m: tuple[float, float]
    static: list[Rect]
    occupied: np.ndarray | None
    image_resolution_m: float
    origin_m: tuple[float, float]
    boxes: list[MovableBox]
    start_m: tuple[float, float]
    goal_m: tuple[float, float]
    robot_radius_m: float
    source: dict[str, Any]
    static_map: OccupancyImage | None = None


def file_digest(path: Path) -> str:
    """First 16 hex digits of the file's SHA-256 (recorded with an imported scene)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def region_around(x_m: float, y_m: float, radius_m: float, floor_m: float) -> Rect:
    """The square inscribed in the disc of ``radius_m`` at ``(x_m, y_m)`` (side at least
    ``floor_m``) [m]."""
    half = max(radius_m / math.sqrt(2.0), floor_m / 2.0)
    return Rect(x_m - half, y_m - half, x_m + half, y_m + half)


def _rings_m(shape: SvgShape, to_m: Any) -> list[np.ndarray]:
    return [to_m(r) for r in shape.rings if len(r) >= 3]


def _outer(shape: SvgShape, to_m: Any, what: str) -> np.ndarray:
    """The largest ring of a shape, in metres (a movable, robot or goal outline)."""
    rings = _rings_m(shape, to_m)
    if not rings:
        raise SceneError(f"{what} '{shape.id}' has no closed outline")
    return max(rings, key=lambda r: abs(poly.signed_area(r)))


def _disc(shape: SvgShape, to_m: Any, what: str) -> tuple[tuple[float, float], float]:
    """Centroid [m] and radius [m] (farthest vertex) of a robot or goal outline."""
    ring = _outer(shape, to_m, what)
    if abs(poly.signed_area(ring)) < 1e-12:
        raise SceneError(f"{what} '{shape.id}' has no area")
    cx, cy = poly.polygon_centroid(ring)
    return (cx, cy), float(np.hypot(ring[:, 0] - cx, ring[:, 1] - cy).max())


def _box(shape: SvgShape, to_m: Any, config: ImportConfig, taken: set[str]) -> MovableBox:
    ring = poly.drop_collinear(_outer(shape, to_m, "movable"))
    name = shape.id or f"box{len(taken) + 1}"
    if name in taken:
        raise SceneError(f"two movables are named '{name}'")
    taken.add(name)
    if len(ring) > 256:
        raise SceneError(f"movable '{name}' has {len(ring)} vertices (at most 256)")
    try:
        return MovableBox.from_polygon(name, ring, config.mass_kg)
    except SceneError as exc:
        raise SceneError(f"movable '{name}': {exc}") from None


def _shape_of(doc: SvgDocument, ident: str) -> SvgShape | None:
    """The outline drawn under ``ident``: the path of that id, or in the ``<g>`` of that
    id its ``type="shape"`` path (else its first path)."""
    found = doc.by_id(ident)
    if found is not None:
        return found
    inside = doc.groups.get(ident, [])
    for shape in inside:
        if shape.type == "shape":
            return shape
    return inside[0] if inside else None


def _agents(doc: SvgDocument) -> tuple[float | None, list[tuple[str, list[str]]]]:
    """``cell_size_cm`` and ``[(agent id, [goal ids])]`` from ``<namo_config>``."""
    assert doc.root is not None
    config = next((el for el in doc.root.iter() if local(str(el.tag)) == "namo_config"), None)
    if config is None:
        return None, []
    cell = None
    for key, value in config.attrib.items():
        if local(key) == "cell_size_cm":
            try:
                cell = float(value)
            except ValueError:
                raise SceneError(f"<namo_config> cell_size_cm is not a number: {value!r}") from None
    agents = []
    for el in config.iter():
        if local(str(el.tag)) != "agent":
            continue
        ident = next((v for k, v in el.attrib.items() if local(k) == "agent_id"), "")
        goals = [
            v
            for g in el.iter()
            if local(str(g.tag)) == "goal"
            for k, v in g.attrib.items()
            if local(k) == "goal_id"
        ]
        agents.append((ident, goals))
    return cell, agents


def _yaml_naming(svg: Path) -> Path | None:
    """A namosim YAML scenario beside ``svg`` whose ``svg_file`` is it, if any."""
    for candidate in sorted(svg.parent.glob("*.yaml")):
        try:
            data = yaml.safe_load(candidate.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError, UnicodeDecodeError):
            continue
        if isinstance(data, dict) and data.get("svg_file") == svg.name:
            return candidate
    return None


def read_namosim_svg(path: Path, config: ImportConfig) -> Imported:
    """A namosim SVG scenario as scene parts.

    Raises:
        SceneError: One line: no ``<namo_config>``, no robot or goal, a movable that is not
            a simple polygon, unreadable SVG.
    """
    doc = read_svg(path, step=config.curve_step_m * 100.0)
    if doc.root is None or not any(local(str(e.tag)) == "namo_config" for e in doc.root.iter()):
        owner = _yaml_naming(Path(path))
        raise SceneError(
            "no <namo_config> element: not a namosim SVG scenario"
            + (f"; it is the SVG layer of {owner.name}: import that" if owner else "")
        )
    x0, y0, w_cm, h_cm = doc.view_box

    def to_m(ring: np.ndarray) -> np.ndarray:
        return np.stack([(ring[:, 0] - x0) / 100.0, (y0 + h_cm - ring[:, 1]) / 100.0], axis=1)

    cell_cm, agents = _agents(doc)
    if not agents:
        robots = [s.id for s in doc.shapes if s.id.startswith("robot")]
        goals = [s.id for s in doc.shapes if s.id.startswith("goal")]
        agents = [(robots[0], goals[:1])] if robots else []
    if not agents:
        raise SceneError("no robot: <namo_config> lists no agent and no path id starts 'robot'")
    agent, goal_ids = agents[0]
    robot_shape = _shape_of(doc, agent)
    if robot_shape is None:
        raise SceneError(f"robot '{agent}' is not drawn (no path or group of that id)")
    if not goal_ids:
        raise SceneError(f"robot '{agent}' has no goal")
    goal_shape = _shape_of(doc, goal_ids[0])
    if goal_shape is None:
        raise SceneError(f"goal '{goal_ids[0]}' is not drawn (no path or group of that id)")
    start, radius = _disc(robot_shape, to_m, "robot")
    goal, _ = _disc(goal_shape, to_m, "goal")
    size = (w_cm / 100.0, h_cm / 100.0)
    walls = [_rings_m(s, to_m) for s in doc.shapes if s.type == "wall"]
    spec = GridSpec.covering(size[0], size[1], config.resolution_m)
    static, occupied = walls_to_static(walls, spec, config.walls)
    taken: set[str] = set()
    boxes = [_box(s, to_m, config, taken) for s in doc.shapes if s.type == "movable"]
    skipped = [f"agent {a}" for a, _ in agents[1:]] + [f"goal {g}" for g in goal_ids[1:]]
    source = {
        "format": "namosim-svg",
        "file": Path(path).name,
        "sha256_16": file_digest(path),
        "cell_size_cm": cell_cm,
        "robot": agent,
        "goal": goal_ids[0],
        "robot_radius_m": round(radius, 4),
        "walls": len(walls),
        "not_imported": skipped,
    }
    return Imported(
        size_m=size,
        static=static,
        occupied=occupied,
        image_resolution_m=config.resolution_m,
        origin_m=(0.0, 0.0),
        boxes=boxes,
        start_m=start,
        goal_m=goal,
        robot_radius_m=radius,
        source=source,
    )


def _mapping(path: Path, what: str) -> dict[str, Any]:
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SceneError(f"{what} {path} not found") from None
    except (yaml.YAMLError, UnicodeDecodeError):
        raise SceneError(f"{what} {path}: malformed YAML") from None
    if not isinstance(data, dict):
        raise SceneError(f"{what} {path}: not a mapping")
    return data


def _number(data: dict[str, Any], key: str, where: str) -> float:
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SceneError(f"{where}: '{key}' must be a finite number, got {value!r}")
    return float(value)


def read_namosim_yaml(path: Path, config: ImportConfig) -> Imported:
    """A namosim YAML scenario (map_server map + SVG layers) as scene parts.

    Raises:
        SceneError: One line: a missing or malformed file or key, no agent, no goal.
    """
    path = Path(path)  # the map's own resolution is kept: config.resolution_m is unused
    namo = _mapping(path, "namosim scenario")
    if not isinstance(namo.get("map_yaml"), str):
        raise SceneError("'map_yaml' must name the map_server YAML")
    map_path = path.parent / namo["map_yaml"]
    ros = _mapping(map_path, "map")
    where = f"map {map_path.name}"
    if not isinstance(ros.get("image"), str):
        raise SceneError(f"{where}: 'image' must name the map image")
    res = _number(ros, "resolution", where)
    if res <= 0:
        raise SceneError(f"{where}: 'resolution' must be positive, got {res}")
    origin = ros.get("origin", [0.0, 0.0, 0.0])
    if not isinstance(origin, list) or len(origin) < 2:
        raise SceneError(f"{where}: 'origin' must be [x, y, yaw], got {origin!r}")
    pixels = read_map_pixels(map_path.parent / ros["image"], where)
    occupied = pixels <= NAMOSIM_FREE_ABOVE
    if ros.get("negate") in (1, True):
        occupied = ~occupied
    occupied = np.ascontiguousarray(occupied[::-1])  # row 0 at the lowest y
    rows, cols = occupied.shape
    height_m = rows * res

    def to_m(ring: np.ndarray) -> np.ndarray:
        return np.stack([ring[:, 0] * res, height_m - ring[:, 1] * res], axis=1)

    agents = namo.get("agents") or []
    if not isinstance(agents, list) or not agents or not isinstance(agents[0], dict):
        raise SceneError("'agents' must list at least one agent")
    agent = agents[0]
    ident = str(agent.get("id", ""))
    doc = None
    if isinstance(namo.get("svg_file"), str):
        doc = read_svg(path.parent / namo["svg_file"], step=0.5)

    def layer(name: str) -> list[SvgShape]:
        return list(doc.groups.get(name, [])) if doc is not None else []

    radius = _number(agent, "radius", f"agent '{ident}'")
    pose = agent.get("initial_pose")
    if isinstance(pose, list) and len(pose) >= 2 and all(isinstance(v, (int, float)) for v in pose):
        start = (float(pose[0]), float(pose[1]))
    else:
        drawn = [s for s in layer("robots_layer") if s.attrs.get("agent_id") == ident]
        if not drawn:
            raise SceneError(f"agent '{ident}' has no initial_pose and no robot in robots_layer")
        start, _ = _disc(drawn[0], to_m, "robot")
    goals = [s for s in layer("goals_layer") if s.attrs.get("agent_id") == ident]
    if not goals:
        raise SceneError(f"agent '{ident}' has no goal in the SVG's goals_layer")
    goal, _ = _disc(goals[0], to_m, "goal")
    taken: set[str] = set()
    boxes = [_box(s, to_m, config, taken) for s in layer("movables_layer")]
    skipped = [f"agent {a.get('id')}" for a in agents[1:] if isinstance(a, dict)]
    skipped += [f"goal {g.id}" for g in goals[1:]]
    source = {
        "format": "namosim-yaml",
        "file": path.name,
        "sha256_16": file_digest(path),
        "map": map_path.name,
        "map_sha256_16": file_digest(map_path.parent / ros["image"]),
        "robot": ident,
        "goal": goals[0].id,
        "robot_radius_m": radius,
        "not_imported": skipped,
    }
    return Imported(
        size_m=(cols * res, height_m),
        static=[],
        occupied=occupied,
        image_resolution_m=res,
        origin_m=(float(origin[0]), float(origin[1])),
        boxes=boxes,
        start_m=start,
        goal_m=goal,
        robot_radius_m=radius,
        source=source,
    )


def scene_name(path: Path) -> str:
    """A scene name from a file name (characters outside ``[A-Za-z0-9_-]`` as ``_``)."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", Path(path).stem) or "imported"

"""Scenes: the data a NAMO task starts from, and reading them from scene files.

A scene file (YAML) holds, in metres and radians (every key is documented in the
package's JSON Schema, ``namo_cli/scenes/scene.schema.json``)::

    name: b
    kind: evaluation          # training | pybullet | evaluation | realistic | procedural | custom
    description: long corridor, the detour loops round the block
    size_m: [8.0, 6.0]        # the world is [0, W] x [0, H]; outside is wall
    static:                   # axis-aligned rectangles [x_min, y_min, x_max, y_max]
      - [0.0, 2.0, 8.0, 2.1]
    boxes:                    # movable obstacles: rectangles or polygons
      - {name: box1, center_m: [4.0, 1.0], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
      - {name: stool, polygon_m: [[5.0, 4.0], [5.4, 4.0], [5.2, 4.35]]}   # scene frame
    start_region: [0.3, 0.3, 1.0, 1.7]
    goal_region: [7.0, 0.3, 7.7, 1.7]
    static_map: office.yaml   # optional: a ROS map_server YAML (path relative to this file)
    origin_m: [0.0, 0.0]      # optional: the scene's (0, 0) in the map's frame
    properties: {detour: long}  # optional free-form design notes

``static`` and ``static_map`` may be combined: the map's occupied cells and the
rectangles are both obstacles. Loading checks the file against the schema, then the
geometry that a schema cannot express; every fault is one line naming the file and the
key (:mod:`namo_cli.scenes.schema`). :mod:`namo_cli.scenes.writer` writes scenes back.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from namo_cli.errors import SceneError
from namo_cli.scenes import polygon as poly
from namo_cli.scenes.occupancy import OccupancyImage
from namo_cli.scenes.schema import check_scene_data

__all__ = [
    "SCENE_KINDS",
    "MovableBox",
    "OccupancyImage",
    "Rect",
    "Scene",
    "SceneKind",
    "load_scene_file",
    "scene_from_dict",
]

SceneKind = Literal["training", "pybullet", "evaluation", "realistic", "procedural", "custom"]
SCENE_KINDS: tuple[str, ...] = (
    "training",
    "pybullet",
    "evaluation",
    "realistic",
    "procedural",
    "custom",
)


@dataclass(frozen=True)
class Rect:
    """Axis-aligned rectangle ``[x_min, x_max] x [y_min, y_max]`` [m]."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x_min + self.x_max) / 2.0, (self.y_min + self.y_max) / 2.0)

    @property
    def size(self) -> tuple[float, float]:
        return (self.x_max - self.x_min, self.y_max - self.y_min)

    def as_list(self) -> list[float]:
        return [self.x_min, self.y_min, self.x_max, self.y_max]

    def intersects(self, other: Rect) -> bool:
        return not (
            self.x_max <= other.x_min
            or other.x_max <= self.x_min
            or self.y_max <= other.y_min
            or other.y_max <= self.y_min
        )


Outline = tuple[tuple[float, float], ...]
"""Polygon vertices ``((x, y), ...)`` [m], counter-clockwise."""


def _outline_size(outline: Outline) -> tuple[float, float]:
    """Sides of the rectangle centred on the box frame's origin that holds ``outline``."""
    pts = np.asarray(outline, dtype=float)
    return float(2.0 * np.abs(pts[:, 0]).max()), float(2.0 * np.abs(pts[:, 1]).max())


@dataclass(frozen=True)
class MovableBox:
    """A movable obstacle (paper IV-A.1: its id is known): a rectangle or a polygon.

    A polygon box keeps its shape in its own frame (``outline_m``), so moving it means
    changing its pose only; its ``size_x_m`` / ``size_y_m`` are then the sides of the
    rectangle centred on the pose that holds the outline (what :meth:`corners` gives), a
    conservative stand-in for code that knows rectangles only.

    Attributes:
        name: Identifier, unique in the scene.
        x_m, y_m: Pose position [m]: a rectangle's centre; for a polygon made from scene
            vertices, the centre of its tightest bounding rectangle.
        size_x_m, size_y_m: Sides along the box's own axes [m] (0.3-0.5 m in the paper).
        yaw_rad: Orientation [rad].
        mass_kg: Mass [kg].
        outline_m: Polygon vertices in the box frame [m], counter-clockwise; None for a
            rectangle.
    """

    name: str
    x_m: float
    y_m: float
    size_x_m: float
    size_y_m: float
    yaw_rad: float = 0.0
    mass_kg: float = 5.0
    outline_m: Outline | None = None

    @classmethod
    def from_outline(
        cls,
        name: str,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        outline_m: Any,
        mass_kg: float = 5.0,
    ) -> MovableBox:
        """A polygon box from its pose and its box-frame vertices [m].

        Raises:
            SceneError: The outline is not a simple polygon (the message is the reason).
        """
        ring = poly.as_ring(outline_m)
        fault = poly.polygon_fault(ring)
        if fault:
            raise SceneError(fault)
        ring = poly.counter_clockwise(ring)
        outline = tuple((float(x), float(y)) for x, y in ring)
        sx, sy = _outline_size(outline)
        return cls(name, float(x_m), float(y_m), sx, sy, float(yaw_rad), float(mass_kg), outline)

    @classmethod
    def from_polygon(
        cls, name: str, vertices_m: Any, mass_kg: float = 5.0, keep_rectangles: bool = False
    ) -> MovableBox:
        """A box from scene-frame polygon vertices [m].

        The pose is the centre and yaw of the polygon's tightest bounding rectangle. A
        polygon that is a (rotated) rectangle becomes a rectangle box, simulated as a box
        like every other, unless ``keep_rectangles``.

        Raises:
            SceneError: Not a simple polygon (the message is the reason).
        """
        ring = poly.as_ring(vertices_m)
        fault = poly.polygon_fault(ring)
        if fault:
            raise SceneError(fault)
        rect = None if keep_rectangles else poly.as_rectangle(ring)
        if rect is not None:
            cx, cy, sx, sy, yaw = rect
            return cls(name, cx, cy, sx, sy, yaw, float(mass_kg))
        cx, cy, _sx, _sy, yaw = poly.min_area_rectangle(ring)
        local = poly.to_frame(poly.counter_clockwise(ring), cx, cy, yaw)
        return cls.from_outline(name, cx, cy, yaw, local, mass_kg)

    @property
    def is_polygon(self) -> bool:
        """Whether the box is a polygon (else a rectangle)."""
        return self.outline_m is not None

    def corners(self) -> np.ndarray:
        """``(4, 2)`` world corners [m] of the box's rectangle (a polygon's bounding one)."""
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        hx, hy = self.size_x_m / 2.0, self.size_y_m / 2.0
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.array([self.x_m, self.y_m])

    def footprint(self) -> np.ndarray:
        """``(N, 2)`` world vertices [m], counter-clockwise: the polygon, or the corners."""
        return self.footprint_at(self.x_m, self.y_m, self.yaw_rad)

    def footprint_at(self, x_m: float, y_m: float, yaw_rad: float) -> np.ndarray:
        """``(N, 2)`` world vertices [m] of the box moved to pose ``(x_m, y_m, yaw_rad)``."""
        if self.outline_m is None:
            return MovableBox("", x_m, y_m, self.size_x_m, self.size_y_m, yaw_rad).corners()
        return poly.from_frame(np.asarray(self.outline_m, dtype=float), x_m, y_m, yaw_rad)

    def bounding_rect(self) -> Rect:
        pts = self.footprint()
        return Rect(*pts.min(axis=0), *pts.max(axis=0))


@dataclass(frozen=True)
class Scene:
    """A NAMO task: static world, movable boxes, start and goal regions, bounds.

    Two scenes are equal when every field is (a static map by its pixels, source and
    place); the hash covers the hashable fields only.

    Attributes:
        origin_m: Where the scene frame's ``(0, 0)`` lies in the static map's own frame
            [m]; ``static_map`` is already shifted into the scene frame.
    """

    name: str
    kind: str
    width_m: float
    height_m: float
    start_region: Rect
    goal_region: Rect
    static: tuple[Rect, ...] = ()
    boxes: tuple[MovableBox, ...] = ()
    description: str = ""
    static_map: OccupancyImage | None = None
    properties: dict[str, Any] = field(default_factory=dict)
    origin_m: tuple[float, float] = (0.0, 0.0)

    def __hash__(self) -> int:
        # ``properties`` is a dict: equal scenes still hash alike without it.
        return hash((self.name, self.kind, self.width_m, self.height_m, self.boxes, self.static))

    def box(self, name: str) -> MovableBox:
        for b in self.boxes:
            if b.name == name:
                return b
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """The scene as YAML-ready data in the file's form (``static_map`` by its path).

        Polygon boxes are written in their box frame (``center_m``, ``yaw_rad``,
        ``outline_m``), so that reading the data back gives the same scene exactly.
        """
        out: dict[str, Any] = {
            "name": self.name,
            "kind": self.kind,
            "description": self.description,
            "size_m": [self.width_m, self.height_m],
            "static": [r.as_list() for r in self.static],
            "boxes": [_box_dict(b) for b in self.boxes],
            "start_region": self.start_region.as_list(),
            "goal_region": self.goal_region.as_list(),
        }
        if self.static_map is not None:
            out["static_map"] = self.static_map.source
        if self.origin_m != (0.0, 0.0):
            out["origin_m"] = [self.origin_m[0], self.origin_m[1]]
        if self.properties:
            out["properties"] = dict(self.properties)
        return out


def _box_dict(b: MovableBox) -> dict[str, Any]:
    if b.outline_m is None:
        return {
            "name": b.name,
            "center_m": [b.x_m, b.y_m],
            "size_m": [b.size_x_m, b.size_y_m],
            "yaw_rad": b.yaw_rad,
            "mass_kg": b.mass_kg,
        }
    return {
        "name": b.name,
        "center_m": [b.x_m, b.y_m],
        "yaw_rad": b.yaw_rad,
        "mass_kg": b.mass_kg,
        "outline_m": [[x, y] for x, y in b.outline_m],
    }


# --------------------------------------------------------------------------- parsing


def _rect(values: list[float], where: str) -> Rect:
    x0, y0, x1, y1 = (float(v) for v in values)
    if x1 <= x0 or y1 <= y0:
        raise SceneError(f"{where}: must have x_max > x_min and y_max > y_min, got {values!r}")
    return Rect(x0, y0, x1, y1)


def _box(raw: dict[str, Any], i: int, where: str) -> MovableBox:
    name = str(raw.get("name", f"box{i + 1}"))
    mass = float(raw.get("mass_kg", 5.0))
    try:
        if "polygon_m" in raw:
            return MovableBox.from_polygon(name, raw["polygon_m"], mass)
        cx, cy = (float(v) for v in raw["center_m"])
        yaw = float(raw.get("yaw_rad", 0.0))
        if "outline_m" in raw:
            return MovableBox.from_outline(name, cx, cy, yaw, raw["outline_m"], mass)
    except SceneError as exc:
        key = "polygon_m" if "polygon_m" in raw else "outline_m"
        raise SceneError(f"{where}.{key}: {exc}") from None
    sx, sy = (float(v) for v in raw["size_m"])
    return MovableBox(name, cx, cy, sx, sy, yaw, mass)


def _place_map(image: OccupancyImage, scene: dict[str, Any], where: str) -> OccupancyImage:
    """The map shifted into the scene frame; refused when it leaves the bounds."""
    ox, oy = scene["origin"]
    placed = image.shifted(-ox, -oy)
    x0, y0, x1, y1 = placed.extent_m
    w, h = scene["size"]
    slack = image.resolution_m  # one pixel: a map rounded to whole pixels still fits
    if x0 < -slack or y0 < -slack or x1 > w + slack or y1 > h + slack:
        # origin_m at the map's lower-left corner puts the map at the scene's (0, 0).
        raise SceneError(
            f"{where}: the map covers x {x0:.3f}..{x1:.3f}, y {y0:.3f}..{y1:.3f} m of the "
            f"scene, beyond its [0, {w:g}] x [0, {h:g}] (nothing is cropped); to take all of "
            f"it set origin_m: [{image.origin_x_m:g}, {image.origin_y_m:g}] and size_m: "
            f"[{x1 - x0:g}, {y1 - y0:g}]"
        )
    return placed


def scene_from_dict(data: Any, source: str = "scene", base_dir: Path | None = None) -> Scene:
    """Build a :class:`Scene` from parsed YAML, checking the schema (not the geometry).

    Args:
        data: The parsed mapping.
        source: Prefix of error messages, e.g. ``"scene file foo.yaml"``.
        base_dir: Directory against which a relative ``static_map`` path is resolved.

    Raises:
        SceneError: One line naming the source and the key path of the fault.
    """
    check_scene_data(data, source)
    width, height = (float(v) for v in data["size_m"])
    origin = tuple(float(v) for v in data.get("origin_m") or (0.0, 0.0))
    static = tuple(
        _rect(r, f"{source}: static[{i}]") for i, r in enumerate(data.get("static") or [])
    )
    boxes = tuple(
        _box(b, i, f"{source}: boxes[{i}]") for i, b in enumerate(data.get("boxes") or [])
    )
    seen: set[str] = set()
    for i, b in enumerate(boxes):
        if b.name in seen:
            raise SceneError(
                f"{source}: boxes[{i}].name: '{b.name}' is used twice; box names must be unique"
            )
        seen.add(b.name)
    static_map = None
    if data.get("static_map") is not None:
        from namo_cli.scenes.rosmap import load_ros_map

        map_path = Path(data["static_map"])
        if not map_path.is_absolute() and base_dir is not None:
            map_path = base_dir / map_path
        try:
            # Absolute, so that the scene written back (maps.parquet) finds its map anywhere.
            image = load_ros_map(map_path.resolve())
        except SceneError as exc:
            raise SceneError(f"{source}: static_map: {exc}") from None
        geometry = {"origin": origin, "size": (width, height)}
        static_map = _place_map(image, geometry, f"{source}: static_map")
    return Scene(
        name=data["name"],
        kind=data.get("kind", "custom"),
        width_m=width,
        height_m=height,
        start_region=_rect(data["start_region"], f"{source}: start_region"),
        goal_region=_rect(data["goal_region"], f"{source}: goal_region"),
        static=static,
        boxes=boxes,
        description=str(data.get("description") or ""),
        static_map=static_map,
        properties=dict(data.get("properties") or {}),
        origin_m=(origin[0], origin[1]),
    )


def load_scene_file(path: Path) -> Scene:
    """Read and schema-check a scene YAML file (``yaml.safe_load``).

    Raises:
        SceneError: ``scene file <path>: ...``: the file is missing, malformed, or fails
            the schema (one line, with the key path).
    """
    path = Path(path)
    where = f"scene file {path}"
    if not path.is_file():
        raise SceneError(f"{where} not found")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise SceneError(f"{where}: malformed YAML{at}") from None
    except UnicodeDecodeError:
        raise SceneError(f"{where}: not a text file") from None
    return scene_from_dict(data, source=where, base_dir=path.parent)

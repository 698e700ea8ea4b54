"""Scenes: the data a NAMO task starts from, their YAML schema and their validation.

A scene file (YAML) holds, in metres and radians::

    name: b
    kind: evaluation          # training | pybullet | evaluation | realistic | procedural | custom
    description: long corridor, the detour loops round the block
    size_m: [8.0, 6.0]        # the world is [0, W] x [0, H]; outside is wall
    static:                   # axis-aligned rectangles [x_min, y_min, x_max, y_max]
      - [0.0, 2.0, 8.0, 2.1]
    boxes:                    # movable obstacles; size along the box's own x and y
      - {name: box1, center_m: [4.0, 1.0], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
    start_region: [0.3, 0.3, 1.0, 1.7]
    goal_region: [7.0, 0.3, 7.7, 1.7]
    static_map: office.yaml   # optional: a ROS map_server YAML (path relative to this file)

``static`` and ``static_map`` may be combined: the map's occupied cells and the
rectangles are both obstacles.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from namo_cli.errors import SceneError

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


@dataclass(frozen=True)
class MovableBox:
    """A movable obstacle (paper IV-A.1: its id is known).

    Attributes:
        name: Identifier, unique in the scene.
        x_m, y_m: Centre [m].
        size_x_m, size_y_m: Sides along the box's own axes [m] (0.3-0.5 m in the paper).
        yaw_rad: Orientation [rad].
        mass_kg: Mass [kg].
    """

    name: str
    x_m: float
    y_m: float
    size_x_m: float
    size_y_m: float
    yaw_rad: float = 0.0
    mass_kg: float = 5.0

    def corners(self) -> np.ndarray:
        """``(4, 2)`` world corners [m]."""
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        hx, hy = self.size_x_m / 2.0, self.size_y_m / 2.0
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.array([self.x_m, self.y_m])

    def bounding_rect(self) -> Rect:
        pts = self.corners()
        return Rect(*pts.min(axis=0), *pts.max(axis=0))


@dataclass(frozen=True)
class OccupancyImage:
    """A static map read from a ROS map_server image, already thresholded.

    Attributes:
        occupied: ``(H, W) bool``, row 0 at the map's lowest y (flipped from the image).
        resolution_m: Cell side of the image [m/px].
        origin_x_m, origin_y_m: World position of the image's lower-left corner [m].
        source: The YAML file it came from.
    """

    occupied: np.ndarray
    resolution_m: float
    origin_x_m: float
    origin_y_m: float
    source: str = ""


@dataclass(frozen=True, eq=False)
class Scene:
    """A NAMO task: static world, movable boxes, start and goal regions, bounds."""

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

    def box(self, name: str) -> MovableBox:
        for b in self.boxes:
            if b.name == name:
                return b
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """The scene as YAML-ready data (``static_map`` by its source path)."""
        out: dict[str, Any] = {
            "name": self.name,
            "kind": self.kind,
            "description": self.description,
            "size_m": [self.width_m, self.height_m],
            "static": [r.as_list() for r in self.static],
            "boxes": [
                {
                    "name": b.name,
                    "center_m": [b.x_m, b.y_m],
                    "size_m": [b.size_x_m, b.size_y_m],
                    "yaw_rad": b.yaw_rad,
                    "mass_kg": b.mass_kg,
                }
                for b in self.boxes
            ],
            "start_region": self.start_region.as_list(),
            "goal_region": self.goal_region.as_list(),
        }
        if self.static_map is not None:
            out["static_map"] = self.static_map.source
        if self.properties:
            out["properties"] = dict(self.properties)
        return out


# --------------------------------------------------------------------------- parsing


def _number_list(data: Any, n: int, what: str) -> list[float]:
    if (
        not isinstance(data, (list, tuple))
        or len(data) != n
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in data)
    ):
        raise SceneError(f"{what} must be a list of {n} numbers, got {data!r}")
    values = [float(v) for v in data]
    if not all(np.isfinite(values)):
        raise SceneError(f"{what} must be finite, got {data!r}")
    return values


def _rect(data: Any, what: str) -> Rect:
    x0, y0, x1, y1 = _number_list(data, 4, what)
    if x1 <= x0 or y1 <= y0:
        raise SceneError(f"{what} must have x_max > x_min and y_max > y_min, got {data!r}")
    return Rect(x0, y0, x1, y1)


_TOP_KEYS = {
    "name",
    "kind",
    "description",
    "size_m",
    "static",
    "boxes",
    "start_region",
    "goal_region",
    "static_map",
    "properties",
}
_BOX_KEYS = {"name", "center_m", "size_m", "yaw_rad", "mass_kg"}


def scene_from_dict(data: Any, source: str = "scene", base_dir: Path | None = None) -> Scene:
    """Build a :class:`Scene` from parsed YAML, checking the schema (not the geometry).

    Args:
        data: The parsed mapping.
        source: Name used in error messages (usually the file path).
        base_dir: Directory against which a relative ``static_map`` path is resolved.

    Raises:
        SceneError: One line naming the file and the offending entry.
    """
    if not isinstance(data, dict):
        raise SceneError(f"{source}: a scene must be a mapping")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise SceneError(f"{source}: unknown scene key '{unknown[0]}'")
    for key in ("name", "size_m", "start_region", "goal_region"):
        if key not in data:
            raise SceneError(f"{source}: missing scene key '{key}'")
    name = data["name"]
    if (
        not isinstance(name, str)
        or not name
        or not name.replace("_", "").replace("-", "").isalnum()
    ):
        raise SceneError(f"{source}: name must be a non-empty identifier, got {name!r}")
    kind = data.get("kind", "custom")
    if kind not in SCENE_KINDS:
        raise SceneError(f"{source}: kind must be one of {list(SCENE_KINDS)}, got {kind!r}")
    width, height = _number_list(data["size_m"], 2, f"{source}: size_m")
    if not (0.5 <= width <= 200 and 0.5 <= height <= 200):
        raise SceneError(f"{source}: size_m must be between 0.5 and 200 m, got {data['size_m']!r}")
    static_raw = data.get("static") or []
    if not isinstance(static_raw, list):
        raise SceneError(f"{source}: static must be a list of rectangles")
    static = tuple(_rect(r, f"{source}: static[{i}]") for i, r in enumerate(static_raw))
    boxes_raw = data.get("boxes") or []
    if not isinstance(boxes_raw, list):
        raise SceneError(f"{source}: boxes must be a list")
    boxes = []
    for i, b in enumerate(boxes_raw):
        what = f"{source}: boxes[{i}]"
        if not isinstance(b, dict):
            raise SceneError(f"{what} must be a mapping")
        bad = sorted(set(b) - _BOX_KEYS)
        if bad:
            raise SceneError(f"{what}: unknown key '{bad[0]}'")
        if "center_m" not in b or "size_m" not in b:
            raise SceneError(f"{what} needs center_m and size_m")
        cx, cy = _number_list(b["center_m"], 2, f"{what}.center_m")
        sx, sy = _number_list(b["size_m"], 2, f"{what}.size_m")
        if sx <= 0 or sy <= 0:
            raise SceneError(f"{what}.size_m must be positive, got {b['size_m']!r}")
        yaw = _number_list([b.get("yaw_rad", 0.0)], 1, f"{what}.yaw_rad")[0]
        mass = _number_list([b.get("mass_kg", 5.0)], 1, f"{what}.mass_kg")[0]
        if mass <= 0:
            raise SceneError(f"{what}.mass_kg must be positive")
        box_name = str(b.get("name", f"box{i + 1}"))
        boxes.append(MovableBox(box_name, cx, cy, sx, sy, yaw, mass))
    if len({b.name for b in boxes}) != len(boxes):
        raise SceneError(f"{source}: box names must be unique")
    static_map = None
    if data.get("static_map") is not None:
        from namo_cli.scenes.rosmap import load_ros_map

        ref = data["static_map"]
        if not isinstance(ref, str):
            raise SceneError(f"{source}: static_map must be a path to a map_server YAML")
        map_path = Path(ref)
        if not map_path.is_absolute() and base_dir is not None:
            map_path = base_dir / map_path
        # Absolute, so that the scene written back (maps.parquet) finds its map anywhere.
        static_map = load_ros_map(map_path.resolve())
    properties = data.get("properties") or {}
    if not isinstance(properties, dict):
        raise SceneError(f"{source}: properties must be a mapping")
    description = data.get("description") or ""
    return Scene(
        name=name,
        kind=kind,
        width_m=width,
        height_m=height,
        start_region=_rect(data["start_region"], f"{source}: start_region"),
        goal_region=_rect(data["goal_region"], f"{source}: goal_region"),
        static=static,
        boxes=tuple(boxes),
        description=str(description),
        static_map=static_map,
        properties=dict(properties),
    )


def load_scene_file(path: Path) -> Scene:
    """Read and schema-check a scene YAML file (``yaml.safe_load``).

    Raises:
        SceneError: The file is missing, malformed, or fails the schema.
    """
    if not path.is_file():
        raise SceneError(f"scene file {path} not found")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise SceneError(f"{path}: malformed YAML") from exc
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: not a text file") from exc
    return scene_from_dict(data, source=str(path), base_dir=path.parent)

"""Seeded procedural layout families: named benchmark sets and test layouts.

Each family is a generator ``(rng, config) -> Scene`` with a frozen config of documented
defaults; :func:`benchmark_set` turns one into a named set. Scene ``i`` of a set is drawn
from its own generator, ``default_rng([seed, crc32(family), i])``, so it does not depend
on the set's size, and the name ``borderline_007`` (``borderline_s3_007`` for seed 3)
rebuilds it alone (:func:`scene_from_family_name`).

* ``borderline`` (issue 12): a corridor whose box blocks the shortest path at a narrowing,
  and a loop corridor round it whose length is tuned until the detour measures the drawn
  ratio (1.05x-3x the shortest path): removal is sometimes faster, sometimes slower.
  An alcove (or a wider part) beside the corridor, in view at detection, holds the box.
* ``doorways`` (issue 13): a row of rooms joined by 1-3 doorways with jambs; a box in or
  just before a doorway on the path, stock space in the room before it.
* ``corridor_alcove`` (issue 13): a 0.9 m corridor, no detour; the only room for the box
  is an alcove about 1 m beyond it, out of view at detection.
* ``stools`` (issue 13): a hall with 6-15 small movables, some on the path.

A layout is sketched in a frame ``(u, v)`` (u along the main way) as free rectangles
plus solid blocks standing in them; the walls are the free space's complement. One of the
eight axis symmetries then maps it into the world, so sets hold every orientation.
Checks (start and goal free at the planning clearance, first box on the static shortest
path and seen ahead, stock space) plan as the rest of the project does: A* on the static
map inflated by robot radius + clearance (0.25 + 0.03 m). A draw that fails is redrawn.
"""

from __future__ import annotations

import itertools
import math
import re
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.ndimage import distance_transform_edt
from skimage.draw import line

from namo_cli.errors import ParamsError, SceneError
from namo_cli.geometry.astar import GridPath, shortest_path
from namo_cli.geometry.inflate import inflate
from namo_cli.scenes.properties import region_cell
from namo_cli.scenes.raster import (
    SceneGrid,
    box_mask,
    rasterize_scene,
    rect_mask,
)
from namo_cli.scenes.scene import MovableBox, Rect, Scene

SNAP_M = 0.025  # layout coordinates lie on the 0.025 m grid, so widths rasterise exactly
Range = tuple[float, float]


@dataclass(frozen=True)
class FamilyConfig:
    """What every family checks its scenes against.

    Attributes:
        robot_radius_m: Robot disc radius [m] (the swept path's half-width).
        planning_radius_m: Radius + clearance the planner inflates by [m] (0.25 + 0.03).
        resolution_m: Grid cell side [m/px].
        detection_range_m: A box is detected within this range, in line of sight [m].
        stock_reach_m: A stock pose lies within this of the box centre [m].
        max_attempts: Draws before the generator gives up with a SceneError.
    """

    robot_radius_m: float = 0.25
    planning_radius_m: float = 0.28
    resolution_m: float = 0.025
    detection_range_m: float = 2.0
    stock_reach_m: float = 1.5
    max_attempts: int = 40

    def __post_init__(self) -> None:
        for key, value in vars(self).items():
            pairs = value if isinstance(value, tuple) and isinstance(value[0], tuple) else (value,)
            for pair in pairs:
                if isinstance(pair, tuple) and not (0 <= pair[0] <= pair[1]):
                    raise ParamsError(f"{type(self).__name__}.{key} must be a range 0 <= lo <= hi")
        if self.planning_radius_m < self.robot_radius_m:
            raise ParamsError(f"{type(self).__name__}.planning_radius_m is below robot_radius_m")


@dataclass(frozen=True)
class BorderlineConfig(FamilyConfig):
    """Issue 12's benchmark: detours from barely longer to three times the shortest path.

    Attributes:
        detour_ratio: Designed detour / shortest path, drawn uniformly. A box that blocks
            a corridor forces some detour: below ~1.05 the loop cannot be built short
            enough at these corridor widths.
        ratio_tolerance: The measured ratio lies within this of the designed one.
        corridor_width_m: Width of the corridor holding the box [m].
        lane_width_m: Width of the loop corridor (the detour) [m].
        riser_width_m: Width of the two passages from the corridor to the loop [m].
        corridor_length_m: Corridor length between the two end rooms [m].
        room_size_m: Side of the start and goal rooms [m].
        box_size_m: Box sides [m].
        box_yaw_max_rad: Box yaw off the corridor axis (the approach angle) [rad].
        max_gap_m: Widest free gap beside the box [m]; under twice the robot radius, so
            the box blocks; a cabinet narrows wider corridors to this.
        min_passage_m: The narrowing without the box is at least this wide [m].
        stock_distance_m: Box centre to the alcove centre, along the corridor [m].
        alcove_length_m: Alcove length along the corridor [m] (long ones are a wider part).
        alcove_depth_m: Alcove depth [m].
        speed_mps: Cruise speed for the recorded time figures [m/s].
        max_attempts: Layout draws per scene (low ratios need a few).
    """

    detour_ratio: Range = (1.05, 3.0)
    ratio_tolerance: float = 0.015
    corridor_width_m: Range = (0.9, 1.6)
    lane_width_m: Range = (0.9, 1.6)
    riser_width_m: Range = (0.9, 2.0)
    corridor_length_m: Range = (4.5, 8.0)
    room_size_m: Range = (1.4, 2.4)
    box_size_m: Range = (0.3, 0.5)
    box_yaw_max_rad: float = 0.35
    max_gap_m: float = 0.45
    min_passage_m: float = 0.9
    stock_distance_m: Range = (0.7, 1.5)
    alcove_length_m: Range = (0.7, 2.0)
    alcove_depth_m: Range = (0.6, 1.0)
    speed_mps: float = 0.5
    max_attempts: int = 80


@dataclass(frozen=True)
class DoorwaysConfig(FamilyConfig):
    """Issue 13: rooms in a row, joined by doorways with jambs.

    Attributes:
        doors: Number of doorways in the chain (rooms = doors + 1).
        boxes: Boxes placed, each at a different doorway (<= the fewest doors).
        door_width_m: Door opening [m].
        wall_thickness_m: Wall thickness [m].
        jamb_p: Chance that a doorway has jambs (blocks either side of the opening).
        jamb_depth_m: How far a jamb stands out of the wall [m].
        jamb_width_m: Jamb width along the wall [m].
        second_door_p: Chance that a wall has a second doorway (a detour).
        in_doorway_p: Chance that a box stands in the doorway rather than just before it.
        room_length_m: Room length along the chain [m].
        room_depth_m: Room depth across the chain [m].
        furniture_max: Furniture blocks against the walls of each room, at most.
        box_size_m: Box sides [m].
    """

    doors: tuple[int, int] = (1, 3)
    boxes: int = 1
    door_width_m: Range = (0.8, 1.2)
    wall_thickness_m: Range = (0.1, 0.25)
    jamb_p: float = 0.8
    jamb_depth_m: Range = (0.05, 0.15)
    jamb_width_m: Range = (0.08, 0.2)
    second_door_p: float = 0.25
    in_doorway_p: float = 0.6
    room_length_m: Range = (2.0, 3.5)
    room_depth_m: Range = (2.4, 4.0)
    furniture_max: int = 2
    box_size_m: Range = (0.3, 0.5)


@dataclass(frozen=True)
class CorridorAlcoveConfig(FamilyConfig):
    """Issue 13: a narrow corridor, no detour, the only stock space an alcove past the box.

    Attributes:
        corridor_width_m: Corridor width [m].
        corridor_length_m: Corridor length between the end rooms [m].
        room_size_m: Side of the start and goal rooms [m].
        box_from_start_m: Box centre at least this far into the corridor [m], so the
            start room is out of the stock reach.
        box_size_m: Box sides [m]; from 0.4 m a box set anywhere in a 0.9 m corridor
            closes it, so the alcove is the only room.
        box_yaw_max_rad: Box yaw off the corridor axis [rad].
        alcove_offset_m: Box centre to alcove centre along the corridor [m]; > 0 is beyond
            the box (farther from the start).
        alcove_length_m: Alcove length along the corridor [m].
        alcove_depth_m: Alcove depth [m].
        beyond_m: Corridor left past the alcove before the goal room [m], so the goal
            room is out of the stock reach too.
    """

    corridor_width_m: float = 0.9
    corridor_length_m: Range = (6.0, 8.0)
    room_size_m: Range = (1.6, 2.2)
    box_from_start_m: float = 3.0
    box_size_m: Range = (0.4, 0.5)
    box_yaw_max_rad: float = 0.15
    alcove_offset_m: float = 1.0
    alcove_length_m: float = 1.0
    alcove_depth_m: float = 1.0
    beyond_m: float = 1.5


@dataclass(frozen=True)
class RoomBehindConfig(FamilyConfig):
    """A corridor with no detour and no room for the box anywhere near it: the only stock
    space is the room the robot comes from, out of the proposer's reach.

    Attributes:
        corridor_width_m: Corridor width range [m]; below a box side plus the
            planner's width (0.4 + 2 x 0.28 m), so no pose in the corridor leaves it open.
        corridor_length_m: Corridor length between the end rooms [m].
        room_size_m: Side of the start and goal rooms [m].
        box_from_start_m: Box centre this far into the corridor [m]: beyond the
            proposer's reach (``stock_reach_m``) from the start room, within a dead-end
            search's (``stock.dead_end_window_px``: 4 m at 0.025 m/px).
        box_size_m: Box sides [m].
        box_yaw_max_rad: Box yaw off the corridor axis [rad].
    """

    corridor_width_m: Range = (0.85, 0.95)
    corridor_length_m: Range = (4.5, 6.0)
    room_size_m: Range = (1.6, 2.2)
    box_from_start_m: Range = (1.6, 3.0)
    box_size_m: Range = (0.4, 0.5)
    box_yaw_max_rad: float = 0.15


@dataclass(frozen=True)
class StoolsConfig(FamilyConfig):
    """Issue 13: a hall with many small movables scattered, some on the path.

    Attributes:
        hall_size_m: Hall length and depth ranges ``((lo, hi), (lo, hi))`` [m].
        stools: Number of movables.
        on_path: Of them, placed on the static shortest path.
        stool_size_m: Movable sides [m].
        pillars_max: Static pillars or tables in the hall, at most.
    """

    hall_size_m: tuple[Range, Range] = ((6.0, 10.0), (4.0, 7.0))
    stools: tuple[int, int] = (6, 15)
    on_path: tuple[int, int] = (1, 3)
    stool_size_m: Range = (0.3, 0.4)
    pillars_max: int = 3


# --------------------------------------------------------------------------- layout frame

Box4 = tuple[float, float, float, float]


def _q(x: float) -> float:
    return round(round(x / SNAP_M) * SNAP_M, 4)


def _u(rng: np.random.Generator, r: Range) -> float:
    return float(rng.uniform(r[0], r[1]))


@dataclass
class _Sketch:
    """A layout in the frame ``(u, v)``: free rectangles, solid blocks in them, regions,
    boxes ``(u, v, size_u, size_v, yaw)``, and named rectangles to carry to the world."""

    free: list[Box4] = field(default_factory=list)
    solid: list[Box4] = field(default_factory=list)
    start: Box4 = (0.0, 0.0, 0.0, 0.0)
    goal: Box4 = (0.0, 0.0, 0.0, 0.0)
    boxes: list[tuple[float, float, float, float, float]] = field(default_factory=list)
    marks: dict[str, Box4] = field(default_factory=dict)


@dataclass(frozen=True)
class _Frame:
    """Sketch -> world: shift to the origin, then one of the 8 axis symmetries (``op``)."""

    du: float
    dv: float
    length: float
    depth: float
    op: int

    @property
    def transpose(self) -> bool:
        return bool(self.op & 4)

    @property
    def size(self) -> tuple[float, float]:
        return (self.depth, self.length) if self.transpose else (self.length, self.depth)

    def point(self, u: float, v: float) -> tuple[float, float]:
        u, v = u + self.du, v + self.dv
        if self.op & 1:
            u = self.length - u
        if self.op & 2:
            v = self.depth - v
        return (v, u) if self.transpose else (u, v)

    def to_sketch(self, x: float, y: float) -> tuple[float, float]:
        """Inverse of :meth:`point`."""
        u, v = (y, x) if self.transpose else (x, y)
        if self.op & 2:
            v = self.depth - v
        if self.op & 1:
            u = self.length - u
        return u - self.du, v - self.dv

    def rect(self, r: Box4) -> Rect:
        (x0, y0), (x1, y1) = self.point(r[0], r[1]), self.point(r[2], r[3])
        return Rect(*(round(c, 4) for c in (min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))))

    def yaw(self, a: float) -> float:
        if self.op & 1:
            a = math.pi - a
        if self.op & 2:
            a = -a
        if self.transpose:
            a = math.pi / 2 - a
        return round((a + math.pi / 2) % math.pi - math.pi / 2, 4)  # a box is symmetric by pi


def _complement(free: list[Box4], length: float, depth: float) -> list[Box4]:
    """Rectangles covering ``[0, length] x [0, depth]`` minus the union of ``free``."""
    xs = sorted({0.0, length, *(c for r in free for c in (r[0], r[2]) if 0 < c < length)})
    ys = sorted({0.0, depth, *(c for r in free for c in (r[1], r[3]) if 0 < c < depth)})
    xi, yi = {x: i for i, x in enumerate(xs)}, {y: j for j, y in enumerate(ys)}
    occ = np.ones((len(ys) - 1, len(xs) - 1), dtype=bool)
    for r in free:
        occ[
            yi[max(r[1], 0.0)] : yi[min(r[3], depth)], xi[max(r[0], 0.0)] : xi[min(r[2], length)]
        ] = False
    out: list[Box4] = []
    opened: dict[tuple[int, int], int] = {}  # a run (i0, i1) and the band it started in
    for j in range(len(ys)):
        runs: set[tuple[int, int]] = set()
        if j < len(ys) - 1:
            cols = np.flatnonzero(np.diff(np.concatenate([[0], occ[j].astype(int), [0]])))
            runs = {(int(a), int(b)) for a, b in zip(cols[::2], cols[1::2], strict=True)}
        for run in [k for k in opened if k not in runs]:
            out.append((xs[run[0]], ys[opened.pop(run)], xs[run[1]], ys[j]))
        for run in runs - set(opened):
            opened[run] = j
    return out


def _realise(sk: _Sketch, op: int, name: str) -> tuple[Scene, _Frame]:
    rects = [*sk.free, sk.start, sk.goal]
    u0, v0 = min(r[0] for r in rects), min(r[1] for r in rects)
    u1, v1 = max(r[2] for r in rects), max(r[3] for r in rects)
    frame = _Frame(-u0, -v0, _q(u1 - u0), _q(v1 - v0), op)
    shifted = [(_q(r[0] - u0), _q(r[1] - v0), _q(r[2] - u0), _q(r[3] - v0)) for r in sk.free]
    walls = _complement(shifted, frame.length, frame.depth)
    back = _Frame(0.0, 0.0, frame.length, frame.depth, op)  # walls are already shifted
    boxes = []
    for i, (u, v, su, sv, yaw) in enumerate(sk.boxes):
        x, y = frame.point(u, v)
        boxes.append(MovableBox(f"box{i + 1}", round(x, 4), round(y, 4), su, sv, frame.yaw(yaw)))
    width, height = frame.size
    scene = Scene(
        name=name,
        kind="procedural",
        width_m=width,
        height_m=height,
        start_region=frame.rect(sk.start),
        goal_region=frame.rect(sk.goal),
        static=tuple(back.rect(w) for w in walls) + tuple(frame.rect(s) for s in sk.solid),
        boxes=tuple(boxes),
    )
    return scene, frame


def _region(rng: np.random.Generator, room: Box4, margin: float = 0.3) -> Box4:
    """A square region of 0.6-0.8 m inside ``room``, ``margin`` from its walls."""
    side = min(_u(rng, (0.6, 0.8)), room[2] - room[0] - 2 * margin, room[3] - room[1] - 2 * margin)
    u = _q(_u(rng, (room[0] + margin, room[2] - margin - side)))
    v = _q(_u(rng, (room[1] + margin, room[3] - margin - side)))
    return (u, v, _q(u + side), _q(v + side))


def _box_extent(su: float, sv: float, yaw: float) -> tuple[float, float]:
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    return su * c + sv * s, su * s + sv * c


# --------------------------------------------------------------------------- measuring


def _window(mask: np.ndarray, pad_px: int) -> tuple[slice, slice] | None:
    """The bounding box of ``mask``'s cells grown by ``pad_px``, clipped to the grid."""
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return None
    h, w = mask.shape
    return (
        slice(max(int(rows.min()) - pad_px, 0), min(int(rows.max()) + pad_px + 1, h)),
        slice(max(int(cols.min()) - pad_px, 0), min(int(cols.max()) + pad_px + 1, w)),
    )


def _inflate_local(mask: np.ndarray, radius_m: float, resolution_m: float) -> np.ndarray:
    """``inflate`` of a small mask, computed on a crop around it (the map's edge is left to
    the static inflation: ``inflate(a | b) == inflate(a) | inflate(b)``)."""
    out = np.zeros(mask.shape, dtype=bool)
    win = _window(mask, math.ceil(radius_m / resolution_m) + 1)
    if win is not None:
        out[win] = distance_transform_edt(~mask[win]) * resolution_m <= radius_m
    return out


def _distance_at(mask: np.ndarray, cells: np.ndarray, within_m: float, res: float) -> np.ndarray:
    """Distance [m] from each ``(N, 2)`` cell to ``mask``; ``inf`` beyond ``within_m``."""
    out = np.full(len(cells), np.inf)
    win = _window(mask, math.ceil(within_m / res) + 1)
    if win is None:
        return out
    dist = distance_transform_edt(~mask[win]) * res
    r, c = cells[:, 0] - win[0].start, cells[:, 1] - win[1].start
    inside = (r >= 0) & (r < dist.shape[0]) & (c >= 0) & (c < dist.shape[1])
    out[inside] = dist[r[inside], c[inside]]
    out[out > within_m] = np.inf
    return out


@dataclass(frozen=True, eq=False)
class _View:
    """A scene as the planner sees it: grid, inflated static map, region cells, and the
    static shortest path."""

    scene: Scene
    grid: SceneGrid
    blocked: np.ndarray  # (H, W) bool: static map inflated by the planning radius
    start: tuple[int, int] | None
    goal: tuple[int, int] | None
    path: GridPath | None
    cfg: FamilyConfig

    @property
    def shortest_m(self) -> float:
        return self.path.length_m if self.path is not None else math.inf

    def length_with(self, extra: np.ndarray | None) -> float:
        """Shortest start -> goal length [m] with ``extra`` cells also blocked (inf: none)."""
        if self.start is None or self.goal is None:
            return math.inf
        blocked = self.blocked
        if extra is not None:
            blocked = blocked | _inflate_local(
                extra, self.cfg.planning_radius_m, self.cfg.resolution_m
            )
        p = shortest_path(~blocked, self.start, self.goal, self.cfg.resolution_m)
        return p.length_m if p is not None else math.inf


def _view(scene: Scene, cfg: FamilyConfig) -> _View:
    grid = rasterize_scene(scene, cfg.resolution_m)
    blocked = inflate(grid.static, cfg.planning_radius_m, cfg.resolution_m)
    start = region_cell(grid.spec, scene.start_region, ~blocked)
    goal = region_cell(grid.spec, scene.goal_region, ~blocked)
    path = None
    if start is not None and goal is not None:
        path = shortest_path(~blocked, start, goal, cfg.resolution_m)
    return _View(scene, grid, blocked, start, goal, path, cfg)


def _sees(occ: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    rr, cc = line(a[0], a[1], b[0], b[1])
    return not occ[rr, cc].any()


def _centre(mask: np.ndarray) -> tuple[int, int]:
    rows, cols = np.nonzero(mask)
    return round(float(rows.mean())), round(float(cols.mean()))


def _contact_at(view: _View, box: np.ndarray) -> int | None:
    """Index of the first static-path cell where the robot's disc touches ``box``."""
    if view.path is None:
        return None
    near = _distance_at(box, view.path.cells, view.cfg.robot_radius_m, view.cfg.resolution_m)
    hits = np.flatnonzero(near <= view.cfg.robot_radius_m)
    return int(hits[0]) if len(hits) else None


def _detection_index(view: _View, box: np.ndarray, occluders: np.ndarray) -> int | None:
    """First index of the static path where ``box`` is within detection range and its
    centre in line of sight past ``occluders`` (None: never seen)."""
    if view.path is None:
        return None
    cells = view.path.cells
    near = _distance_at(box, cells, view.cfg.detection_range_m, view.cfg.resolution_m)
    centre = _centre(box)
    for i in np.flatnonzero(near <= view.cfg.detection_range_m):
        if _sees(occluders, (int(cells[i, 0]), int(cells[i, 1])), centre):
            return int(i)
    return None


def _pose_ok(bad: np.ndarray, half: int) -> np.ndarray:
    """``(H, W) bool``: cells whose ``(2 half + 1)``-cell square holds no ``bad`` cell."""
    sat = np.pad(bad, half + 1, constant_values=True).astype(np.int32).cumsum(0).cumsum(1)
    h, w = bad.shape
    r = np.arange(h)[:, None] + half + 1
    c = np.arange(w)[None, :] + half + 1
    window = (
        sat[r + half, c + half]
        - sat[r - half - 1, c + half]
        - sat[r + half, c - half - 1]
        + sat[r - half - 1, c - half - 1]
    )
    return window == 0


def _square(shape: tuple[int, int], cell: tuple[int, int], half: int) -> np.ndarray:
    out = np.zeros(shape, dtype=bool)
    out[
        max(cell[0] - half, 0) : cell[0] + half + 1, max(cell[1] - half, 0) : cell[1] + half + 1
    ] = True
    return out


def _stock_candidates(view: _View, index: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Stock pose centres for box ``index`` within ``stock_reach_m`` of it, nearest first.

    A pose is a box-sized square (the longer side) clear of static obstacles, other boxes
    and the area the robot sweeps along the static path; the box's own footprint is clear.

    Returns:
        ``(K, 2)`` cells, their ``(K,)`` distances [m] to the box centre, and the square's
        half side [px].
    """
    cfg, grid = view.cfg, view.grid
    box = grid.box_masks[index]
    b = view.scene.boxes[index]
    half = max(math.ceil(max(b.size_x_m, b.size_y_m) / cfg.resolution_m / 2.0), 1)
    reach_px = math.ceil(cfg.stock_reach_m / cfg.resolution_m)
    sweep_px = math.ceil(cfg.robot_radius_m / cfg.resolution_m) + 1
    win = _window(box, reach_px + 2 * half + sweep_px)
    if view.path is None or win is None:
        return np.zeros((0, 2), dtype=int), np.zeros(0), half
    off = np.array([win[0].start, win[1].start])
    path = np.zeros(box[win].shape, dtype=bool)
    cells = view.path.cells - off
    inside = (cells >= 0).all(axis=1) & (cells < path.shape).all(axis=1)
    path[cells[inside, 0], cells[inside, 1]] = True
    swept = distance_transform_edt(~path) * cfg.resolution_m <= cfg.robot_radius_m
    bad = grid.static[win] | (grid.boxes_union & ~box)[win] | swept
    cand = np.argwhere(_pose_ok(bad, half)) + off
    centre = _centre(box)
    dist = np.hypot(cand[:, 0] - centre[0], cand[:, 1] - centre[1]) * cfg.resolution_m
    keep = dist <= cfg.stock_reach_m
    order = np.argsort(dist[keep], kind="stable")
    return cand[keep][order], dist[keep][order], half


def _visible_stock_pose(
    view: _View, index: int, viewer: int, within: np.ndarray | None = None, tries: int = 4
) -> tuple[tuple[int, int], float] | None:
    """The nearest stock pose for box ``index`` that the robot sees from path cell
    ``viewer`` and that keeps the way open.

    Among :func:`_stock_candidates` (inside ``within`` if given): the pose's centre and
    corners in line of sight (static obstacles and boxes occlude); with the box there,
    start -> goal is still planned, at most 10 % longer than the shortest path.

    Returns:
        ``((row, col), distance [m])``, or None.
    """
    if view.path is None:
        return None
    cand, dist, half = _stock_candidates(view, index)
    eye = (int(view.path.cells[viewer, 0]), int(view.path.cells[viewer, 1]))
    occ = view.grid.static | view.grid.boxes_union
    corner = half - 1
    for (r, c), d in zip(cand.tolist(), dist.tolist(), strict=True):
        if tries <= 0:
            break
        if within is not None and not within[r, c]:
            continue
        points = [(r, c)] + [(r + a * corner, c + s * corner) for a in (-1, 1) for s in (-1, 1)]
        square = _square(occ.shape, (r, c), half)
        occ_here = occ & ~square
        if not all(_sees(occ_here, eye, p) for p in points):
            continue
        tries -= 1
        if view.length_with(square) <= 1.1 * view.shortest_m:
            return (r, c), d
    return None


def _regions_clear(view: _View) -> bool:
    """Whether every cell of the start and goal regions lies farther than the planning
    radius from static obstacles and boxes."""
    cfg = view.cfg
    blocked = view.blocked.copy()
    for mask in view.grid.box_masks:
        blocked |= _inflate_local(mask, cfg.planning_radius_m, cfg.resolution_m)
    return not ((view.grid.start_region | view.grid.goal_region) & blocked).any()


def _valid(view: _View) -> bool:
    """``validate_scene``'s checks on the grid at hand, the regions' ones at the planning
    radius: regions and boxes in bounds, boxes clear of static obstacles, regions clear."""
    scene = view.scene
    for r in (scene.start_region, scene.goal_region, *(b.bounding_rect() for b in scene.boxes)):
        if r.x_min < 0 or r.y_min < 0 or r.x_max > scene.width_m or r.y_max > scene.height_m:
            return False
    if any((m & view.grid.static).any() or not m.any() for m in view.grid.box_masks):
        return False
    return _regions_clear(view)


def _first_box_checks(view: _View, min_sight_m: float = 1.0) -> tuple[int, float] | None:
    """Box 1 on the static path and seen ``min_sight_m`` ahead: (detection index, sight)."""
    if view.path is None or not view.scene.boxes:
        return None
    box = view.grid.box_masks[0]
    cfg = view.cfg
    contact = _contact_at(view, box)
    seen = _detection_index(view, box, view.grid.static | (view.grid.boxes_union & ~box))
    if contact is None or seen is None or seen > contact:
        return None
    steps = np.hypot(*np.diff(view.path.cells[seen : contact + 1].astype(float), axis=0).T)
    sight = float(steps.sum()) * cfg.resolution_m
    return (seen, sight) if sight >= min_sight_m else None


def _world(frame: _Frame, r: Box4) -> list[float]:
    return frame.rect(r).as_list()


def _num(x: float) -> float:
    return round(float(x), 4) if math.isfinite(x) else math.inf


# --------------------------------------------------------------------------- borderline


@dataclass(frozen=True)
class _BorderlineDraw:
    """Everything a borderline layout is drawn from, except the loop's offset."""

    width: float  # corridor holding the box
    lane: float  # loop corridor
    passage: float  # the narrowing at the box
    box: tuple[float, float, float, float, float]  # u, v, size_u, size_v, yaw
    cabinet: Box4 | None
    riser1: tuple[float, float]  # u range of the passage into the loop, before the box
    riser2: tuple[float, float]  # and back, after it
    length: float
    alcove: Box4
    rooms: tuple[Box4, Box4]
    regions: tuple[Box4, Box4]
    op: int


def _borderline_draw(rng: np.random.Generator, cfg: BorderlineConfig) -> _BorderlineDraw:
    width = _q(_u(rng, cfg.corridor_width_m))
    lane = _q(_u(rng, cfg.lane_width_m))
    su, sv = round(_u(rng, cfg.box_size_m), 3), round(_u(rng, cfg.box_size_m), 3)
    yaw = round(_u(rng, (-cfg.box_yaw_max_rad, cfg.box_yaw_max_rad)), 3)
    ext_u, ext_v = _box_extent(su, sv, yaw)
    if width <= ext_v + 2 * cfg.max_gap_m:
        passage = width
    else:  # too wide for the box to block: a cabinet on the loop side narrows it
        drawn = _u(rng, (max(cfg.min_passage_m, ext_v + 0.2), ext_v + 2 * cfg.max_gap_m))
        passage = round(math.floor(drawn / SNAP_M) * SNAP_M, 4)  # down: the gaps stay narrow
    gaps = passage - ext_v
    below = _u(rng, (max(0.04, gaps - cfg.max_gap_m), min(cfg.max_gap_m, gaps - 0.04)))
    e1, e2 = _u(rng, (0.15, 0.6)), _u(rng, (0.15, 0.6))
    w1, w2 = _q(_u(rng, cfg.riser_width_m)), _q(_u(rng, cfg.riser_width_m))
    stock = _u(rng, (max(cfg.stock_distance_m[0], ext_u / 2 + 0.45), cfg.stock_distance_m[1]))
    a_len = _u(rng, (0.7, max(0.7, min(cfg.alcove_length_m[1], 2 * (stock - ext_u / 2 - 0.1)))))
    a_dep = max(_u(rng, cfg.alcove_depth_m), max(su, sv) + 0.15)
    u_lo = max(2.0, ext_u / 2 + e1 + w1 + 0.3, stock + a_len / 2 + 0.3)
    u_hi_room = ext_u / 2 + e2 + w2 + 0.3
    length = _q(max(_u(rng, cfg.corridor_length_m), u_lo + u_hi_room + 0.1))
    ub = round(_u(rng, (u_lo, length - u_hi_room)), 3)
    vb = round(below + ext_v / 2, 3)
    o1 = _q(ub - ext_u / 2 - e1)
    o2 = _q(ub + ext_u / 2 + e2)
    cabinet = None
    if width - passage > 0.01:
        c1, c2 = _u(rng, (0.05, e1)), _u(rng, (0.05, e2))
        cabinet = (_q(ub - ext_u / 2 - c1), passage, _q(ub + ext_u / 2 + c2), width)
    alcove = (_q(ub - stock - a_len / 2), -_q(a_dep), _q(ub - stock + a_len / 2), 0.0)
    rooms, regions = [], []
    for side in (0, 1):
        ru, rv = _q(_u(rng, cfg.room_size_m)), _q(max(_u(rng, cfg.room_size_m), width))
        v0 = _q(_u(rng, (width - rv, 0.0)))
        room = (-ru, v0, 0.0, v0 + rv) if side == 0 else (length, v0, length + ru, v0 + rv)
        rooms.append(room)
        regions.append(_region(rng, room))
    return _BorderlineDraw(
        width=width,
        lane=lane,
        passage=passage,
        box=(ub, vb, su, sv, yaw),
        cabinet=cabinet,
        riser1=(_q(o1 - w1), o1),
        riser2=(o2, _q(o2 + w2)),
        length=length,
        alcove=alcove,
        rooms=(rooms[0], rooms[1]),
        regions=(regions[0], regions[1]),
        op=int(rng.integers(8)),
    )


def _borderline_sketch(d: _BorderlineDraw, offset: float) -> _Sketch:
    """The layout with the loop corridor ``offset`` [m] beyond the corridor's wall."""
    top = _q(d.width + offset)
    sk = _Sketch(start=d.regions[0], goal=d.regions[1], boxes=[d.box])
    sk.free = [
        *d.rooms,
        (0.0, 0.0, d.length, d.width),
        d.alcove,
        (d.riser1[0], d.width, d.riser1[1], top),
        (d.riser2[0], d.width, d.riser2[1], top),
        (d.riser1[0], top, d.riser2[1], _q(top + d.lane)),
    ]
    if d.cabinet is not None:
        sk.solid.append(d.cabinet)
    sk.marks = {
        "alcove": d.alcove,
        "corridor_probe": (0.0, 0.0, min(d.alcove[0], d.riser1[0]), d.width),
    }
    return sk


def borderline(
    rng: np.random.Generator, config: BorderlineConfig | None = None, name: str = "borderline"
) -> Scene:
    """A corridor blocked by one box, with a loop whose detour has a drawn length ratio.

    The ratio is drawn from ``config.detour_ratio`` first; layouts are drawn until one
    passes the checks and can be tuned to it: the loop corridor's offset from the box's
    corridor is moved (secant steps on the measured A* lengths) until detour / shortest
    path is within ``ratio_tolerance`` of the ratio.

    Args:
        rng: The only source of randomness.
        config: Family parameters (defaults: :class:`BorderlineConfig`).
        name: Scene name.

    Returns:
        A ``procedural`` scene; ``properties`` hold ``detour_ratio`` (designed),
        ``detour_ratio_measured``, ``shortest_m``, ``detour_m``, ``detour_extra_s`` (at
        ``speed_mps``), ``corridor_width_m``, ``passage_width_m``, ``stock_distance_m``,
        ``stock_pose_m``, ``sight_m``, ``alcove`` and ``corridor_probe`` (world rects).

    Raises:
        SceneError: No draw met the checks in ``max_attempts``.
    """
    cfg = config or BorderlineConfig()
    # Drawn once: redrawing it with the layout would thin out the low ratios, which fewer
    # layouts can build (their tightest loop is 1.05-1.14x).
    target = _u(rng, cfg.detour_ratio)
    for _attempt in range(cfg.max_attempts):
        d = _borderline_draw(rng, cfg)
        # The box, its corridor and the alcove do not depend on the loop: check them on
        # the tightest loop, before tuning it.
        tight, tight_frame = _realise(_borderline_sketch(d, 0.1), d.op, name)
        view = _view(tight, cfg)
        checks = _first_box_checks(view)
        if checks is None or not _valid(view):
            continue
        alcove = rect_mask(view.grid.spec, tight_frame.rect(d.alcove))
        stock = _visible_stock_pose(view, 0, checks[0], within=alcove)
        if stock is None:
            continue
        found = _borderline_tune(d, target, cfg, name, view)
        if found is None:
            continue
        scene, frame, view, detour = found
        checks = _first_box_checks(view)
        if checks is None or not _valid(view):
            continue
        sx, sy = frame.point(*tight_frame.to_sketch(*view.grid.spec.cell_to_world(*stock[0])))
        props = {
            "detour_ratio": round(target, 4),
            "detour_ratio_measured": _num(detour / view.shortest_m),
            "shortest_m": _num(view.shortest_m),
            "detour_m": _num(detour),
            "detour_extra_s": _num((detour - view.shortest_m) / cfg.speed_mps),
            "corridor_width_m": d.width,
            "loop_width_m": d.lane,
            "passage_width_m": d.passage,
            "stock_distance_m": _num(stock[1]),
            "stock_pose_m": [round(sx, 3), round(sy, 3)],
            "sight_m": _num(checks[1]),
            "alcove": _world(frame, d.alcove),
            "corridor_probe": _world(frame, _borderline_sketch(d, 0.1).marks["corridor_probe"]),
        }
        description = (
            f"Borderline: {d.width:.2f} m corridor, box at a {d.passage:.2f} m narrowing, "
            f"loop detour {detour / view.shortest_m:.2f}x the {view.shortest_m:.1f} m path, "
            f"alcove {stock[1]:.2f} m from the box."
        )
        return replace(scene, description=description, properties=props)
    raise SceneError(f"family 'borderline': no valid layout in {cfg.max_attempts} attempts")


def _borderline_tune(
    d: _BorderlineDraw, target: float, cfg: BorderlineConfig, name: str, tight: _View
) -> tuple[Scene, _Frame, _View, float] | None:
    """Secant search on the loop offset for detour / shortest = ``target``.

    ``tight`` is the layout with the tightest loop (offset 0.1 m). The static shortest
    path runs through the box's corridor, which the loop does not change, so it is
    planned once; each step plans the detour only.
    """

    def detour_of(scene: Scene) -> float:
        grid = rasterize_scene(scene, cfg.resolution_m)
        occupied = grid.static | grid.box_masks[0]
        free = ~inflate(occupied, cfg.planning_radius_m, cfg.resolution_m)
        start = region_cell(grid.spec, scene.start_region, free)
        goal = region_cell(grid.spec, scene.goal_region, free)
        if start is None or goal is None:
            return math.inf
        path = shortest_path(free, start, goal, cfg.resolution_m)
        return path.length_m if path is not None else math.inf

    offset = 0.1
    scene, frame = _realise(_borderline_sketch(d, offset), d.op, name)
    shortest = tight.shortest_m
    detour = tight.length_with(tight.grid.box_masks[0])
    if not math.isfinite(shortest) or detour > (target + cfg.ratio_tolerance) * shortest:
        return None  # even the tightest loop is too long for this draw
    slope = 2.0  # the loop's two risers: +2 m of detour per metre of offset
    for _step in range(8):
        if not math.isfinite(detour):
            return None
        if abs(detour / shortest - target) <= cfg.ratio_tolerance:
            final = _view(scene, cfg)
            if abs(final.shortest_m - shortest) > 1e-6:
                return None  # the loop became the shortest way: the box is not on it
            return scene, frame, final, detour
        new = max(0.1, _q(offset + (target * shortest - detour) / slope))
        if new == offset:
            return None
        previous, offset = (offset, detour), new
        scene, frame = _realise(_borderline_sketch(d, offset), d.op, name)
        detour = detour_of(scene)
        if math.isfinite(detour):
            slope = float(np.clip((detour - previous[1]) / (offset - previous[0]), 0.5, 2.5))
    return None


# --------------------------------------------------------------------------- doorways


def _clear_of(rect: Box4, others: list[Box4], margin: float) -> bool:
    return all(
        rect[2] + margin <= o[0]
        or o[2] + margin <= rect[0]
        or rect[3] + margin <= o[1]
        or o[3] + margin <= rect[1]
        for o in others
    )


def _doorways_sketch(
    rng: np.random.Generator, cfg: DoorwaysConfig
) -> tuple[_Sketch, list[list[Box4]], list[bool]]:
    """Rooms in a row along u, a doorway (or two) in each wall between them.

    Returns the sketch and, per wall, its door rectangles (sketch frame) and whether its
    doorways have jambs; no walls when the regions do not fit.
    """
    doors = int(rng.integers(max(cfg.doors[0], cfg.boxes), cfg.doors[1] + 1))
    sk = _Sketch()
    rooms: list[Box4] = []
    walls: list[list[Box4]] = []
    has_jambs: list[bool] = []
    u = 0.0
    for i in range(doors + 1):
        length, depth = _q(_u(rng, cfg.room_length_m)), _q(_u(rng, cfg.room_depth_m))
        if not rooms:
            v0 = 0.0
        else:
            prev = rooms[-1]
            need = cfg.door_width_m[1] + 2 * cfg.jamb_width_m[1] + 0.4
            v0 = _q(_u(rng, (prev[1] + need - depth, prev[3] - need)))
        rooms.append((u, v0, _q(u + length), _q(v0 + depth)))
        if i < doors:
            u = _q(u + length + _u(rng, cfg.wall_thickness_m))
    for left, right in itertools.pairwise(rooms):
        lo, hi = max(left[1], right[1]), min(left[3], right[3])
        jambs = rng.random() < cfg.jamb_p
        jw = _q(_u(rng, cfg.jamb_width_m)) if jambs else 0.0
        jd = _q(_u(rng, cfg.jamb_depth_m)) if jambs else 0.0
        openings: list[Box4] = []
        count = 2 if rng.random() < cfg.second_door_p else 1
        for _k in range(count):
            width = _q(_u(rng, cfg.door_width_m))
            a, b = lo + jw + 0.2, hi - jw - 0.2 - width
            if b <= a:
                continue
            d0 = _q(_u(rng, (a, b)))
            door = (left[2], d0, right[0], _q(d0 + width))
            if _clear_of(door, openings, 1.0):
                openings.append(door)
        for door in openings:
            sk.free.append(door)
            for u0, u1 in ((left[2] - jd, left[2]), (right[0], right[0] + jd)):
                if jd > 0:
                    sk.solid += [(u0, door[1] - jw, u1, door[1]), (u0, door[3], u1, door[3] + jw)]
        walls.append(openings)
        has_jambs.append(bool(jambs))
    sk.free += rooms
    keep_out = [(d[0] - 0.5, d[1] - 0.5, d[2] + 0.5, d[3] + 0.5) for wall in walls for d in wall]
    sk.start = _region(rng, rooms[0])
    sk.goal = _region(rng, rooms[-1])
    if not _clear_of(sk.start, keep_out, 0.0) or not _clear_of(sk.goal, keep_out, 0.0):
        return sk, [], []
    avoid = [*keep_out, *(_grow(d, 0.3) for d in keep_out), sk.start, sk.goal]
    for room in rooms:
        for _k in range(int(rng.integers(0, cfg.furniture_max + 1))):
            block = _furniture(rng, room)
            if block is not None and _clear_of(block, [*avoid, *sk.solid], 0.4):
                sk.solid.append(block)
    return sk, walls, has_jambs


def _grow(r: Box4, m: float) -> Box4:
    return (r[0] - m, r[1] - m, r[2] + m, r[3] + m)


def _furniture(rng: np.random.Generator, room: Box4) -> Box4 | None:
    """A block of 0.5-1.2 x 0.4-0.7 m against one of the room's walls."""
    along, deep = _q(_u(rng, (0.5, 1.2))), _q(_u(rng, (0.4, 0.7)))
    w, h = room[2] - room[0], room[3] - room[1]
    side = int(rng.integers(4))
    if side < 2 and along < w - 0.4:
        u0 = _q(_u(rng, (room[0], room[2] - along)))
        v0 = room[1] if side == 0 else room[3] - deep
        return (u0, v0, u0 + along, v0 + deep)
    if side >= 2 and along < h - 0.4:
        v0 = _q(_u(rng, (room[1], room[3] - along)))
        u0 = room[0] if side == 2 else room[2] - deep
        return (u0, v0, u0 + deep, v0 + along)
    return None


def _path_inside(view: _View, rect: Rect) -> np.ndarray:
    """Indices of the static path's cells whose centres lie in ``rect``."""
    if view.path is None:
        return np.zeros(0, dtype=int)
    pts = view.grid.spec.cells_to_world(view.path.cells)
    return np.flatnonzero(
        (pts[:, 0] >= rect.x_min)
        & (pts[:, 0] <= rect.x_max)
        & (pts[:, 1] >= rect.y_min)
        & (pts[:, 1] <= rect.y_max)
    )


def _box_in_door(
    rng: np.random.Generator, view: _View, door: Rect, cfg: DoorwaysConfig
) -> tuple[MovableBox, bool] | None:
    """A box in ``door`` where the static path crosses it, gaps either side < 2 radii,
    or (``1 - in_doorway_p``) on the path 0.45-0.9 m before the doorway; and whether it
    stands in the doorway."""
    pts = view.grid.spec.cells_to_world(view.path.cells)
    inside = _path_inside(view, door)
    if len(inside) == 0:
        return None
    su, sv = round(_u(rng, cfg.box_size_m), 3), round(_u(rng, cfg.box_size_m), 3)
    normal_x = door.size[0] < door.size[1]  # the passage runs along x through a thin wall
    if rng.random() < cfg.in_doorway_p:
        yaw = round(_u(rng, (-0.2, 0.2)), 3)
        ext_v = _box_extent(su, sv, yaw)[1]
        lo, hi = (door.y_min, door.y_max) if normal_x else (door.x_min, door.x_max)
        cross = float(pts[inside].mean(axis=0)[1 if normal_x else 0])
        gaps = (hi - lo) - ext_v
        below = float(
            np.clip(cross - ext_v / 2 - lo, max(0.04, gaps - 0.45), min(0.45, gaps - 0.04))
        )
        across = lo + below + ext_v / 2
        through = door.center[0] if normal_x else door.center[1]
        x, y = (through, across) if normal_x else (across, through)
        box = MovableBox(
            "box", round(x, 3), round(y, 3), su, sv, yaw if normal_x else yaw + math.pi / 2
        )
        return box, True
    arcs = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    at = int(np.searchsorted(arcs, arcs[inside[0]] - _u(rng, (0.45, 0.9))))
    step = pts[min(at + 4, len(pts) - 1)] - pts[max(at - 4, 0)]
    heading = math.atan2(step[1], step[0])
    off = _u(rng, (-0.1, 0.1))
    x = pts[at, 0] - off * math.sin(heading)
    y = pts[at, 1] + off * math.cos(heading)
    yaw = round(heading + _u(rng, (-0.4, 0.4)), 3)
    return MovableBox("box", round(float(x), 3), round(float(y), 3), su, sv, yaw), False


def doorways(
    rng: np.random.Generator, config: DoorwaysConfig | None = None, name: str = "doorways"
) -> Scene:
    """Rooms in a row joined by 1-3 doorways; boxes in (or just before) doorways on the path.

    Args:
        rng: The only source of randomness.
        config: Family parameters (defaults: :class:`DoorwaysConfig`).
        name: Scene name.

    Returns:
        A ``procedural`` scene; ``properties`` hold ``doors`` (world rects, one list per
        wall), ``door_widths_m``, ``box_doors`` (wall index of each box), ``in_doorway``,
        ``shortest_m``, ``detour_ratio`` (all boxes as obstacles; inf: no detour),
        ``stock_distance_m`` and ``stock_pose_m`` of box 1.

    Raises:
        SceneError: No draw met the checks in ``max_attempts``.
    """
    cfg = config or DoorwaysConfig()
    for _attempt in range(cfg.max_attempts):
        sk, walls, jambs = _doorways_sketch(rng, cfg)
        if not walls:
            continue
        bare, frame = _realise(sk, int(rng.integers(8)), name)
        view = _view(bare, cfg)
        if view.path is None:
            continue
        world = [[frame.rect(d) for d in wall] for wall in walls]
        used = []  # per wall, the door the static path goes through
        for wall in world:
            crossing = [d for d in wall if len(_path_inside(view, d))]
            used.append(crossing[0] if crossing else None)
        if any(d is None for d in used):
            continue
        chosen = sorted(rng.choice(len(world), size=cfg.boxes, replace=False).tolist())
        placed = [_box_in_door(rng, view, used[k], cfg) for k in chosen]
        if any(p is None for p in placed):
            continue
        boxes = [p[0] for p in placed]
        in_door = [p[1] for p in placed]
        scene = replace(
            bare, boxes=tuple(replace(b, name=f"box{i + 1}") for i, b in enumerate(boxes))
        )
        view = _view(scene, cfg)
        if any((m & view.grid.static).any() for m in view.grid.box_masks):
            continue
        if len(boxes) > 1 and any(_contact_at(view, m) is None for m in view.grid.box_masks):
            continue
        checks = _first_box_checks(view)
        if checks is None or not _valid(view):
            continue
        stock = _visible_stock_pose(view, 0, checks[0])
        if stock is None:
            continue
        detour = view.length_with(view.grid.boxes_union)
        sx, sy = view.grid.spec.cell_to_world(*stock[0])
        props = {
            "doors": [[d.as_list() for d in wall] for wall in world],
            "door_widths_m": [[round(max(d.size), 4) for d in wall] for wall in world],
            "jambs": jambs,
            "box_doors": chosen,
            "in_doorway": in_door,
            "shortest_m": _num(view.shortest_m),
            "detour_ratio": _num(detour / view.shortest_m),
            "stock_distance_m": _num(stock[1]),
            "stock_pose_m": [round(sx, 3), round(sy, 3)],
            "sight_m": _num(checks[1]),
        }
        description = (
            f"Doorways: {len(world) + 1} rooms in a row, {sum(map(len, world))} doorways, "
            f"{len(boxes)} box(es) {'in' if in_door[0] else 'before'} a doorway on the path."
        )
        return replace(scene, description=description, properties=props)
    raise SceneError(f"family 'doorways': no valid layout in {cfg.max_attempts} attempts")


# --------------------------------------------------------------------------- corridor + alcove


def _blocked_corridor(
    rng: np.random.Generator,
    cfg: CorridorAlcoveConfig | RoomBehindConfig,
    name: str,
    box: tuple[float, float, float, float, float],
    width: float,
    length: float,
    extra_free: list[Box4],
) -> tuple[Scene, _Frame, _View, tuple[int, float]] | None:
    """A corridor ``(0, 0, length, width)`` between a start and a goal room, ``box``
    ``(u, v, su, sv, yaw)`` in it, ``extra_free`` rects opened too; ``None`` unless the
    box is met in sight, the layout valid and the box closes the way (no detour)."""
    sk = _Sketch(boxes=[box])
    rooms = []
    for side in (0, 1):
        ru, rv = _q(_u(rng, cfg.room_size_m)), _q(_u(rng, cfg.room_size_m))
        v0 = _q(_u(rng, (width - rv, 0.0)))
        rooms.append((-ru, v0, 0.0, v0 + rv) if side == 0 else (length, v0, length + ru, v0 + rv))
    sk.free = [*rooms, (0.0, 0.0, length, width), *extra_free]
    sk.start, sk.goal = _region(rng, rooms[0]), _region(rng, rooms[1])
    scene, frame = _realise(sk, int(rng.integers(8)), name)
    view = _view(scene, cfg)
    checks = _first_box_checks(view)
    if checks is None or not _valid(view):
        return None
    if math.isfinite(view.length_with(view.grid.box_masks[0])):
        return None
    return scene, frame, view, checks


def corridor_alcove(
    rng: np.random.Generator,
    config: CorridorAlcoveConfig | None = None,
    name: str = "corridor_alcove",
) -> Scene:
    """A narrow corridor between two rooms, blocked by a box, with no detour; the only room
    for the box is an alcove ``alcove_offset_m`` beyond it.

    Args:
        rng: The only source of randomness.
        config: Family parameters (defaults: :class:`CorridorAlcoveConfig`).
        name: Scene name.

    Returns:
        A ``procedural`` scene; ``properties`` hold ``corridor_width_m``, ``alcove``
        (world rect), ``alcove_offset_m`` (box centre to alcove centre along the corridor),
        ``alcove_visible_fraction`` (of its cells in line of sight at detection),
        ``shortest_m``, ``detour_ratio`` (inf) and ``corridor_probe``.

    Raises:
        SceneError: No draw met the checks, or the alcove overlaps the box's cross-section.
    """
    cfg = config or CorridorAlcoveConfig()
    width, a_len, a_dep = _q(cfg.corridor_width_m), cfg.alcove_length_m, cfg.alcove_depth_m
    worst = _box_extent(cfg.box_size_m[1], cfg.box_size_m[1], cfg.box_yaw_max_rad)[0]
    if abs(cfg.alcove_offset_m) < a_len / 2 + worst / 2 + 0.05:
        raise SceneError(
            "family 'corridor_alcove': the alcove reaches the box's cross-section "
            "(the box would no longer block the corridor)"
        )
    if cfg.box_from_start_m + min(cfg.alcove_offset_m, 0.0) - a_len / 2 < 0.3:
        raise SceneError("family 'corridor_alcove': the alcove does not fit before the box")
    beyond = max(cfg.alcove_offset_m, 0.0) + a_len / 2 + cfg.beyond_m
    for _attempt in range(cfg.max_attempts):
        length = _q(max(_u(rng, cfg.corridor_length_m), cfg.box_from_start_m + beyond))
        su, sv = round(_u(rng, cfg.box_size_m), 3), round(_u(rng, cfg.box_size_m), 3)
        yaw = round(_u(rng, (-cfg.box_yaw_max_rad, cfg.box_yaw_max_rad)), 3)
        ext_u, ext_v = _box_extent(su, sv, yaw)
        ub = round(_u(rng, (cfg.box_from_start_m, max(cfg.box_from_start_m, length - beyond))), 3)
        slack = max((width - ext_v) / 2 - 0.04, 0.0)
        vb = round(width / 2 + _u(rng, (-slack / 2, slack / 2)), 3)
        centre = ub + cfg.alcove_offset_m
        above = rng.random() < 0.5
        alcove = (
            _q(centre - a_len / 2),
            width if above else -_q(a_dep),
            _q(centre + a_len / 2),
            _q(width + a_dep) if above else 0.0,
        )
        drawn = _blocked_corridor(rng, cfg, name, (ub, vb, su, sv, yaw), width, length, [alcove])
        if drawn is None:
            continue
        scene, frame, view, checks = drawn
        alcove_w = frame.rect(alcove)
        in_alcove = rect_mask(view.grid.spec, alcove_w)
        seen = _visible_fraction(view, in_alcove, checks[0])
        props = {
            "corridor_width_m": width,
            "alcove": alcove_w.as_list(),
            "alcove_offset_m": round(cfg.alcove_offset_m, 4),
            "alcove_visible_fraction": round(seen, 4),
            "shortest_m": _num(view.shortest_m),
            "detour_ratio": math.inf,
            "sight_m": _num(checks[1]),
            "corridor_probe": _world(frame, (0.0, 0.0, min(ub - ext_u, alcove[0]), width)),
        }
        description = (
            f"Corridor + alcove: {width:.2f} m corridor blocked by a box, no detour; the "
            f"only stock space an alcove of {a_len:.1f} x {a_dep:.1f} m, "
            f"{cfg.alcove_offset_m:+.1f} m along the corridor from the box."
        )
        return replace(scene, description=description, properties=props)
    raise SceneError(f"family 'corridor_alcove': no valid layout in {cfg.max_attempts} attempts")


def room_behind(
    rng: np.random.Generator, config: RoomBehindConfig | None = None, name: str = "room_behind"
) -> Scene:
    """A corridor between two rooms blocked by a box, with no detour and no stock space
    within the proposer's reach: the box must go back to the start room.

    Args:
        rng: The only source of randomness.
        config: Family parameters (defaults: :class:`RoomBehindConfig`).
        name: Scene name.

    Returns:
        A ``procedural`` scene; ``properties`` hold ``corridor_width_m``,
        ``box_from_start_m`` (box centre to the corridor's mouth), ``shortest_m``,
        ``detour_ratio`` (inf), ``sight_m`` and ``corridor_probe``.

    Raises:
        SceneError: No draw met the checks.
    """
    cfg = config or RoomBehindConfig()
    for _attempt in range(cfg.max_attempts):
        width = _q(_u(rng, cfg.corridor_width_m))
        su, sv = round(_u(rng, cfg.box_size_m), 3), round(_u(rng, cfg.box_size_m), 3)
        yaw = round(_u(rng, (-cfg.box_yaw_max_rad, cfg.box_yaw_max_rad)), 3)
        ext_u, ext_v = _box_extent(su, sv, yaw)
        ub = round(_u(rng, cfg.box_from_start_m), 3)
        length = _q(max(_u(rng, cfg.corridor_length_m), ub + ext_u / 2 + 1.0))
        slack = max((width - ext_v) / 2 - 0.04, 0.0)
        vb = round(width / 2 + _u(rng, (-slack / 2, slack / 2)), 3)
        drawn = _blocked_corridor(rng, cfg, name, (ub, vb, su, sv, yaw), width, length, [])
        if drawn is None:
            continue
        scene, frame, view, checks = drawn
        props = {
            "corridor_width_m": width,
            "box_from_start_m": ub,
            "shortest_m": _num(view.shortest_m),
            "detour_ratio": math.inf,
            "sight_m": _num(checks[1]),
            "corridor_probe": _world(frame, (0.0, 0.0, ub - ext_u, width)),
        }
        description = (
            f"Dead end: a {width:.2f} m corridor blocked by a box {ub:.1f} m in, no detour; "
            "the only stock space is the start room behind the robot."
        )
        return replace(scene, description=description, properties=props)
    raise SceneError(f"family 'room_behind': no valid layout in {cfg.max_attempts} attempts")


def _visible_fraction(view: _View, area: np.ndarray, viewer: int) -> float:
    """Share of ``area``'s cells in line of sight from static-path cell ``viewer``."""
    assert view.path is not None
    eye = (int(view.path.cells[viewer, 0]), int(view.path.cells[viewer, 1]))
    occ = view.grid.static | view.grid.boxes_union
    cells = np.argwhere(area)[::3]  # every third cell: a fraction, not a map
    if len(cells) == 0:
        return 0.0
    return float(np.mean([_sees(occ, eye, (int(r), int(c))) for r, c in cells]))


# --------------------------------------------------------------------------- stools


def stools(
    rng: np.random.Generator, config: StoolsConfig | None = None, name: str = "stools"
) -> Scene:
    """A hall with many small movables scattered, some on the static shortest path.

    Boxes are named in the order the robot meets them: those on the static path first
    (by where it touches them), then the rest by the nearest point of the path.

    Args:
        rng: The only source of randomness.
        config: Family parameters (defaults: :class:`StoolsConfig`).
        name: Scene name.

    Returns:
        A ``procedural`` scene; ``properties`` hold ``on_path`` (boxes the static path
        touches), ``shortest_m``, ``detour_first_ratio`` (box 1 alone as an obstacle) and
        ``detour_all_ratio`` (every box; inf: none).

    Raises:
        SceneError: No draw met the checks in ``max_attempts``.
    """
    cfg = config or StoolsConfig()
    for _attempt in range(cfg.max_attempts):
        length, depth = _q(_u(rng, cfg.hall_size_m[0])), _q(_u(rng, cfg.hall_size_m[1]))
        hall = (0.0, 0.0, length, depth)
        sk = _Sketch(free=[hall])
        sk.start = _region(rng, (0.0, 0.0, 1.6, depth))
        sk.goal = _region(rng, (length - 1.6, 0.0, length, depth))
        for _k in range(int(rng.integers(0, cfg.pillars_max + 1))):
            su, sv = _q(_u(rng, (0.3, 1.2))), _q(_u(rng, (0.3, 1.2)))
            u, v = _q(_u(rng, (0.7, length - 0.7 - su))), _q(_u(rng, (0.7, depth - 0.7 - sv)))
            pillar = (u, v, u + su, v + sv)
            if _clear_of(pillar, [sk.start, sk.goal], 0.6) and _clear_of(pillar, sk.solid, 0.8):
                sk.solid.append(pillar)
        bare, _frame = _realise(sk, int(rng.integers(8)), name)
        view = _view(bare, cfg)
        if view.path is None:
            continue
        boxes = _scatter_stools(rng, view, cfg)
        if boxes is None:
            continue
        scene = replace(bare, boxes=tuple(boxes))
        view = _view(scene, cfg)
        contacts = [_contact_at(view, m) for m in view.grid.box_masks]
        arcs = _arcs(view.path, cfg.resolution_m)
        order = sorted(
            range(len(boxes)),
            key=lambda i: (
                contacts[i] is None,
                arcs[contacts[i]] if contacts[i] is not None else 0.0,
                _nearest_arc(view, i, arcs),
            ),
        )
        scene = replace(
            scene,
            boxes=tuple(replace(boxes[k], name=f"box{n + 1}") for n, k in enumerate(order)),
        )
        view = _view(scene, cfg)
        checks = _first_box_checks(view)
        if checks is None or not _valid(view):
            continue
        on_path = sum(c is not None for c in contacts)
        first = view.length_with(view.grid.box_masks[0])
        every = view.length_with(view.grid.boxes_union)
        props = {
            "on_path": on_path,
            "stools": len(boxes),
            "shortest_m": _num(view.shortest_m),
            "detour_first_ratio": _num(first / view.shortest_m),
            "detour_all_ratio": _num(every / view.shortest_m),
            "sight_m": _num(checks[1]),
        }
        description = (
            f"Stools: a {length:.1f} x {depth:.1f} m hall, {len(sk.solid)} pillars, "
            f"{len(boxes)} small movables, {on_path} on the shortest path."
        )
        return replace(scene, description=description, properties=props)
    raise SceneError(f"family 'stools': no valid layout in {cfg.max_attempts} attempts")


def _arcs(path: GridPath, res: float) -> np.ndarray:
    steps = np.hypot(*np.diff(path.cells.astype(float), axis=0).T)
    return np.concatenate([[0.0], np.cumsum(steps)]) * res


def _nearest_arc(view: _View, index: int, arcs: np.ndarray) -> float:
    assert view.path is not None
    r, c = _centre(view.grid.box_masks[index])
    k = int(np.argmin(np.hypot(view.path.cells[:, 0] - r, view.path.cells[:, 1] - c)))
    return float(arcs[k])


def _scatter_stools(
    rng: np.random.Generator, view: _View, cfg: StoolsConfig
) -> list[MovableBox] | None:
    """``on_path`` stools on the static path (>= 1 m apart, >= 1.5 m from the start),
    then the rest anywhere clear of static obstacles, each other and the regions."""
    assert view.path is not None
    spec, scene = view.grid.spec, view.scene
    pts = spec.cells_to_world(view.path.cells)
    arcs = _arcs(view.path, cfg.resolution_m)
    total = int(rng.integers(cfg.stools[0], cfg.stools[1] + 1))
    wanted = min(int(rng.integers(cfg.on_path[0], cfg.on_path[1] + 1)), total)
    near_static = _inflate_local(view.grid.static, 0.05, cfg.resolution_m) | view.grid.static
    regions = [_grow(tuple(r.as_list()), 0.35) for r in (scene.start_region, scene.goal_region)]
    placed: list[MovableBox] = []
    taken = np.zeros(spec.shape, dtype=bool)
    used_arcs: list[float] = []

    def try_add(box: MovableBox) -> bool:
        rect = tuple(box.bounding_rect().as_list())
        if not _clear_of(rect, regions, 0.0):
            return False
        br = box.bounding_rect()
        if br.x_min < 0 or br.y_min < 0 or br.x_max > scene.width_m or br.y_max > scene.height_m:
            return False
        mask = box_mask(spec, box)
        if (mask & (near_static | taken)).any():
            return False
        placed.append(box)
        taken[:] |= _inflate_local(mask, 0.1, cfg.resolution_m) | mask
        return True

    for idx in rng.permutation(np.flatnonzero((arcs > 1.5) & (arcs < arcs[-1] - 1.0))):
        if len(placed) >= wanted:
            break
        if any(abs(arcs[idx] - a) < 1.0 for a in used_arcs):
            continue
        step = pts[min(idx + 4, len(pts) - 1)] - pts[max(idx - 4, 0)]
        heading = math.atan2(step[1], step[0])
        off = _u(rng, (-0.1, 0.1))
        box = MovableBox(
            "box",
            round(float(pts[idx, 0] - off * math.sin(heading)), 3),
            round(float(pts[idx, 1] + off * math.cos(heading)), 3),
            round(_u(rng, cfg.stool_size_m), 3),
            round(_u(rng, cfg.stool_size_m), 3),
            round(_u(rng, (-math.pi / 4, math.pi / 4)), 3),
        )
        if try_add(box):
            used_arcs.append(float(arcs[idx]))
    if len(placed) < wanted:
        return None
    for _try in range(40 * total):
        if len(placed) >= total:
            break
        try_add(
            MovableBox(
                "box",
                round(_u(rng, (0.3, scene.width_m - 0.3)), 3),
                round(_u(rng, (0.3, scene.height_m - 0.3)), 3),
                round(_u(rng, cfg.stool_size_m), 3),
                round(_u(rng, cfg.stool_size_m), 3),
                round(_u(rng, (-math.pi / 4, math.pi / 4)), 3),
            )
        )
    return placed if len(placed) >= cfg.stools[0] else None


# --------------------------------------------------------------------------- named sets

FamilyGenerator = Callable[..., Scene]

#: Family name -> (generator, its config class).
FAMILIES: dict[str, tuple[FamilyGenerator, type[FamilyConfig]]] = {
    "borderline": (borderline, BorderlineConfig),
    "doorways": (doorways, DoorwaysConfig),
    "corridor_alcove": (corridor_alcove, CorridorAlcoveConfig),
    "room_behind": (room_behind, RoomBehindConfig),
    "stools": (stools, StoolsConfig),
}

#: Scenes in each family's benchmark set unless asked otherwise (issue 12 wants >= 200
#: borderline episodes per strategy).
DEFAULT_SET_SIZE: dict[str, int] = {
    "borderline": 200,
    "doorways": 50,
    "corridor_alcove": 20,
    "room_behind": 20,
    "stools": 50,
}

_NAME = re.compile(r"^(?P<family>" + "|".join(FAMILIES) + r")(?:_s(?P<seed>\d+))?_(?P<index>\d+)$")


def family_scene_name(family: str, index: int, seed: int = 0) -> str:
    """The name of scene ``index`` of a family's set: ``borderline_007``, or
    ``borderline_s3_007`` for seed 3."""
    return f"{family}_{index:03d}" if seed == 0 else f"{family}_s{seed}_{index:03d}"


def family_scene(
    family: str, index: int, seed: int = 0, config: FamilyConfig | None = None
) -> Scene:
    """Scene ``index`` of a family's set, drawn from ``default_rng([seed, crc32(family),
    index])``: the same arguments give the same scene, whatever else was drawn.

    Args:
        family: One of :data:`FAMILIES`.
        index: Position in the set (>= 0).
        seed: The set's seed (>= 0).
        config: Family parameters; default: the family's config class with its defaults.

    Returns:
        The scene, named by :func:`family_scene_name`; ``properties`` also hold
        ``family``, ``family_seed`` and ``family_index``.

    Raises:
        SceneError: Unknown family, a negative index or seed, or a config of another family.
    """
    if family not in FAMILIES:
        raise SceneError(f"unknown scene family '{family}' (known: {', '.join(FAMILIES)})")
    if index < 0 or seed < 0:
        raise SceneError(f"family '{family}': index and seed must be >= 0")
    generate, config_type = FAMILIES[family]
    cfg = config if config is not None else config_type()
    if type(cfg) is not config_type:
        raise SceneError(f"family '{family}' takes a {config_type.__name__}")
    rng = np.random.default_rng([seed, zlib.crc32(family.encode()), index])
    name = family_scene_name(family, index, seed)
    scene = generate(rng, cfg, name=name)
    props = {"family": family, "family_seed": seed, "family_index": index, **scene.properties}
    return replace(scene, properties=props)


def benchmark_set(
    name: str, n: int | None = None, seed: int = 0, config: FamilyConfig | None = None
) -> list[Scene]:
    """A family's named benchmark set: scenes ``0 .. n-1`` (a pure function of its
    arguments; a longer set starts with the shorter one).

    Args:
        name: The family (``borderline``, ``doorways``, ``corridor_alcove``, ``stools``).
        n: Number of scenes; default :data:`DEFAULT_SET_SIZE`.
        seed: The set's seed.
        config: Family parameters (default: the family's defaults).

    Raises:
        SceneError: Unknown family or ``n < 0``.
    """
    names = set_scene_names(name, n, seed)
    return [family_scene(name, i, seed, config) for i in range(len(names))]


def set_scene_names(name: str, n: int | None = None, seed: int = 0) -> list[str]:
    """The scene names of a family's set, without drawing the scenes (for the registry:
    a set name expands to these, each resolved by :func:`scene_from_family_name`).

    Raises:
        SceneError: Unknown family or ``n < 0``.
    """
    if name not in FAMILIES:
        raise SceneError(f"unknown scene family '{name}' (known: {', '.join(FAMILIES)})")
    count = DEFAULT_SET_SIZE[name] if n is None else n
    if count < 0:
        raise SceneError(f"family '{name}': the set size must be >= 0")
    return [family_scene_name(name, i, seed) for i in range(count)]


def parse_family_scene_name(name: str) -> tuple[str, int, int] | None:
    """``(family, seed, index)`` of a name such as ``borderline_007`` (None: not one)."""
    hit = _NAME.match(name)
    if hit is None:
        return None
    return hit["family"], int(hit["seed"] or 0), int(hit["index"])


def scene_from_family_name(name: str) -> Scene | None:
    """The family scene a name stands for (default config), or None when the name is not
    of the form ``<family>[_s<seed>]_<index>`` (the registry's hook)."""
    parsed = parse_family_scene_name(name)
    if parsed is None:
        return None
    family, seed, index = parsed
    return family_scene(family, index, seed)

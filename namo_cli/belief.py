"""What the robot knows: the static map plus the movable boxes it has detected.

Movable boxes are not in the robot's map until a lidar ray hits them within the
detection range (DESIGN.md section 3); after that they are obstacles for every plan,
at the pose the robot estimates (exact in the simple tier).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy.ndimage import binary_dilation, distance_transform_edt

from namo_cli.geometry.astar import GridPath, shortest_path
from namo_cli.geometry.grid import GridSpec, rasterize_rectangle, rectangle_window
from namo_cli.geometry.inflate import distance_to_obstacles_m
from namo_cli.geometry.visibility import visibility_from_ranges
from namo_cli.scenes.raster import nearest_free_cell


class Scan(Protocol):
    """What the visible area needs of a lidar scan (:class:`namo_cli.sim.lidar.LidarScan`)."""

    origin_xy: tuple[float, float]
    angles_rad: np.ndarray
    ranges_m: np.ndarray
    max_range_m: float


@dataclass(frozen=True)
class KnownBox:
    """A detected movable box: pose ``(x [m], y [m], yaw [rad])`` and sides [m]."""

    name: str
    pose: tuple[float, float, float]
    size_m: tuple[float, float]


class PlanningCache(dict):
    """A content-addressed cache of planning intermediates (values depend only on their
    keys): shared, never copied, by every copy of the map and every snapshot of an episode
    (a branch cannot change what a key means). At most ``max_items`` entries (the oldest
    go first); unbounded when None."""

    def __init__(self, max_items: int | None = None) -> None:
        super().__init__()
        self.max_items = max_items

    def __setitem__(self, key: object, value: object) -> None:
        if self.max_items is not None and key not in self and len(self) >= self.max_items:
            del self[next(iter(self))]
        super().__setitem__(key, value)

    def __copy__(self) -> PlanningCache:
        return self

    def __deepcopy__(self, memo: dict[int, object]) -> PlanningCache:
        return self


@dataclass
class Belief:
    """The robot's map.

    Attributes:
        spec: The grid.
        static: ``(H, W) bool`` static obstacles.
        robot_radius_m: Robot radius [m].
        margin_m: Clearance kept beyond the radius when planning [m]: the planner's
            cell-centre test and the follower's tracking error then never bring the
            disc into contact, and "does this box block my path" (exact geometry, the
            bare radius) agrees with the planner.
        boxes: Detected boxes by name.
        avoid: Boxes the planner treats as obstacles: those the robot has decided about
            (bypassed, or put in a stock region). A box detected but not decided about
            stays out of the plan (the paper: the robot resumes its path and decides when
            a box blocks it).
    """

    spec: GridSpec
    static: np.ndarray
    robot_radius_m: float
    margin_m: float = 0.03
    boxes: dict[str, KnownBox] = field(default_factory=dict)
    avoid: set[str] = field(default_factory=set)
    # The static map's distance transform (by edge rule) and the cells far from it (by
    # distance), shared with the copies (:meth:`with_box`): the static map never
    # changes, and the transform is most of a plan's time on a building-sized grid.
    _static_clear: PlanningCache = field(default_factory=PlanningCache, repr=False, compare=False)
    #: Planning intermediates that recur while deciding: the pull planner's box
    #: footprints (the same box and grasp give the same 32 footprints for every stock
    #: pose tried, :func:`~namo_cli.planning.motion.plan_pull`; a few KB each) and the
    #: symbolic task plans (:func:`~namo_cli.removal.types.task_plan_tail`).
    planning_cache: PlanningCache = field(
        default_factory=lambda: PlanningCache(max_items=512), repr=False, compare=False
    )

    def box_mask(self, name: str) -> np.ndarray:
        """``(H, W) bool`` footprint of a known box."""
        b = self.boxes[name]
        return rasterize_rectangle(self.spec, b.pose[:2], b.size_m, b.pose[2])

    def all_except(self, *names: str) -> set[str]:
        """Every known box but ``names``: what is physically in the way of a motion."""
        return set(self.boxes) - set(names)

    def undecided(self) -> list[str]:
        """Known boxes not yet decided about, in detection order."""
        return [n for n in self.boxes if n not in self.avoid]

    def obstacles(self, boxes: Iterable[str] | None = None) -> np.ndarray:
        """``(H, W) bool``: the static map plus ``boxes`` (every known box when None)."""
        occ = self.static.copy()
        for name in self.boxes if boxes is None else boxes:
            occ |= self.box_mask(name)
        return occ

    def free(self, boxes: Iterable[str] | None = None) -> np.ndarray:
        """``(H, W) bool`` where the robot's centre may be (obstacles inflated by
        radius + margin)."""
        reach = self.robot_radius_m + self.margin_m
        free = self.static_clear(reach).copy()
        self.clear_of_boxes(free, self.boxes if boxes is None else boxes, reach)
        return free

    def static_clear(self, distance_m: float, edge: bool = True) -> np.ndarray:
        """``(H, W) bool`` cells farther than ``distance_m`` [m] from every static
        obstacle cell (and from beyond the map's edge when ``edge``). Shared: do not
        modify."""
        key = (float(distance_m), bool(edge))
        clear = self._static_clear.get(key)
        if clear is None:
            clear = self.static_distance_m(edge) > distance_m
            self._static_clear[key] = clear
        return clear

    def static_distance_m(self, edge: bool = True) -> np.ndarray:
        """``(H, W) float`` distance [m] from each cell to the nearest static obstacle cell
        (or the map's edge when ``edge``): one transform per map, shared by the copies.
        The static map is known before an episode starts, so the episode computes this
        while it loads the map, as a costmap inflates its static layer. Do not modify."""
        key = ("distance", bool(edge))
        dist = self._static_clear.get(key)
        if dist is None:
            res = self.spec.resolution_m
            if edge:
                dist = distance_to_obstacles_m(self.static, res)
            else:
                dist = distance_transform_edt(~self.static) * res
            self._static_clear[key] = dist
        return dist

    def clear_of_boxes(
        self, out: np.ndarray, boxes: Iterable[str], distance_m: float, off_static: bool = False
    ) -> None:
        """Keep in ``out`` (``(H, W) bool``, in place) only the cells farther than
        ``distance_m`` [m] from every cell of ``boxes`` (those cells on the static map left
        out when ``off_static``).

        The distance to the nearest of several obstacle sets is the smallest of the
        distances to each, so each box only clears the cells within reach of it: the
        same set as one transform of the whole map, at a box's cost.
        """
        res = self.spec.resolution_m
        pad = int(math.ceil(distance_m / res)) + 1
        for name in boxes:
            b = self.boxes[name]
            r0, r1, c0, c1, inside = rectangle_window(
                self.spec, b.pose[:2], b.size_m, b.pose[2], pad_cells=pad
            )
            if off_static:
                inside &= ~self.static[r0:r1, c0:c1]
            if inside.any():
                out[r0:r1, c0:c1] &= distance_transform_edt(~inside) * res > distance_m

    def plan(
        self,
        start_xy_m: tuple[float, float],
        goal_xy_m: tuple[float, float],
        boxes: Iterable[str] | None = None,
    ) -> GridPath | None:
        """Shortest path (A*) on the static map plus ``boxes`` inflated, or ``None``.

        Args:
            start_xy_m: Start [m]; one that grazes an inflated obstacle (the robot
                stands right beside a box it just released) snaps to the nearest free cell.
            goal_xy_m: Goal [m].
            boxes: Boxes that are obstacles; the decided ones (:attr:`avoid`) when None.
        """
        free = self.free(self.avoid if boxes is None else boxes)
        start = nearest_free_cell(free, self.spec, *start_xy_m)
        goal_rc = self.spec.world_to_cell(*goal_xy_m)
        if start is None or not self.spec.contains(*goal_rc) or not free[goal_rc]:
            return None
        return shortest_path(free, start, goal_rc, self.spec.resolution_m)

    def with_box(self, placed: KnownBox) -> Belief:
        """A copy of this map with ``placed`` known and decided about: the map as it will
        be once that box is put down there (the original is not changed)."""
        trial = Belief(self.spec, self.static, self.robot_radius_m, self.margin_m)
        trial._static_clear = self._static_clear
        trial.planning_cache = self.planning_cache
        trial.boxes = {**self.boxes, placed.name: placed}
        trial.avoid = set(self.avoid) | {placed.name}
        return trial

    def visible_area(
        self,
        scans: Sequence[Scan],
        name: str,
        *,
        origin_xy: tuple[float, float] | None = None,
        range_slack_m: float = 0.0,
        band_m: float = 0.0,
    ) -> np.ndarray:
        """``(H, W) bool`` free space seen at the detection of box ``name`` (``M_visi``).

        The union over ``scans`` of what their rays cross, clipped at the known map (the
        static map and every known box but ``name``); the box's own footprint counts as
        clear, since it is the thing being moved.

        Args:
            scans: One scan, or the last few (a noisy scan leaves holes).
            name: The detected box.
            origin_xy: Where the rays start [m]; each scan's own origin when None.
            range_slack_m: Added to every range (the lidar noise's spread) [m].
            band_m: The union is widened by this much and clipped at the known map
                again (the position estimate's spread: a pose error shifts the whole scan
                against the map) [m].
        """
        occupied = self.obstacles(self.all_except(name))
        visible = np.zeros(self.spec.shape, dtype=bool)
        for sc in scans:
            ranges = sc.ranges_m
            if range_slack_m > 0.0:
                ranges = np.minimum(ranges + range_slack_m, sc.max_range_m)
            x, y = sc.origin_xy if origin_xy is None else origin_xy
            seen = visibility_from_ranges(ranges, sc.angles_rad, x, y, self.spec, occupied=occupied)
            visible = seen if len(scans) == 1 else visible | seen
        band_px = int(round(band_m / self.spec.resolution_m))
        if band_px > 0:
            visible = binary_dilation(visible, iterations=band_px) & ~occupied
        return visible | (self.box_mask(name) & ~self.static)

    def path_blocked_by(self, name: str, path_cells: np.ndarray) -> bool:
        """Whether the robot, following ``path_cells``, would touch box ``name``."""
        if len(path_cells) == 0:
            return False
        b = self.boxes[name]
        xy = self.spec.cells_to_world(path_cells)
        return bool((distance_to_box_m(xy, b) <= self.robot_radius_m).any())


def distance_to_box_m(points_xy_m: np.ndarray, box: KnownBox) -> np.ndarray:
    """Euclidean distance [m] from ``(N, 2)`` points to a box's rectangle (0 inside)."""
    c, s = np.cos(box.pose[2]), np.sin(box.pose[2])
    dx = points_xy_m[:, 0] - box.pose[0]
    dy = points_xy_m[:, 1] - box.pose[1]
    local_x = np.abs(c * dx + s * dy) - box.size_m[0] / 2.0
    local_y = np.abs(-s * dx + c * dy) - box.size_m[1] / 2.0
    return np.hypot(np.maximum(local_x, 0.0), np.maximum(local_y, 0.0))

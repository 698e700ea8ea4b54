"""What a scene makes a NAMO strategy face: shortest path, detours, room to stock a box.

Between the centres of the start and goal regions this measures, on the static map
inflated by the robot radius:

* the shortest path length (the robot does not know the boxes when it plans);
* for each box, whether that path runs into it (the path dilated by the robot radius,
  i.e. the area the robot sweeps, overlaps the box footprint), where along it, and how
  far ahead the robot first sees it (within the detection range, in line of sight);
* for each box ``k``, the detour: the shortest path with boxes ``1..k`` added as
  obstacles (``detour_m``, what priority bypass meets when it bypasses every box in turn)
  and with box ``k`` alone (``detour_alone_m``, what a robot that removed the earlier
  boxes meets); ``inf`` when no path exists;
* for each box, whether a stock pose exists within 1 m of it: a free, box-sized square
  off the dilated path, in line of sight of the box (an approximation of III-B's two
  constraints: clear of the path, in visible free space).

These are a scene's design checks (the tests hold the paper's environments to them, the
procedural generator its boxes) and a table for the report; strategies compute their
own costs at run time.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.ndimage import distance_transform_edt
from skimage.draw import line

from namo_cli.geometry.astar import GridPath, shortest_path
from namo_cli.geometry.grid import GridSpec
from namo_cli.geometry.inflate import inflate
from namo_cli.scenes.raster import rasterize_scene, rect_mask
from namo_cli.scenes.scene import Rect, Scene

#: A stock pose must lie within this distance of the box's centre [m] (the 2 m local map).
STOCK_REACH_M = 1.0


def region_cell(spec: GridSpec, region: Rect, free: np.ndarray) -> tuple[int, int] | None:
    """The cell a region's episodes are measured from: its centre, or if that is blocked
    the region's free cell nearest the centre; None when the region has no free cell.

    Args:
        spec: The grid.
        region: Start or goal region [m].
        free: ``(H, W) bool``, True where the robot's centre may be.
    """
    row, col = spec.world_to_cell(*region.center)
    if spec.contains(row, col) and free[row, col]:
        return row, col
    cells = np.argwhere(rect_mask(spec, region) & free)
    if len(cells) == 0:
        return None
    best = np.argmin(np.hypot(cells[:, 0] - row, cells[:, 1] - col))
    return int(cells[best, 0]), int(cells[best, 1])


def plan(
    static: np.ndarray,
    extra: np.ndarray | None,
    start: tuple[int, int] | None,
    goal: tuple[int, int] | None,
    robot_radius_m: float,
    resolution_m: float,
) -> GridPath | None:
    """Shortest path on ``static | extra`` inflated by the robot radius (None: no path)."""
    if start is None or goal is None:
        return None
    occupied = static if extra is None else static | extra
    free = ~inflate(occupied, robot_radius_m, resolution_m)
    return shortest_path(free, start, goal, resolution_m)


def swept_mask(
    shape: tuple[int, int], path: GridPath, robot_radius_m: float, resolution_m: float
) -> np.ndarray:
    """``(H, W) bool``: the area the robot's disc sweeps along ``path``.

    A small inline dilation (distance transform of the path cells), kept here so scenes do
    not depend on the planning modules.
    """
    cells = np.zeros(shape, dtype=bool)
    cells[path.cells[:, 0], path.cells[:, 1]] = True
    return distance_transform_edt(~cells) * resolution_m <= robot_radius_m


def arc_lengths_m(path: GridPath, resolution_m: float) -> np.ndarray:
    """``(N,)`` distance [m] along ``path`` from its start to each of its cells."""
    steps = np.hypot(*np.diff(path.cells.astype(float), axis=0).T)
    return np.concatenate([[0.0], np.cumsum(steps)]) * resolution_m


def _line_of_sight(static: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    rr, cc = line(a[0], a[1], b[0], b[1])
    return not static[rr, cc].any()


def _centre_cell(mask: np.ndarray) -> tuple[int, int]:
    rows, cols = np.nonzero(mask)
    return round(float(rows.mean())), round(float(cols.mean()))


def stock_distance_m(
    static: np.ndarray,
    box: np.ndarray,
    others: np.ndarray,
    swept: np.ndarray,
    side_m: float,
    resolution_m: float,
) -> float:
    """Distance [m] from a box to its nearest stock pose within :data:`STOCK_REACH_M`.

    A stock pose is a cell whose box-sized square (side ``side_m``) holds no static
    obstacle, no other box and no swept-path cell, in line of sight of the box's centre.
    The box's own footprint is clear: it is the thing being moved.

    Args:
        static: ``(H, W) bool`` static obstacles.
        box: ``(H, W) bool`` footprint of the box.
        others: ``(H, W) bool`` footprints of the other boxes.
        swept: ``(H, W) bool`` area swept by the robot along its path.
        side_m: Side of the square tested [m] (the box's longer side).
        resolution_m: Cell side [m/px].

    Returns:
        The distance [m], or ``inf`` when no stock pose is in reach.
    """
    if not box.any():
        return math.inf
    bad = static | others | swept
    half = max(math.ceil(side_m / resolution_m / 2.0), 1)
    # Summed-area table: a pose is valid when no bad cell lies in its square; off-map is bad.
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
    candidates = np.argwhere(window == 0)
    if len(candidates) == 0:
        return math.inf
    centre = _centre_cell(box)
    dist = np.hypot(candidates[:, 0] - centre[0], candidates[:, 1] - centre[1])
    reach_px = STOCK_REACH_M / resolution_m
    for idx in np.argsort(dist):
        if dist[idx] > reach_px:
            break
        cand = (int(candidates[idx, 0]), int(candidates[idx, 1]))
        if _line_of_sight(static, centre, cand):
            return float(dist[idx] * resolution_m)
    return math.inf


def contact_index(
    path: GridPath, box: np.ndarray, robot_radius_m: float, resolution_m: float
) -> int | None:
    """Index of the first path cell where the robot's disc touches ``box`` (None: never)."""
    near = distance_transform_edt(~box)[path.cells[:, 0], path.cells[:, 1]] * resolution_m
    hits = np.nonzero(near <= robot_radius_m)[0]
    return int(hits[0]) if len(hits) else None


def sight_m(
    static: np.ndarray,
    box: np.ndarray,
    path: GridPath,
    contact: int,
    arcs: np.ndarray,
    resolution_m: float,
    detection_range_m: float,
) -> float:
    """Path length [m] between first seeing the box and touching it.

    Seen = within ``detection_range_m`` of the footprint with a static-free line to its
    centre (a proxy for a lidar ray reaching its near face).
    """
    near = distance_transform_edt(~box)[path.cells[:, 0], path.cells[:, 1]] * resolution_m
    centre = _centre_cell(box)
    for i in range(contact + 1):
        if near[i] <= detection_range_m and _line_of_sight(
            static, (int(path.cells[i, 0]), int(path.cells[i, 1])), centre
        ):
            return float(arcs[contact] - arcs[i])
    return 0.0


def scene_properties(
    scene: Scene,
    robot_radius_m: float,
    resolution_m: float,
    detection_range_m: float = 2.0,
) -> dict[str, Any]:
    """The scene's path, detour and stock-space table.

    Args:
        scene: The scene (boxes in the order the robot meets them, by convention).
        robot_radius_m: Robot disc radius [m].
        resolution_m: Grid cell side [m/px].
        detection_range_m: Range within which the lidar detects a box [m].

    Returns:
        ``{"shortest_m": float, "boxes": [per box dict]}``; each box dict holds
        ``name``; ``on_path`` (bool); ``path_position_m`` (arc length where the swept
        path first touches it, or None); ``sight_m`` (path length between first seeing
        the box and touching it, 0 when off the path); ``detour_m`` and
        ``detour_ratio`` (boxes 1..k as obstacles); ``detour_alone_m`` and
        ``detour_alone_ratio`` (box k only); ``detour_extra_m`` (``detour_alone_m -
        shortest_m``); ``stock_space`` (bool) and ``stock_distance_m`` (to the nearest
        stock pose, or inf). Lengths [m]; ``inf`` when no path exists.
    """
    grid = rasterize_scene(scene, resolution_m)
    shape = grid.spec.shape
    free = ~inflate(grid.static, robot_radius_m, resolution_m)
    start = region_cell(grid.spec, scene.start_region, free)
    goal = region_cell(grid.spec, scene.goal_region, free)
    path = plan(grid.static, None, start, goal, robot_radius_m, resolution_m)
    shortest = path.length_m if path is not None else math.inf
    swept = (
        swept_mask(shape, path, robot_radius_m, resolution_m)
        if path is not None
        else np.zeros(shape, dtype=bool)
    )
    union = grid.boxes_union

    def ratio(length_m: float) -> float:
        return length_m / shortest if 0 < shortest < math.inf else math.inf

    boxes: list[dict[str, Any]] = []
    upto = np.zeros(shape, dtype=bool)
    for box, mask in zip(scene.boxes, grid.box_masks, strict=True):
        upto = upto | mask
        position, seen = None, 0.0
        contact = (
            contact_index(path, mask, robot_radius_m, resolution_m) if path is not None else None
        )
        if path is not None and contact is not None:
            arcs = arc_lengths_m(path, resolution_m)
            position = float(arcs[contact])
            seen = sight_m(grid.static, mask, path, contact, arcs, resolution_m, detection_range_m)
        detour_upto = plan(grid.static, upto, start, goal, robot_radius_m, resolution_m)
        detour_alone = plan(grid.static, mask, start, goal, robot_radius_m, resolution_m)
        upto_m = detour_upto.length_m if detour_upto is not None else math.inf
        alone_m = detour_alone.length_m if detour_alone is not None else math.inf
        others = union & ~mask
        stock = stock_distance_m(
            grid.static, mask, others, swept, max(box.size_x_m, box.size_y_m), resolution_m
        )
        boxes.append(
            {
                "name": box.name,
                "on_path": contact is not None,
                "path_position_m": position,
                "sight_m": seen,
                "detour_m": upto_m,
                "detour_ratio": ratio(upto_m),
                "detour_alone_m": alone_m,
                "detour_alone_ratio": ratio(alone_m),
                "detour_extra_m": alone_m - shortest,
                "stock_space": bool(np.isfinite(stock)),
                "stock_distance_m": stock,
            }
        )
    return {"shortest_m": shortest, "boxes": boxes}


def format_properties(name: str, props: dict[str, Any]) -> str:
    """The table as text, one line per box (for reports and ``print``)."""
    head = f"{name:<12} shortest {props['shortest_m']:6.2f} m"
    if not props["boxes"]:
        return head + "  (no boxes)"
    lines = []
    for b in props["boxes"]:
        lines.append(
            f"{head} | {b['name']:<5} on_path={b['on_path']!s:<5} "
            f"at {b['path_position_m'] or 0.0:5.2f} m, seen {b['sight_m']:4.2f} m ahead | "
            f"detour 1..k {b['detour_m']:6.2f} ({b['detour_ratio']:4.2f}x) | "
            f"alone {b['detour_alone_m']:6.2f} ({b['detour_alone_ratio']:4.2f}x, "
            f"{b['detour_extra_m']:+6.2f} m) | stock {b['stock_distance_m']:4.2f} m"
        )
    return "\n".join(lines)

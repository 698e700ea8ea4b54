"""What a scene makes a NAMO strategy face: shortest path, detours, room to stock a box.

Between the centres of the start and goal regions this measures, on the static map
inflated by the robot radius:

* the shortest path length (the robot does not know the boxes when it plans);
* for each box, whether that path runs into it (the path dilated by the robot radius,
  i.e. the area the robot sweeps, overlaps the box footprint), and where along it;
* for each box ``k``, the detour: the shortest path with boxes ``1..k`` added as
  obstacles (``detour_m``, what priority bypass meets when it bypasses every box in turn)
  and with box ``k`` alone (``detour_alone_m``, what a robot that removed the earlier
  boxes meets); ``inf`` when no path exists;
* for each box, whether a stock pose exists within 1 m of it: a free, box-sized square
  off the dilated path, in line of sight of the box (an approximation of III-B's two
  constraints: clear of the path, in visible free space).

These are a scene's design checks (the tests hold the paper's environments to them)
and a table for the report; strategies compute their own costs at run time.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.ndimage import distance_transform_edt
from skimage.draw import line

from namo_cli.geometry.astar import GridPath, shortest_path
from namo_cli.geometry.inflate import inflate
from namo_cli.scenes.raster import SceneGrid, rasterize_scene, rect_mask
from namo_cli.scenes.scene import Rect, Scene

#: A stock pose must lie within this distance of the box's centre [m] (the 2 m local map).
STOCK_REACH_M = 1.0


def _region_cell(grid: SceneGrid, region: Rect, free: np.ndarray) -> tuple[int, int] | None:
    """The region's centre cell, or its free cell nearest the centre when that is blocked."""
    row, col = grid.spec.world_to_cell(*region.center)
    if grid.spec.contains(row, col) and free[row, col]:
        return row, col
    cells = np.argwhere(rect_mask(grid.spec, region) & free)
    if len(cells) == 0:
        return None
    best = np.argmin(np.hypot(cells[:, 0] - row, cells[:, 1] - col))
    return int(cells[best, 0]), int(cells[best, 1])


def _dilate(mask: np.ndarray, radius_m: float, resolution_m: float) -> np.ndarray:
    """Cells within ``radius_m`` of a True cell of ``mask`` (off-map is not True here)."""
    if not mask.any():
        return np.zeros_like(mask)
    return distance_transform_edt(~mask) * resolution_m <= radius_m


def _path_mask(shape: tuple[int, int], path: GridPath) -> np.ndarray:
    out = np.zeros(shape, dtype=bool)
    out[path.cells[:, 0], path.cells[:, 1]] = True
    return out


def _arc_lengths_m(path: GridPath, resolution_m: float) -> np.ndarray:
    steps = np.hypot(*np.diff(path.cells.astype(float), axis=0).T)
    return np.concatenate([[0.0], np.cumsum(steps)]) * resolution_m


def _plan(
    static: np.ndarray,
    extra: np.ndarray | None,
    start: tuple[int, int] | None,
    goal: tuple[int, int] | None,
    robot_radius_m: float,
    resolution_m: float,
) -> GridPath | None:
    if start is None or goal is None:
        return None
    occupied = static if extra is None else static | extra
    free = ~inflate(occupied, robot_radius_m, resolution_m)
    return shortest_path(free, start, goal, resolution_m)


def _line_of_sight(static: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    rr, cc = line(a[0], a[1], b[0], b[1])
    return not static[rr, cc].any()


def _stock_space(
    grid: SceneGrid,
    index: int,
    swept: np.ndarray,
    resolution_m: float,
    side_m: float,
) -> float:
    """Distance [m] from box ``index`` to its nearest stock pose within reach, or ``inf``."""
    mask = grid.box_masks[index]
    if not mask.any():
        return math.inf
    others = np.zeros_like(mask)
    for k, m in enumerate(grid.box_masks):
        if k != index:
            others |= m
    # The box's own footprint is clear: it is the thing being moved.
    bad = grid.static | others | swept
    half = max(math.ceil(side_m / resolution_m / 2.0), 1)
    # Summed-area table: a pose is valid when no bad cell lies in its box-sized square.
    padded = np.pad(bad, half + 1, constant_values=True).astype(np.int32)
    sat = padded.cumsum(0).cumsum(1)
    h, w = bad.shape
    r = np.arange(h)[:, None] + half + 1
    c = np.arange(w)[None, :] + half + 1
    window = (
        sat[r + half, c + half]
        - sat[r - half - 1, c + half]
        - sat[r + half, c - half - 1]
        + sat[r - half - 1, c - half - 1]
    )
    valid = window == 0
    rows, cols = np.nonzero(mask)
    centre = (round(float(rows.mean())), round(float(cols.mean())))
    reach_px = STOCK_REACH_M / resolution_m
    candidates = np.argwhere(valid)
    if len(candidates) == 0:
        return math.inf
    dist = np.hypot(candidates[:, 0] - centre[0], candidates[:, 1] - centre[1])
    order = np.argsort(dist)
    for idx in order:
        if dist[idx] > reach_px:
            break
        cand = (int(candidates[idx, 0]), int(candidates[idx, 1]))
        if _line_of_sight(grid.static, centre, cand):
            return float(dist[idx] * resolution_m)
    return math.inf


def _sight_m(
    grid: SceneGrid,
    mask: np.ndarray,
    path: GridPath,
    near_m: np.ndarray,
    contact: int,
    arcs: np.ndarray,
    detection_range_m: float,
) -> float:
    """How far along the path [m] before touching the box the robot first sees it.

    Seen = within ``detection_range_m`` of the footprint, with a static-free line to
    the box's centre (a proxy for a lidar ray reaching its near face).
    """
    rows, cols = np.nonzero(mask)
    centre = (round(float(rows.mean())), round(float(cols.mean())))
    for i in range(contact + 1):
        if near_m[i] <= detection_range_m and _line_of_sight(
            grid.static, (int(path.cells[i, 0]), int(path.cells[i, 1])), centre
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
        stock pose, or inf). Lengths [m]; ``inf``
        when no path exists.
    """
    grid = rasterize_scene(scene, resolution_m)
    free = ~inflate(grid.static, robot_radius_m, resolution_m)
    start = _region_cell(grid, scene.start_region, free)
    goal = _region_cell(grid, scene.goal_region, free)
    path = _plan(grid.static, None, start, goal, robot_radius_m, resolution_m)
    shortest = path.length_m if path is not None else math.inf
    swept = (
        _dilate(_path_mask(grid.spec.shape, path), robot_radius_m, resolution_m)
        if path is not None
        else np.zeros(grid.spec.shape, dtype=bool)
    )
    arcs = _arc_lengths_m(path, resolution_m) if path is not None else None
    boxes: list[dict[str, Any]] = []
    upto = np.zeros(grid.spec.shape, dtype=bool)
    for k, (box, mask) in enumerate(zip(scene.boxes, grid.box_masks, strict=True)):
        upto = upto | mask
        on_path = bool((swept & mask).any())
        position = None
        sight = 0.0
        if on_path and path is not None and arcs is not None:
            near = distance_transform_edt(~mask)[path.cells[:, 0], path.cells[:, 1]] * resolution_m
            first = int(np.argmax(near <= robot_radius_m))
            position = float(arcs[first])
            sight = _sight_m(grid, mask, path, near, first, arcs, detection_range_m)
        detour_upto = _plan(grid.static, upto, start, goal, robot_radius_m, resolution_m)
        detour_alone = _plan(grid.static, mask, start, goal, robot_radius_m, resolution_m)
        upto_m = detour_upto.length_m if detour_upto is not None else math.inf
        alone_m = detour_alone.length_m if detour_alone is not None else math.inf
        stock = _stock_space(grid, k, swept, resolution_m, max(box.size_x_m, box.size_y_m))
        boxes.append(
            {
                "name": box.name,
                "on_path": on_path,
                "path_position_m": position,
                "detour_m": upto_m,
                "detour_ratio": upto_m / shortest if shortest > 0 else math.inf,
                "detour_alone_m": alone_m,
                "detour_alone_ratio": alone_m / shortest if shortest > 0 else math.inf,
                "detour_extra_m": alone_m - shortest,
                "sight_m": sight,
                "stock_space": bool(np.isfinite(stock)),
                "stock_distance_m": stock,
            }
        )
    return {"shortest_m": shortest, "boxes": boxes}


def format_properties(name: str, props: dict[str, Any]) -> str:
    """One line per box: ``name shortest | box on_path detour ratio extra stock``."""
    lines = []
    for b in props["boxes"] or [{}]:
        if not b:
            lines.append(f"{name:<12} shortest {props['shortest_m']:6.2f} m  (no boxes)")
            continue
        lines.append(
            f"{name:<12} shortest {props['shortest_m']:6.2f} m | {b['name']:<6} "
            f"on_path={b['on_path']!s:<5} at {b['path_position_m'] or 0.0:5.2f} m  "
            f"detour {b['detour_m']:6.2f} ({b['detour_ratio']:4.2f}x)  "
            f"alone {b['detour_alone_m']:6.2f} ({b['detour_alone_ratio']:4.2f}x, "
            f"+{b['detour_extra_m']:5.2f} m)  seen {b['sight_m']:4.2f} m before  "
            f"stock {b['stock_distance_m']:4.2f} m"
        )
    return "\n".join(lines)

"""Rasterise a scene into occupancy grids, and check its geometry.

The static grid holds walls, static rectangles and a real map's occupied cells;
movable boxes are kept apart (``box_masks``) because the robot does not know them
until it detects them (DESIGN.md section 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from namo_cli.errors import SceneError
from namo_cli.geometry.grid import GridSpec, rasterize_aabb, rasterize_rectangle
from namo_cli.geometry.inflate import inflate
from namo_cli.scenes.occupancy import OccupancyImage
from namo_cli.scenes.polygon import rasterize_rings
from namo_cli.scenes.scene import MovableBox, Rect, Scene


@dataclass(frozen=True, eq=False)
class SceneGrid:
    """A scene at the working resolution.

    Attributes:
        spec: Where the grid lies in the world.
        static: ``(H, W) bool``, True = static obstacle.
        box_masks: One ``(H, W) bool`` footprint per movable box, in scene order.
        start_region: ``(H, W) bool`` cells of the start region.
        goal_region: ``(H, W) bool`` cells of the goal region.
    """

    spec: GridSpec
    static: np.ndarray
    box_masks: tuple[np.ndarray, ...]
    start_region: np.ndarray
    goal_region: np.ndarray

    @property
    def boxes_union(self) -> np.ndarray:
        """``(H, W) bool``: every movable box's footprint."""
        out = np.zeros(self.spec.shape, dtype=bool)
        for mask in self.box_masks:
            out |= mask
        return out


def box_mask(spec: GridSpec, box: MovableBox) -> np.ndarray:
    """``(H, W) bool`` footprint of a movable box (a rectangle, or its polygon)."""
    if box.outline_m is not None:
        return rasterize_rings(spec, [box.footprint()])
    return rasterize_rectangle(spec, (box.x_m, box.y_m), (box.size_x_m, box.size_y_m), box.yaw_rad)


def box_mask_at(
    spec: GridSpec, box: MovableBox, x_m: float, y_m: float, yaw_rad: float
) -> np.ndarray:
    """``(H, W) bool`` footprint of ``box`` moved to pose ``(x_m, y_m, yaw_rad)`` [m, rad]."""
    if box.outline_m is not None:
        return rasterize_rings(spec, [box.footprint_at(x_m, y_m, yaw_rad)])
    return rasterize_rectangle(spec, (x_m, y_m), (box.size_x_m, box.size_y_m), yaw_rad)


def rect_mask(spec: GridSpec, rect: Rect) -> np.ndarray:
    """``(H, W) bool`` cells of an axis-aligned rectangle."""
    return rasterize_aabb(spec, rect.x_min, rect.y_min, rect.x_max, rect.y_max)


def _resample_occupancy(image: OccupancyImage, spec: GridSpec) -> np.ndarray:
    """A real map on ``spec``: each cell takes the image pixel under its centre.

    Sampling at cell centres keeps every pixel at its world place for any ratio of
    resolutions; outside the image is free (the scene's bounds are walls anyway).
    """
    xs, ys = spec.cell_centres()
    cols = np.floor((xs - image.origin_x_m) / image.resolution_m).astype(np.int64)
    rows = np.floor((ys - image.origin_y_m) / image.resolution_m).astype(np.int64)
    h, w = image.occupied.shape
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    out = np.zeros(spec.shape, dtype=bool)
    out[inside] = image.occupied[rows[inside], cols[inside]]
    return out


def rasterize_scene(scene: Scene, resolution_m: float) -> SceneGrid:
    """Rasterise ``scene`` at ``resolution_m`` [m/px] (0.025 in the paper)."""
    spec = GridSpec.covering(scene.width_m, scene.height_m, resolution_m)
    static = np.zeros(spec.shape, dtype=bool)
    for rect in scene.static:
        static |= rect_mask(spec, rect)
    if scene.static_map is not None:
        static |= _resample_occupancy(scene.static_map, spec)
    return SceneGrid(
        spec=spec,
        static=static,
        box_masks=tuple(box_mask(spec, b) for b in scene.boxes),
        start_region=rect_mask(spec, scene.start_region),
        goal_region=rect_mask(spec, scene.goal_region),
    )


def validate_scene(scene: Scene, robot_radius_m: float, resolution_m: float) -> SceneGrid:
    """Check a scene's geometry; return its grid.

    Rejected: a start or goal region, or a box, leaving the bounds; a start or goal
    region overlapping a static obstacle or a movable box; a region with no cell where
    the robot (a disc of ``robot_radius_m``) fits; a box in a static obstacle; two boxes
    overlapping (more than 5 % of the smaller footprint).

    Raises:
        SceneError: One line naming the scene and the fault.
    """
    bounds = Rect(0.0, 0.0, scene.width_m, scene.height_m)
    for label, rect in (("start_region", scene.start_region), ("goal_region", scene.goal_region)):
        if (
            rect.x_min < bounds.x_min
            or rect.y_min < bounds.y_min
            or rect.x_max > bounds.x_max
            or rect.y_max > bounds.y_max
        ):
            raise SceneError(f"scene '{scene.name}': {label} leaves the bounds {bounds.as_list()}")
    for box in scene.boxes:
        br = box.bounding_rect()
        if br.x_min < 0 or br.y_min < 0 or br.x_max > scene.width_m or br.y_max > scene.height_m:
            raise SceneError(f"scene '{scene.name}': box '{box.name}' leaves the bounds")
    grid = rasterize_scene(scene, resolution_m)
    blocked_for_robot = inflate(grid.static, robot_radius_m, resolution_m)
    for label, region in (("start_region", grid.start_region), ("goal_region", grid.goal_region)):
        if not region.any():
            raise SceneError(f"scene '{scene.name}': {label} is smaller than one cell")
        if (region & grid.static).any():
            raise SceneError(f"scene '{scene.name}': {label} lies in a static obstacle")
        if (region & grid.boxes_union).any():
            raise SceneError(f"scene '{scene.name}': {label} overlaps a movable box")
        if not (region & ~blocked_for_robot).any():
            raise SceneError(
                f"scene '{scene.name}': {label} has no pose where the robot "
                f"(radius {robot_radius_m} m) fits"
            )
    for box, mask in zip(scene.boxes, grid.box_masks, strict=True):
        if (mask & grid.static).sum() > 0.05 * max(mask.sum(), 1):
            raise SceneError(f"scene '{scene.name}': box '{box.name}' lies in a static obstacle")
    for i, (a, ma) in enumerate(zip(scene.boxes, grid.box_masks, strict=True)):
        for b, mb in zip(scene.boxes[i + 1 :], grid.box_masks[i + 1 :], strict=True):
            # Boxes that merely touch share a row of boundary cells; overlap is more.
            if (ma & mb).sum() > 0.05 * max(min(ma.sum(), mb.sum()), 1):
                raise SceneError(f"scene '{scene.name}': boxes '{a.name}' and '{b.name}' overlap")
    return grid


def nearest_free_cell(
    free: np.ndarray, spec: GridSpec, x_m: float, y_m: float, within: np.ndarray | None = None
) -> tuple[int, int] | None:
    """The free cell closest to world point ``(x_m, y_m)``.

    Args:
        free: ``(H, W) bool``, True where the robot's centre may be.
        spec: The grid.
        x_m, y_m: The point [m].
        within: Optional ``(H, W) bool`` restricting the candidates (e.g. a region).

    Returns:
        ``(row, col)``, or ``None`` when no candidate is free.
    """
    r, c = spec.world_to_cell(x_m, y_m)
    h, w = free.shape
    if 0 <= r < h and 0 <= c < w and free[r, c] and (within is None or within[r, c]):
        return int(r), int(c)  # the usual case: the point's own cell
    # Growing windows: a candidate at distance d <= half the window's side is the
    # nearest, and the first of the nearest in row-major order, as in the whole grid.
    for half in (8, 32, 128, None):
        if half is None:  # the whole grid
            r0, r1, c0, c1 = 0, h, 0, w
        else:
            r0, r1 = max(r - half, 0), min(r + half + 1, h)
            c0, c1 = max(c - half, 0), min(c + half + 1, w)
            if r0 >= r1 or c0 >= c1:
                continue
        window = free[r0:r1, c0:c1]
        if within is not None:
            window = window & within[r0:r1, c0:c1]
        rows, cols = np.nonzero(window)
        if rows.size == 0:
            continue
        d2 = (rows + r0 - r) ** 2 + (cols + c0 - c) ** 2
        k = int(np.argmin(d2))
        if half is None or d2[k] <= half * half:
            return int(rows[k] + r0), int(cols[k] + c0)
    return None

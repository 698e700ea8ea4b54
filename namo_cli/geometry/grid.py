"""Occupancy grids: the cell convention, rasterisation of rectangles, and window crops.

Convention (every module follows it):

* A grid is a ``(H, W)`` array; row ``i`` grows with ``y``, column ``j`` with ``x``.
* Cell ``(i, j)`` covers ``[x0 + j r, x0 + (j + 1) r) x [y0 + i r, y0 + (i + 1) r)``
  where ``(x0, y0)`` is the grid origin [m] and ``r`` the resolution [m/px]; its centre
  is at ``x0 + (j + 0.5) r, y0 + (i + 0.5) r``.
* Occupancy grids are ``bool``: ``True`` is an obstacle.
* Pictures flip rows (``origin="lower"``) so that +y points up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GridSpec:
    """Where a grid lies in the world.

    Attributes:
        shape: ``(H, W)`` cells.
        resolution_m: Cell side [m/px].
        origin_x_m: World x of the grid's lower-left corner [m].
        origin_y_m: World y of the grid's lower-left corner [m].
    """

    shape: tuple[int, int]
    resolution_m: float
    origin_x_m: float = 0.0
    origin_y_m: float = 0.0

    @classmethod
    def covering(cls, width_m: float, height_m: float, resolution_m: float) -> GridSpec:
        """The grid covering ``[0, width_m] x [0, height_m]`` at ``resolution_m``."""
        shape = (round(height_m / resolution_m), round(width_m / resolution_m))
        return cls(shape=shape, resolution_m=resolution_m)

    def world_to_cell(self, x_m: float, y_m: float) -> tuple[int, int]:
        """The ``(row, col)`` of the cell containing world point ``(x_m, y_m)``."""
        col = int(np.floor((x_m - self.origin_x_m) / self.resolution_m))
        row = int(np.floor((y_m - self.origin_y_m) / self.resolution_m))
        return row, col

    def cell_to_world(self, row: float, col: float) -> tuple[float, float]:
        """World ``(x, y)`` [m] of the centre of cell ``(row, col)``."""
        return (
            self.origin_x_m + (col + 0.5) * self.resolution_m,
            self.origin_y_m + (row + 0.5) * self.resolution_m,
        )

    def cells_to_world(self, cells: np.ndarray) -> np.ndarray:
        """``(N, 2)`` world points [m] of the centres of ``(N, 2)`` ``(row, col)`` cells."""
        cells = np.asarray(cells, dtype=float).reshape(-1, 2)
        x = self.origin_x_m + (cells[:, 1] + 0.5) * self.resolution_m
        y = self.origin_y_m + (cells[:, 0] + 0.5) * self.resolution_m
        return np.stack([x, y], axis=1)

    def contains(self, row: int, col: int) -> bool:
        """Whether ``(row, col)`` lies on the grid."""
        return 0 <= row < self.shape[0] and 0 <= col < self.shape[1]

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """``(H, W)`` arrays of the x and y [m] of every cell centre."""
        h, w = self.shape
        xs = self.origin_x_m + (np.arange(w) + 0.5) * self.resolution_m
        ys = self.origin_y_m + (np.arange(h) + 0.5) * self.resolution_m
        return np.meshgrid(xs, ys)


def rectangle_window(
    spec: GridSpec,
    center_xy_m: tuple[float, float],
    size_m: tuple[float, float],
    yaw_rad: float = 0.0,
    pad_cells: int = 0,
) -> tuple[int, int, int, int, np.ndarray]:
    """An oriented rectangle's cells in a window of the grid: ``(r0, r1, c0, c1, inside)``
    with ``inside`` the ``(r1 - r0, c1 - c0) bool`` cells whose centre lies inside, for
    rows ``r0:r1`` and columns ``c0:c1`` (clipped to the grid, possibly empty); nothing
    outside the window is inside. ``pad_cells`` widens the window by that many cells.
    """
    cx, cy = center_xy_m
    half_w, half_h = size_m[0] / 2.0, size_m[1] / 2.0
    reach = np.hypot(half_w, half_h) + spec.resolution_m
    r0, c0 = spec.world_to_cell(cx - reach, cy - reach)
    r1, c1 = spec.world_to_cell(cx + reach, cy + reach)
    r0, c0 = max(r0 - pad_cells, 0), max(c0 - pad_cells, 0)
    r1 = min(r1 + pad_cells + 1, spec.shape[0])
    c1 = min(c1 + pad_cells + 1, spec.shape[1])
    if r0 >= r1 or c0 >= c1:
        return r0, r0, c0, c0, np.zeros((0, 0), dtype=bool)
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    xs = spec.origin_x_m + (np.arange(c0, c1) + 0.5) * spec.resolution_m - cx
    ys = spec.origin_y_m + (np.arange(r0, r1) + 0.5) * spec.resolution_m - cy
    gx, gy = np.meshgrid(xs, ys)
    local_x = c * gx + s * gy
    local_y = -s * gx + c * gy
    inside = (np.abs(local_x) <= half_w) & (np.abs(local_y) <= half_h)
    return r0, r1, c0, c1, inside


def rasterize_rectangle(
    spec: GridSpec,
    center_xy_m: tuple[float, float],
    size_m: tuple[float, float],
    yaw_rad: float = 0.0,
) -> np.ndarray:
    """Cells whose centre lies inside an oriented rectangle.

    Args:
        spec: The grid.
        center_xy_m: Rectangle centre [m].
        size_m: Side lengths ``(along its x, along its y)`` [m] before rotation.
        yaw_rad: Rotation about z [rad].

    Returns:
        ``(H, W) bool``: True inside the rectangle.
    """
    out = np.zeros(spec.shape, dtype=bool)
    r0, r1, c0, c1, inside = rectangle_window(spec, center_xy_m, size_m, yaw_rad)
    out[r0:r1, c0:c1] = inside
    return out


def rasterize_aabb(
    spec: GridSpec, x_min: float, y_min: float, x_max: float, y_max: float
) -> np.ndarray:
    """Cells whose centre lies in the axis-aligned box ``[x_min, x_max] x [y_min, y_max]`` [m].

    Returns:
        ``(H, W) bool``.
    """
    return rasterize_rectangle(
        spec,
        ((x_min + x_max) / 2.0, (y_min + y_max) / 2.0),
        (x_max - x_min, y_max - y_min),
        0.0,
    )


def crop_window(
    grid: np.ndarray, center_rc: tuple[int, int], size_px: int, fill: bool | float | int
) -> np.ndarray:
    """A ``size_px x size_px`` window of ``grid`` centred on a cell; off-map cells = ``fill``.

    The window covers rows ``r - size_px // 2 .. r - size_px // 2 + size_px - 1`` (and
    likewise columns), so for even sizes the centre cell is at index ``size_px // 2``.

    Args:
        grid: ``(H, W)`` array of any dtype.
        center_rc: ``(row, col)`` of the window centre.
        size_px: Window side [px] (80 for the stock-region maps, 40 for the cost masks).
        fill: Value of cells outside the map (obstacle / unseen, by convention).

    Returns:
        ``(size_px, size_px)`` array of ``grid``'s dtype.
    """
    h, w = grid.shape
    out = np.full((size_px, size_px), fill, dtype=grid.dtype)
    top = center_rc[0] - size_px // 2
    left = center_rc[1] - size_px // 2
    r0, r1 = max(top, 0), min(top + size_px, h)
    c0, c1 = max(left, 0), min(left + size_px, w)
    if r0 < r1 and c0 < c1:
        out[r0 - top : r1 - top, c0 - left : c1 - left] = grid[r0:r1, c0:c1]
    return out

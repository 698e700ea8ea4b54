"""The cost network's input: three binary masks centred on the robot (paper III-C).

"Centered at the robot, the local obstacle map M_obs is cropped from the global map.
The initial pose of obstacle and predicted stock region pose are converted to binary
masks by setting the obstacle as one and the background as zero." Here:

* channel 0, ``M_obs``: the static map (off-map cells are obstacle, as everywhere);
* channel 1: the box's footprint at its pose at detection;
* channel 2: the box's footprint at the stock pose (same yaw: proposers only translate).

**Window and resolution** (``cost.mask_px`` x ``cost.mask_resolution_m``): 40 px of
0.225 m, a 9 m square. What must fit, from the robot at the centre: the box centre up to
detection range + the box's half diagonal (2.0 + 0.35 m: a lidar ray hits the box's
face within 2 m), its stock pose up to ~1.5 m farther (the search window's half side),
plus the half diagonal again: 2.35 + 1.5 + 0.35 = 4.2 m < 4.5 m. A finer window would
cut off stock poses, a coarser one blur the corridors (1.2 m = 5 px here). The mask
cell is an integer number of map cells (9 x 0.025 m), so each mask cell is exactly a
9 x 9 block of the map: a mask cell is 1 when any map cell of its block is (a 0.1 m
wall never vanishes), and a box's mask is its fine footprint pooled the same way.

The window's corners lie on map-cell corners, so the robot sits within half a map cell
(12.5 mm) of the window's exact centre. :func:`removal_masks` is what both the dataset
and the estimator call, so training and prediction see identical inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from namo_cli.errors import ParamsError
from namo_cli.geometry.grid import GridSpec, crop_window, rasterize_rectangle

#: Channel order of the masks.
CHANNELS: tuple[str, ...] = ("static", "box", "stock")


@dataclass(frozen=True)
class MaskWindow:
    """Where the masks of one situation lie.

    Attributes:
        px: Side of the masks [px].
        factor: Map cells per mask cell along each side.
        fine: The window at the map's resolution, ``(px*factor, px*factor)``.
        coarse: The window at the mask resolution, ``(px, px)``; same origin.
        centre_rc: Map cell on which the fine window is centred (``crop_window``'s).
    """

    px: int
    factor: int
    fine: GridSpec
    coarse: GridSpec
    centre_rc: tuple[int, int]


def block_factor(grid_resolution_m: float, mask_resolution_m: float) -> int:
    """Map cells per mask cell.

    Raises:
        ParamsError: The mask resolution is not a whole multiple of the map's.
    """
    factor = round(mask_resolution_m / grid_resolution_m)
    if factor < 1 or abs(factor * grid_resolution_m - mask_resolution_m) > 1e-9:
        raise ParamsError(
            f"cost.mask_resolution_m ({mask_resolution_m}) must be a whole multiple of "
            f"grid.resolution_m ({grid_resolution_m})"
        )
    return factor


def mask_window(
    spec: GridSpec, robot_xy_m: tuple[float, float], px: int, mask_resolution_m: float
) -> MaskWindow:
    """The mask window centred on the robot.

    Args:
        spec: The global map's grid.
        robot_xy_m: Robot position [m].
        px: Side of the masks [px] (even).
        mask_resolution_m: Mask cell side [m/px].
    """
    f = block_factor(spec.resolution_m, mask_resolution_m)
    side = px * f
    res = spec.resolution_m
    # The map-cell corner nearest the robot becomes the window's centre.
    centre = (
        round((robot_xy_m[1] - spec.origin_y_m) / res),
        round((robot_xy_m[0] - spec.origin_x_m) / res),
    )
    top, left = centre[0] - side // 2, centre[1] - side // 2
    ox, oy = spec.origin_x_m + left * res, spec.origin_y_m + top * res
    return MaskWindow(
        px=px,
        factor=f,
        fine=GridSpec((side, side), res, ox, oy),
        coarse=GridSpec((px, px), f * res, ox, oy),
        centre_rc=centre,
    )


def _pool(fine: np.ndarray, factor: int) -> np.ndarray:
    """``(h/factor, w/factor) bool``: True where any cell of the ``factor x factor`` block is.

    Two reductions along one axis each: ~5x faster than one over two axes.
    """
    h, w = fine.shape
    rows = fine.reshape(h // factor, factor, w).any(axis=1)
    return rows.reshape(h // factor, w // factor, factor).any(axis=2)


def footprint_mask(
    window: MaskWindow,
    xy_m: tuple[float, float],
    size_m: tuple[float, float],
    yaw_rad: float,
) -> np.ndarray:
    """``(px, px) bool`` mask of a box footprint in the window (pooled from map cells).

    Only the mask cells under the footprint's bounding box are rasterised.
    """
    out = np.zeros((window.px, window.px), dtype=bool)
    coarse = window.coarse
    reach = math.hypot(*size_m) / 2.0
    r0, c0 = coarse.world_to_cell(xy_m[0] - reach, xy_m[1] - reach)
    r1, c1 = coarse.world_to_cell(xy_m[0] + reach, xy_m[1] + reach)
    r0, c0 = max(r0, 0), max(c0, 0)
    r1, c1 = min(r1, window.px - 1), min(c1, window.px - 1)
    if r0 > r1 or c0 > c1:
        return out
    f, res = window.factor, window.fine.resolution_m
    sub = GridSpec(
        ((r1 - r0 + 1) * f, (c1 - c0 + 1) * f),
        res,
        coarse.origin_x_m + c0 * coarse.resolution_m,
        coarse.origin_y_m + r0 * coarse.resolution_m,
    )
    out[r0 : r1 + 1, c0 : c1 + 1] = _pool(rasterize_rectangle(sub, xy_m, size_m, yaw_rad), f)
    return out


def footprint_fits(
    window: MaskWindow, xy_m: tuple[float, float], size_m: tuple[float, float], yaw_rad: float
) -> bool:
    """Whether a box footprint lies entirely inside the window."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    hx, hy = size_m[0] / 2.0, size_m[1] / 2.0
    ext_x = abs(c) * hx + abs(s) * hy
    ext_y = abs(s) * hx + abs(c) * hy
    spec = window.fine
    x0, y0 = spec.origin_x_m, spec.origin_y_m
    x1 = x0 + spec.shape[1] * spec.resolution_m
    y1 = y0 + spec.shape[0] * spec.resolution_m
    return bool(
        xy_m[0] - ext_x >= x0
        and xy_m[0] + ext_x <= x1
        and xy_m[1] - ext_y >= y0
        and xy_m[1] + ext_y <= y1
    )


def removal_masks(
    static: np.ndarray,
    spec: GridSpec,
    robot_xy_m: tuple[float, float],
    box_pose: tuple[float, float, float],
    box_size_m: tuple[float, float],
    stock_xy_m: tuple[float, float],
    px: int = 40,
    mask_resolution_m: float = 0.225,
) -> np.ndarray:
    """The three masks of a removal: ``(3, px, px) bool`` in :data:`CHANNELS` order.

    Args:
        static: ``(H, W) bool`` the global static map (True = obstacle).
        spec: Its grid.
        robot_xy_m: Robot position at detection [m] (the window's centre).
        box_pose: Box ``(x [m], y [m], yaw [rad])`` at detection.
        box_size_m: Box sides [m].
        stock_xy_m: Box centre at the stock pose [m] (yaw unchanged).
        px: Mask side [px] (``cost.mask_px``).
        mask_resolution_m: Mask cell side [m/px] (``cost.mask_resolution_m``).

    Returns:
        The masks; a footprint reaching past the window is cut at its edge (see
        :func:`masks_fit`).
    """
    window = mask_window(spec, robot_xy_m, px, mask_resolution_m)
    out = np.empty((3, px, px), dtype=bool)
    out[0] = _pool(crop_window(static, window.centre_rc, window.fine.shape[0], True), window.factor)
    out[1] = footprint_mask(window, box_pose[:2], box_size_m, box_pose[2])
    out[2] = footprint_mask(window, stock_xy_m, box_size_m, box_pose[2])
    return out


def masks_fit(
    spec: GridSpec,
    robot_xy_m: tuple[float, float],
    box_pose: tuple[float, float, float],
    box_size_m: tuple[float, float],
    stock_xy_m: tuple[float, float],
    px: int = 40,
    mask_resolution_m: float = 0.225,
) -> bool:
    """Whether both footprints (at detection and at the stock pose) lie in the window."""
    window = mask_window(spec, robot_xy_m, px, mask_resolution_m)
    return footprint_fits(window, box_pose[:2], box_size_m, box_pose[2]) and footprint_fits(
        window, stock_xy_m, box_size_m, box_pose[2]
    )


def pack_masks(masks: np.ndarray) -> bytes:
    """Bit-pack ``(3, px, px) bool`` masks (C order) for a parquet cell."""
    return np.packbits(np.asarray(masks, dtype=bool).ravel()).tobytes()


def unpack_masks(data: bytes, px: int) -> np.ndarray:
    """Inverse of :func:`pack_masks`: ``(3, px, px) bool``."""
    n = 3 * px * px
    bits = np.unpackbits(np.frombuffer(data, dtype=np.uint8), count=n)
    return bits.reshape(3, px, px).astype(bool)

"""The path map ``M_path``: the robot's path swept by its disc.

A stock pose must leave the remaining path clear, so the path is dilated by the robot
radius. The path is drawn as a polyline (segments between consecutive cells), so sparse
or smoothed paths are swept as well as dense A* paths, and the dilation thresholds an
exact Euclidean distance transform, the same test as :func:`inflate.inflate`. Only a
window around the path's bounding box is transformed, so a short path on a large map
costs little.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.ndimage import distance_transform_edt
from skimage.draw import line

from namo_cli.geometry.grid import GridSpec


def dilated_path(spec: GridSpec, path_cells: np.ndarray, radius_m: float) -> np.ndarray:
    """Cells whose centre lies within ``radius_m`` of the path polyline.

    Args:
        spec: The grid (only its shape and resolution are used).
        path_cells: ``(N, 2) int`` ``(row, col)`` in ``spec``'s indices; cells off the
            grid are allowed (a global path seen through a local window).
        radius_m: Dilation radius [m] (the robot radius).

    Returns:
        ``(H, W) bool``, True within ``radius_m`` [m] of the polyline (distance measured
        between cell centres and the rasterised polyline's cell centres).
    """
    h, w = spec.shape
    out = np.zeros((h, w), dtype=bool)
    cells = np.asarray(path_cells, dtype=np.int64).reshape(-1, 2)
    if len(cells) == 0 or radius_m < 0:
        return out
    margin = int(math.ceil(radius_m / spec.resolution_m)) + 1
    # The window: the path's box grown by the radius, clipped to the grid grown by it,
    # so that path cells just off the grid still dilate into it.
    r_lo = max(int(cells[:, 0].min()) - margin, -margin)
    r_hi = min(int(cells[:, 0].max()) + margin, h - 1 + margin)
    c_lo = max(int(cells[:, 1].min()) - margin, -margin)
    c_hi = min(int(cells[:, 1].max()) + margin, w - 1 + margin)
    if r_lo > r_hi or c_lo > c_hi:
        return out
    win_h, win_w = r_hi - r_lo + 1, c_hi - c_lo + 1
    on_path = np.zeros((win_h, win_w), dtype=bool)
    segments = [(cells[0], cells[0])] if len(cells) == 1 else itertools.pairwise(cells)
    for a, b in segments:
        rr, cc = line(int(a[0]), int(a[1]), int(b[0]), int(b[1]))
        rr, cc = rr - r_lo, cc - c_lo
        keep = (rr >= 0) & (rr < win_h) & (cc >= 0) & (cc < win_w)
        on_path[rr[keep], cc[keep]] = True
    if not on_path.any():
        return out
    near = distance_transform_edt(~on_path) * spec.resolution_m <= radius_m
    g_r0, g_r1 = max(r_lo, 0), min(r_hi, h - 1)
    g_c0, g_c1 = max(c_lo, 0), min(c_hi, w - 1)
    if g_r0 <= g_r1 and g_c0 <= g_c1:
        out[g_r0 : g_r1 + 1, g_c0 : g_c1 + 1] = near[
            g_r0 - r_lo : g_r1 - r_lo + 1, g_c0 - c_lo : g_c1 - c_lo + 1
        ]
    return out


def path_map(spec: GridSpec, path_cells: np.ndarray, radius_m: float) -> np.ndarray:
    """``M_path``: 0 (False) on the path dilated by the robot radius, 1 (True) elsewhere.

    Args:
        spec: The grid.
        path_cells: ``(N, 2) int`` ``(row, col)`` of the remaining path.
        radius_m: Robot radius [m].

    Returns:
        ``(H, W) bool``, ``~dilated_path(spec, path_cells, radius_m)``.
    """
    return ~dilated_path(spec, path_cells, radius_m)

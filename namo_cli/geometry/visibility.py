"""The visibility map ``M_visi``: free space the robot's lidar sees.

Three pieces, so that the numpy-only RL environment and the pybullet world agree:

* :func:`grid_lidar_ranges` casts rays on an occupancy grid (numba, exact grid traversal:
  a ray stops at the boundary of the first occupied cell it enters).
* :func:`visibility_from_ranges` turns any ranges (these, or pybullet's ``rayTestBatch``)
  into the lidar's free-space polygon, filled on the grid. Filling the polygon of the ray
  endpoints, rather than marking the cells the rays cross, leaves no holes between sparse
  rays: 360 rays are 8.7 cm apart at 5 m, 3.5 cells at 0.025 m.
* :func:`visibility_map` is ``M_visi`` of DESIGN.md: every movable box blocks rays and
  casts a shadow, but the target box's own footprint counts as clear, since it is the
  thing being moved.

Angles: ray ``k`` of ``n`` points at ``2 pi k / n`` [rad] in the world frame (0 = +x,
counter-clockwise). Off-map space counts as obstacle, as in :mod:`inflate`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from namo_cli.geometry.grid import GridSpec


def ray_angles(n_rays: int) -> np.ndarray:
    """``(n_rays,) float`` angles [rad] of the rays: ``2 pi k / n_rays``."""
    return 2.0 * np.pi * np.arange(n_rays) / n_rays


@numba.njit(cache=True)
def _cast_rays(occupied, u0, v0, angles, max_cells, out):
    """Grid traversal (Amanatides-Woo) in cell units; ``(u0, v0)`` = (col, row) position."""
    h, w = occupied.shape
    c0 = int(math.floor(u0))
    r0 = int(math.floor(v0))
    if r0 < 0 or r0 >= h or c0 < 0 or c0 >= w or occupied[r0, c0]:
        out[:] = 0.0
        return
    for k in range(angles.shape[0]):
        dx = math.cos(angles[k])
        dy = math.sin(angles[k])
        col = c0
        row = r0
        step_c = 1 if dx > 0.0 else -1
        step_r = 1 if dy > 0.0 else -1
        if abs(dx) < 1e-12:
            t_max_x = np.inf
            t_dx = np.inf
        else:
            t_dx = 1.0 / abs(dx)
            t_max_x = ((col + 1 - u0) if dx > 0.0 else (u0 - col)) * t_dx
        if abs(dy) < 1e-12:
            t_max_y = np.inf
            t_dy = np.inf
        else:
            t_dy = 1.0 / abs(dy)
            t_max_y = ((row + 1 - v0) if dy > 0.0 else (v0 - row)) * t_dy
        t = max_cells
        while True:
            if abs(t_max_x - t_max_y) < 1e-9:
                # Through a cell corner: blocked if either cell beside the corner is, so
                # that no ray slips between two diagonal obstacle cells.
                t_hit = t_max_x
                if t_hit >= max_cells:
                    break
                nc = col + step_c
                nr = row + step_r
                if nr < 0 or nr >= h or nc < 0 or nc >= w:
                    t = t_hit
                    break
                if occupied[row, nc] or occupied[nr, col] or occupied[nr, nc]:
                    t = t_hit
                    break
                col = nc
                row = nr
                t_max_x += t_dx
                t_max_y += t_dy
                continue
            if t_max_x < t_max_y:
                t_hit = t_max_x
                col += step_c
                t_max_x += t_dx
            else:
                t_hit = t_max_y
                row += step_r
                t_max_y += t_dy
            if t_hit >= max_cells:
                break
            if row < 0 or row >= h or col < 0 or col >= w or occupied[row, col]:
                t = t_hit
                break
        out[k] = t


def grid_lidar_ranges(
    occupied: np.ndarray,
    spec: GridSpec,
    x_m: float,
    y_m: float,
    n_rays: int = 360,
    range_m: float = 5.0,
) -> np.ndarray:
    """Lidar ranges by casting rays on an occupancy grid.

    Args:
        occupied: ``(H, W) bool``, True = blocks rays (static obstacles and boxes).
        spec: The grid's placement.
        x_m: Sensor x [m] (world).
        y_m: Sensor y [m] (world).
        n_rays: Number of rays over 360 degrees; ray ``k`` at ``2 pi k / n_rays``.
        range_m: Maximum range [m]; a ray that hits nothing returns it.

    Returns:
        ``(n_rays,) float`` ranges [m] to the boundary of the first occupied (or off-map)
        cell, at most ``range_m``; all 0 when the sensor is in an occupied or off-map cell.
    """
    res = spec.resolution_m
    out = np.empty(n_rays)
    _cast_rays(
        np.ascontiguousarray(occupied, dtype=np.bool_),
        (x_m - spec.origin_x_m) / res,
        (y_m - spec.origin_y_m) / res,
        ray_angles(n_rays),
        range_m / res,
        out,
    )
    return out * res


@numba.njit(cache=True)
def _fill_polygon(us, vs, h, w):
    """Even-odd scanline fill of cells whose centre ``(j + 0.5, i + 0.5)`` is inside."""
    out = np.zeros((h, w), dtype=np.bool_)
    n = us.shape[0]
    v_lo = vs.min()
    v_hi = vs.max()
    i0 = max(int(math.ceil(v_lo - 0.5)), 0)
    i1 = min(int(math.floor(v_hi - 0.5)), h - 1)
    xs = np.empty(n)
    for i in range(i0, i1 + 1):
        v = i + 0.5
        m = 0
        for a in range(n):
            b = a + 1 if a + 1 < n else 0
            va = vs[a]
            vb = vs[b]
            # Half-open rule: a vertex on the scanline is counted once.
            if (va <= v < vb) or (vb <= v < va):
                xs[m] = us[a] + (v - va) * (us[b] - us[a]) / (vb - va)
                m += 1
        crossings = np.sort(xs[:m])
        for p in range(0, m - 1, 2):
            j0 = max(int(math.ceil(crossings[p] - 0.5)), 0)
            j1 = min(int(math.floor(crossings[p + 1] - 0.5)), w - 1)
            for j in range(j0, j1 + 1):
                out[i, j] = True
    return out


def visibility_from_ranges(
    ranges: np.ndarray,
    angles_rad: np.ndarray,
    x_m: float,
    y_m: float,
    spec: GridSpec,
    occupied: np.ndarray | None = None,
) -> np.ndarray:
    """The lidar's free-space polygon on the grid.

    The polygon joins the ray endpoints in angle order (with the sensor as a vertex when
    the rays leave a gap of half a turn or more); a cell is seen when its centre lies
    inside it. Independent of :func:`grid_lidar_ranges`: pybullet ranges work the same.

    Args:
        ranges: ``(N,) float`` ranges [m]; a ray that hit nothing carries the maximum range.
        angles_rad: ``(N,) float`` ray angles [rad] in the world frame.
        x_m: Sensor x [m] (world).
        y_m: Sensor y [m] (world).
        spec: The grid to fill.
        occupied: Optional ``(H, W) bool`` cells removed from the result (obstacles are
            not free space even where the polygon's chords cut across them).

    Returns:
        ``(H, W) bool``, True = seen free space.
    """
    ranges = np.asarray(ranges, dtype=float).ravel()
    angles = np.mod(np.asarray(angles_rad, dtype=float).ravel(), 2.0 * np.pi)
    if ranges.shape != angles.shape:
        raise ValueError(f"ranges {ranges.shape} and angles {angles.shape} differ in length")
    h, w = spec.shape
    if ranges.size == 0:
        return np.zeros((h, w), dtype=bool)
    order = np.argsort(angles, kind="stable")
    angles, ranges = angles[order], ranges[order]
    res = spec.resolution_m
    u_s = (x_m - spec.origin_x_m) / res
    v_s = (y_m - spec.origin_y_m) / res
    us = u_s + ranges / res * np.cos(angles)
    vs = v_s + ranges / res * np.sin(angles)
    gaps = np.diff(np.append(angles, angles[0] + 2.0 * np.pi))
    widest = int(np.argmax(gaps))
    if gaps[widest] >= np.pi:
        # A partial scan: the endpoints alone would cut the sensor off its own view.
        us = np.insert(us, widest + 1, u_s)
        vs = np.insert(vs, widest + 1, v_s)
    seen = _fill_polygon(np.ascontiguousarray(us), np.ascontiguousarray(vs), h, w)
    if occupied is not None:
        seen &= ~np.asarray(occupied, dtype=bool)
    return seen


def visibility_map(
    static: np.ndarray,
    boxes: np.ndarray,
    target_box: np.ndarray | None,
    spec: GridSpec,
    x_m: float,
    y_m: float,
    n_rays: int = 360,
    range_m: float = 5.0,
) -> np.ndarray:
    """``M_visi``: lidar-visible free space, the target box's footprint counted as clear.

    Args:
        static: ``(H, W) bool`` static obstacles.
        boxes: ``(H, W) bool`` footprints of the movable boxes (may include the target).
        target_box: ``(H, W) bool`` footprint of the box being moved, or ``None``. It
            blocks rays and shadows what is behind it like any box, but its own cells
            are marked visible (not where they overlap a static obstacle).
        spec: The grid's placement.
        x_m: Sensor x [m] (world).
        y_m: Sensor y [m] (world).
        n_rays: Rays over 360 degrees.
        range_m: Lidar range [m].

    Returns:
        ``(H, W) bool``: True = seen free space (or the target's footprint); False =
        obstacle, another box, shadow, or beyond range.
    """
    static = np.asarray(static, dtype=bool)
    blocking = static | np.asarray(boxes, dtype=bool)
    if target_box is not None:
        target_box = np.asarray(target_box, dtype=bool)
        blocking = blocking | target_box
    ranges = grid_lidar_ranges(blocking, spec, x_m, y_m, n_rays, range_m)
    seen = visibility_from_ranges(ranges, ray_angles(n_rays), x_m, y_m, spec, blocking)
    if target_box is not None:
        seen |= target_box & ~static
    return seen

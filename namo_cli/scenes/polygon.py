"""Simple polygons in the plane: checks, frames, the tightest rectangle, rasterisation.

Polygon movables (a chair, an L-shaped table) and imported walls are simple polygons:
``(N, 2)`` vertices [m], no repeated vertex, no two edges crossing. This module is plain
numpy so that loading a scene needs no geometry library.

Rasterisation follows the grid convention (``geometry/grid.py``): a cell is inside when
its centre is, by the even-odd rule, so several rings (a wall with holes) rasterise at once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from namo_cli.geometry.grid import GridSpec

Ring = np.ndarray
"""``(N, 2) float`` vertices of one closed ring [m] (the closing edge is implicit)."""


def as_ring(vertices: Sequence[Sequence[float]] | np.ndarray) -> Ring:
    """``vertices`` as a ``(N, 2) float`` array, a repeated closing vertex dropped."""
    ring = np.asarray(vertices, dtype=float).reshape(-1, 2)
    if len(ring) > 1 and np.array_equal(ring[0], ring[-1]):
        ring = ring[:-1]
    return ring


def signed_area(ring: Ring) -> float:
    """Shoelace area [m^2]: positive when the vertices run counter-clockwise."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_centroid(ring: Ring) -> tuple[float, float]:
    """Area centroid ``(x, y)`` [m] of a simple polygon."""
    x, y = ring[:, 0], ring[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2.0
    return float(((x + xn) * cross).sum() / (6 * area)), float(
        ((y + yn) * cross).sum() / (6 * area)
    )


def _segments_cross(p: np.ndarray, q: np.ndarray, r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Whether segments ``p-q`` and ``r-s`` (arrays of points) touch or cross."""

    def orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
        return np.sign(
            (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
            - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])
        )

    def on_segment(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
        return (
            (np.minimum(a[..., 0], b[..., 0]) <= c[..., 0])
            & (c[..., 0] <= np.maximum(a[..., 0], b[..., 0]))
            & (np.minimum(a[..., 1], b[..., 1]) <= c[..., 1])
            & (c[..., 1] <= np.maximum(a[..., 1], b[..., 1]))
        )

    o1, o2 = orient(p, q, r), orient(p, q, s)
    o3, o4 = orient(r, s, p), orient(r, s, q)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)
    touch = (
        ((o1 == 0) & on_segment(p, q, r))
        | ((o2 == 0) & on_segment(p, q, s))
        | ((o3 == 0) & on_segment(r, s, p))
        | ((o4 == 0) & on_segment(r, s, q))
    )
    return proper | touch


def polygon_fault(ring: Ring) -> str | None:
    """Why ``ring`` is not a simple polygon, or None when it is.

    Faults: fewer than 3 vertices, a vertex repeated, zero area, two edges that cross or
    touch away from their shared vertex.
    """
    n = len(ring)
    if n < 3:
        return f"a polygon needs at least 3 vertices, got {n}"
    if not np.isfinite(ring).all():
        return "vertices must be finite"
    if len({(float(x), float(y)) for x, y in ring}) != n:
        return "a vertex is repeated"
    a, b = ring, np.roll(ring, -1, axis=0)
    i, j = np.triu_indices(n, k=2)
    # Edges i and j are neighbours when j == i + 1 (excluded by k=2) or (0, n - 1).
    keep = ~((i == 0) & (j == n - 1))
    i, j = i[keep], j[keep]
    if len(i) and _segments_cross(a[i], b[i], a[j], b[j]).any():
        return "two edges cross"
    if abs(signed_area(ring)) < 1e-12:
        return "the polygon has zero area"
    return None


def counter_clockwise(ring: Ring) -> Ring:
    """The ring, reversed when needed so that it runs counter-clockwise."""
    return ring if signed_area(ring) > 0 else ring[::-1].copy()


def convex_hull(points: np.ndarray) -> Ring:
    """Counter-clockwise convex hull of ``(N, 2)`` points (Andrew's monotone chain)."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, dtype=float)})
    if len(pts) <= 2:
        return np.asarray(pts, dtype=float).reshape(-1, 2)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.asarray(lower[:-1] + upper[:-1], dtype=float)


def is_convex(ring: Ring, tol: float = 1e-12) -> bool:
    """Whether a simple polygon is convex (collinear vertices allowed)."""
    d = np.roll(ring, -1, axis=0) - ring
    turn = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
    return bool((turn >= -tol).all() or (turn <= tol).all())


def to_frame(ring: Ring, x_m: float, y_m: float, yaw_rad: float) -> Ring:
    """World vertices into the frame at pose ``(x_m, y_m, yaw_rad)``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    d = ring - np.array([x_m, y_m])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def from_frame(local: Ring, x_m: float, y_m: float, yaw_rad: float) -> Ring:
    """Vertices in the frame at pose ``(x_m, y_m, yaw_rad)`` into the world."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    x = c * local[:, 0] - s * local[:, 1] + x_m
    y = s * local[:, 0] + c * local[:, 1] + y_m
    return np.stack([x, y], axis=1)


def min_area_rectangle(ring: Ring) -> tuple[float, float, float, float, float]:
    """The smallest rectangle holding ``ring``: ``(cx, cy, size_x, size_y, yaw)`` [m, rad].

    One side lies along a convex-hull edge (rotating calipers). The yaw is brought into
    ``(-pi/4, pi/4]`` and, between near-equal areas, the smallest ``|yaw|`` wins, so an
    axis-aligned shape gets yaw 0 and ``size_x`` along x.
    """
    hull = convex_hull(ring)
    edges = np.roll(hull, -1, axis=0) - hull
    angles = np.mod(np.arctan2(edges[:, 1], edges[:, 0]), math.pi / 2)
    angles = np.where(angles > math.pi / 4, angles - math.pi / 2, angles)
    best_area, yaw = math.inf, 0.0
    for angle in np.unique(np.round(angles, 12)):
        local = to_frame(hull, 0.0, 0.0, float(angle))
        area = float(np.prod(local.max(axis=0) - local.min(axis=0)))
        if area < best_area * (1 - 1e-9) or (
            area <= best_area * (1 + 1e-9) and abs(angle) < abs(yaw)
        ):
            best_area, yaw = area, float(angle)
    local = to_frame(hull, 0.0, 0.0, yaw)
    lo, hi = local.min(axis=0), local.max(axis=0)
    centre = from_frame(((lo + hi) / 2.0).reshape(1, 2), 0.0, 0.0, yaw)[0]
    size = hi - lo
    return float(centre[0]), float(centre[1]), float(size[0]), float(size[1]), yaw


def as_rectangle(ring: Ring, tol: float = 1e-3) -> tuple[float, float, float, float, float] | None:
    """``(cx, cy, size_x, size_y, yaw)`` when ``ring`` is a (rotated) rectangle, else None.

    A rectangle: four corners once collinear vertices are dropped, each a right angle
    within ``tol`` (cosine of the corner: 1e-3 is 0.06 degrees, what hand-drawn plans
    hold), all sides longer than zero.
    """
    ring = drop_collinear(ring, tol)
    if len(ring) != 4:
        return None
    d = np.roll(ring, -1, axis=0) - ring
    lengths = np.hypot(d[:, 0], d[:, 1])
    if (lengths <= 0).any():
        return None
    unit = d / lengths[:, None]
    cosines = np.abs((unit * np.roll(unit, -1, axis=0)).sum(axis=1))
    if (cosines > tol).any():
        return None
    return min_area_rectangle(ring)


def drop_collinear(ring: Ring, tol: float = 1e-9) -> Ring:
    """The ring without vertices where it runs straight on (sine of the turn below ``tol``)
    or that repeat their predecessor; at least 3 vertices are kept."""
    keep = np.asarray(ring, dtype=float).reshape(-1, 2)
    while len(keep) > 3:
        a = keep - np.roll(keep, 1, axis=0)
        b = np.roll(keep, -1, axis=0) - keep
        la, lb = np.hypot(a[:, 0], a[:, 1]), np.hypot(b[:, 0], b[:, 1])
        cross = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        straight = (cross <= tol * la * lb) & ((a * b).sum(axis=1) > 0)
        drop = (la == 0) | straight
        if not drop.any():
            break
        if (~drop).sum() < 3:
            drop[np.nonzero(drop)[0][len(keep) - 3 :]] = False
        keep = keep[~drop]
    return keep


def fill_rings(xs: np.ndarray, ys: np.ndarray, rings: Sequence[Ring]) -> np.ndarray:
    """``(len(ys), len(xs)) bool``: which points of the grid ``xs x ys`` lie inside
    ``rings`` (even-odd rule); ``xs`` and ``ys`` ascending [m].

    A scanline fill: per row, the crossings of the line ``y`` with every edge, sorted;
    the points between crossings ``2k`` and ``2k + 1`` are inside. Cost: rows x edges.
    """
    out = np.zeros((len(ys), len(xs)), dtype=bool)
    rings = [r for r in rings if len(r) >= 3]
    if not rings or not len(xs) or not len(ys):
        return out
    a = np.concatenate(rings)
    b = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
    lo = min(a[:, 1].min(), b[:, 1].min())
    hi = max(a[:, 1].max(), b[:, 1].max())
    dy = b[:, 1] - a[:, 1]
    for row in range(int(np.searchsorted(ys, lo)), int(np.searchsorted(ys, hi, "right"))):
        y = ys[row]
        hit = (a[:, 1] > y) != (b[:, 1] > y)
        if not hit.any():
            continue
        t = (y - a[hit, 1]) / dy[hit]
        crossings = np.sort(a[hit, 0] + t * (b[hit, 0] - a[hit, 0]))
        # Runs [start, end) as +1 / -1 steps: their running sum is 1 inside, 0 outside.
        steps = np.zeros(len(xs) + 1, dtype=np.int32)
        np.add.at(steps, np.searchsorted(xs, crossings[0::2], side="left"), 1)
        np.add.at(steps, np.searchsorted(xs, crossings[1::2], side="left"), -1)
        out[row] = np.cumsum(steps[:-1]) > 0
    return out


def rasterize_rings(spec: GridSpec, rings: Sequence[Ring]) -> np.ndarray:
    """``(H, W) bool``: cells of ``spec`` whose centre lies inside ``rings`` (even-odd)."""
    res = spec.resolution_m
    xs = spec.origin_x_m + (np.arange(spec.shape[1]) + 0.5) * res
    ys = spec.origin_y_m + (np.arange(spec.shape[0]) + 0.5) * res
    return fill_rings(xs, ys, rings)


def triangulate(ring: Ring) -> np.ndarray:
    """Ear-clipping triangulation of a simple polygon: ``(N - 2, 3)`` vertex indices.

    Each triangle runs counter-clockwise; together they cover the polygon exactly.
    """
    ring = np.asarray(ring, dtype=float)
    order = list(range(len(ring)))
    if signed_area(ring) < 0:
        order.reverse()
    triangles: list[tuple[int, int, int]] = []

    def cross(o: np.ndarray, p: np.ndarray, q: np.ndarray) -> float:
        return float((p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0]))

    guard = 0
    while len(order) > 3 and guard < 10 * len(ring) ** 2:
        guard += 1
        n = len(order)
        for k in range(n):
            i, j, m = order[(k - 1) % n], order[k], order[(k + 1) % n]
            a, b, c = ring[i], ring[j], ring[m]
            if cross(a, b, c) <= 0:  # reflex or flat corner: not an ear
                continue
            inside = False
            for other in order:
                if other in (i, j, m):
                    continue
                p = ring[other]
                if cross(a, b, p) >= 0 and cross(b, c, p) >= 0 and cross(c, a, p) >= 0:
                    inside = True
                    break
            if inside:
                continue
            triangles.append((i, j, m))
            del order[k]
            break
        else:
            # Only flat corners left (collinear vertices): drop one and go on.
            del order[0]
    if len(order) == 3 and cross(ring[order[0]], ring[order[1]], ring[order[2]]) > 0:
        triangles.append((order[0], order[1], order[2]))
    return np.asarray(triangles, dtype=np.int64).reshape(-1, 3)

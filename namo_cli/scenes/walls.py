"""Polygon walls as a scene's static part: exact rectangles, else an occupancy image.

A scene's static world is axis-aligned rectangles plus, optionally, an occupancy image
(:class:`~namo_cli.scenes.occupancy.OccupancyImage`). Imported floor plans draw walls
as polygons; each becomes:

* rectangles, when all its edges are axis-aligned (rectilinear): the polygon is cut
  along every vertex's x and y into a grid of slabs, the slabs inside it (even-odd
  rule, so holes stay open) are merged greedily into maximal rectangles, which tile
  the polygon (to the rounding of its coordinates, 1 mm);
* cells of an occupancy image otherwise (curves, diagonal walls), or when the
  rectangles would be more than :attr:`WallConfig.max_rectangles` (each is a pybullet
  body): the cells whose centre lies inside, plus every cell an edge passes through
  (every cell a rectangle touches), so that a wall thinner than a cell keeps no gap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from namo_cli.geometry.grid import GridSpec
from namo_cli.scenes import polygon as poly
from namo_cli.scenes.scene import Rect


@dataclass(frozen=True)
class WallConfig:
    """How polygon walls become static scene parts.

    Attributes:
        max_rectangles: At most this many rectangles for all the rectilinear walls
            together; beyond it they go to the image too.
        axis_tolerance_m: An edge is axis-aligned when its ends differ by less than this
            in x or in y [m] (1 mm: hand-drawn plans close their outlines a hair off).
        digits: Rectangle coordinates are rounded to this many decimals [m] (1 mm: the
            near-equal coordinates of a hand-drawn plan become one).
    """

    max_rectangles: int = 400
    axis_tolerance_m: float = 1e-3
    digits: int = 3


def is_rectilinear(rings: list[np.ndarray], tol_m: float) -> bool:
    """Whether every edge of every ring is horizontal or vertical within ``tol_m``
    (collinear vertices already dropped)."""
    for ring in rings:
        d = np.roll(ring, -1, axis=0) - ring
        if not ((np.abs(d[:, 0]) <= tol_m) | (np.abs(d[:, 1]) <= tol_m)).all():
            return False
    return True


def rectangles_of(rings: list[np.ndarray], digits: int = 3) -> list[Rect]:
    """Rectangles that tile a rectilinear polygon (rings by the even-odd rule) [m].

    The slab grid takes every vertex coordinate rounded to ``digits`` decimals; each
    row's runs of inside slabs are merged with the identical runs of the rows above.
    """
    pts = np.concatenate(rings)
    xs = np.unique(np.round(pts[:, 0], digits))
    ys = np.unique(np.round(pts[:, 1], digits))
    if len(xs) < 2 or len(ys) < 2:
        return []
    inside = poly.fill_rings((xs[:-1] + xs[1:]) / 2.0, (ys[:-1] + ys[1:]) / 2.0, rings)
    out: list[Rect] = []
    started: dict[tuple[int, int], int] = {}
    rows = inside.shape[0]
    for r in range(rows + 1):
        runs: set[tuple[int, int]] = set()
        if r < rows:
            edges = np.diff(np.concatenate([[0], inside[r].astype(np.int8), [0]]))
            starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
            runs = {(int(a), int(b)) for a, b in zip(starts, ends, strict=True)}
        for run in [k for k in started if k not in runs]:
            r0 = started.pop(run)
            out.append(Rect(float(xs[run[0]]), float(ys[r0]), float(xs[run[1]]), float(ys[r])))
        for run in runs:
            started.setdefault(run, r)
    out.sort(key=lambda q: (q.y_min, q.x_min))
    return out


def rect_cells(spec: GridSpec, rect: Rect) -> np.ndarray:
    """``(H, W) bool``: every cell the rectangle touches (a wall thinner than a cell
    keeps its cells)."""
    out = np.zeros(spec.shape, dtype=bool)
    res = spec.resolution_m
    c0 = max(int(math.floor((rect.x_min - spec.origin_x_m) / res)), 0)
    c1 = min(int(math.ceil((rect.x_max - spec.origin_x_m) / res)), spec.shape[1])
    r0 = max(int(math.floor((rect.y_min - spec.origin_y_m) / res)), 0)
    r1 = min(int(math.ceil((rect.y_max - spec.origin_y_m) / res)), spec.shape[0])
    out[r0:r1, c0:c1] = True
    return out


def edge_cells(spec: GridSpec, rings: list[np.ndarray]) -> np.ndarray:
    """``(H, W) bool``: every cell an edge of ``rings`` passes through (sampled at a
    quarter cell)."""
    out = np.zeros(spec.shape, dtype=bool)
    res = spec.resolution_m
    for ring in rings:
        a, b = ring, np.roll(ring, -1, axis=0)
        for (x0, y0), (x1, y1) in zip(a, b, strict=True):
            n = max(int(math.ceil(math.hypot(x1 - x0, y1 - y0) / (res / 4.0))), 1)
            t = np.linspace(0.0, 1.0, n + 1)
            cols = np.floor((x0 + t * (x1 - x0) - spec.origin_x_m) / res).astype(np.int64)
            rows = np.floor((y0 + t * (y1 - y0) - spec.origin_y_m) / res).astype(np.int64)
            ok = (rows >= 0) & (rows < spec.shape[0]) & (cols >= 0) & (cols < spec.shape[1])
            out[rows[ok], cols[ok]] = True
    return out


def walls_to_static(
    walls: list[list[np.ndarray]], spec: GridSpec, config: WallConfig
) -> tuple[list[Rect], np.ndarray | None]:
    """Static rectangles and, if any wall needs one, an occupancy image on ``spec``.

    Args:
        walls: Each wall's rings [m] (scene frame).
        spec: The image grid (usually the scene's bounds at the working resolution).
        config: Tolerances and the rectangle budget.

    Returns:
        ``(rectangles, occupied)``; ``occupied`` is ``(H, W) bool`` or None when every
        wall became rectangles.
    """
    rects: list[Rect] = []
    to_image: list[list[np.ndarray]] = []
    for rings in walls:
        # Flattened straight "curves" (Inkscape draws lines as degenerate Beziers) leave
        # runs of collinear points: one edge each is enough.
        rings = [poly.drop_collinear(r) for r in rings if len(r) >= 3]
        if not rings:
            continue
        if is_rectilinear(rings, config.axis_tolerance_m):
            rects += rectangles_of(rings, config.digits)
        else:
            to_image.append(rings)
    image_rects: list[Rect] = []
    if len(rects) > config.max_rectangles:
        image_rects, rects = rects, []
    if not to_image and not image_rects:
        return rects, None
    occupied = np.zeros(spec.shape, dtype=bool)
    for rect in image_rects:
        occupied |= rect_cells(spec, rect)
    for rings in to_image:
        occupied |= poly.rasterize_rings(spec, rings) | edge_cells(spec, rings)
    return rects, occupied

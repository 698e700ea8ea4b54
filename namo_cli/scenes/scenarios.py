"""Drawing situations on a scene: start and goal, and a box on the path between them.

Every consumer draws from here with its own generator: an episode's start and goal
(:func:`draw_start_goal` with :func:`episode_rng`, a function of scene and seed only, so
every strategy meets the same draws), the removal-time samples and the stock-region
situations (:func:`box_index_on_path`: a box centred on a path cell at a uniform arc
length).
"""

from __future__ import annotations

import zlib

import numpy as np

from namo_cli.errors import SceneError
from namo_cli.geometry.inflate import inflate
from namo_cli.scenes.raster import SceneGrid
from namo_cli.scenes.scene import Scene


def episode_rng(scene_name: str, seed: int) -> np.random.Generator:
    """The generator of an episode's start/goal draw: a stable function of scene and seed."""
    return np.random.default_rng([seed, zlib.crc32(scene_name.encode())])


def draw_start_goal(
    scene: Scene, grid: SceneGrid, clearance_m: float, rng: np.random.Generator
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Uniform start and goal cells in the regions, ``clearance_m`` from walls and boxes.

    Raises:
        SceneError: A region has no such cell.
    """
    blocked = inflate(grid.static | grid.boxes_union, clearance_m, grid.spec.resolution_m)
    out = []
    for label, region in (("start", grid.start_region), ("goal", grid.goal_region)):
        rows, cols = np.nonzero(region & ~blocked)
        if rows.size == 0:
            raise SceneError(
                f"scene '{scene.name}': no {label} pose with {clearance_m} m clearance"
            )
        k = int(rng.integers(rows.size))
        out.append(grid.spec.cell_to_world(int(rows[k]), int(cols[k])))
    return out[0], out[1]


def arc_lengths(cells: np.ndarray, resolution_m: float) -> np.ndarray:
    """``(N,)`` cumulative length [m] along an ``(N, 2)`` cell path."""
    steps = np.hypot(*np.diff(cells, axis=0).T) * resolution_m
    return np.concatenate([[0.0], np.cumsum(steps)])


def box_index_on_path(
    cells: np.ndarray,
    resolution_m: float,
    from_start_m: float,
    from_end_m: float,
    rng: np.random.Generator,
) -> int | None:
    """The path cell a box is centred on: uniform in arc length, at least ``from_start_m``
    from the start and ``from_end_m`` from the end; ``None`` (no draw made) when the path
    is too short for that."""
    arc = arc_lengths(cells, resolution_m)
    lo, hi = from_start_m, arc[-1] - from_end_m
    if hi <= lo:
        return None
    return int(np.searchsorted(arc, rng.uniform(lo, hi)))

"""Start and goal for a map that has none: the two places of its free space farthest apart.

A ROS map_server map alone is a static world without a task. To make it a scene, the
robot starts and ends where the way between them is longest: in the largest connected
part of the space where the robot's disc fits (the static map inflated by its radius,
kept one radius off the scene's bounds), a double sweep of geodesic distances (from a
cell to the farthest cell ``A``, then from ``A`` to the farthest cell ``B``) finds two
cells ``A`` and ``B`` at (nearly) the largest path distance apart.
"""

from __future__ import annotations

import numpy as np

from namo_cli.errors import SceneError
from namo_cli.geometry.grid import GridSpec
from namo_cli.geometry.inflate import inflate


def _farthest(component: np.ndarray, seed: tuple[int, int]) -> tuple[tuple[int, int], float]:
    """The cell of ``component`` farthest from ``seed`` along 8-connected paths, and its
    distance [cells]."""
    from skimage.graph import MCP_Geometric

    costs = np.where(component, 1.0, np.inf)
    cumulative, _ = MCP_Geometric(costs).find_costs([seed])
    cumulative = np.where(component & np.isfinite(cumulative), cumulative, -1.0)
    flat = int(np.argmax(cumulative))
    r, c = np.unravel_index(flat, cumulative.shape)
    return (int(r), int(c)), float(cumulative[r, c])


def farthest_pair(
    static: np.ndarray, spec: GridSpec, robot_radius_m: float
) -> tuple[tuple[float, float], tuple[float, float], float]:
    """Two far-apart places where the robot fits, connected through free space.

    Args:
        static: ``(H, W) bool`` static obstacles.
        spec: The grid.
        robot_radius_m: Robot disc radius [m].

    Returns:
        ``(a_xy, b_xy, distance_m)``: world points [m] of the two cells and the geodesic
        distance between them [m].

    Raises:
        SceneError: No place where the robot fits.
    """
    from scipy.ndimage import label

    res = spec.resolution_m
    free = ~inflate(static, robot_radius_m, res)
    margin = int(np.ceil(robot_radius_m / res))
    free[:margin, :] = free[-margin:, :] = False
    free[:, :margin] = free[:, -margin:] = False
    labels, count = label(free, structure=np.ones((3, 3), dtype=bool))
    if count == 0:
        raise SceneError(f"the map has no place where the robot (radius {robot_radius_m} m) fits")
    sizes = np.bincount(labels.ravel())[1:]
    component = labels == int(np.argmax(sizes)) + 1
    cells = np.argwhere(component)
    centre = cells.mean(axis=0)
    nearest = cells[int(np.argmin(((cells - centre) ** 2).sum(axis=1)))]
    a, _ = _farthest(component, (int(nearest[0]), int(nearest[1])))
    b, dist = _farthest(component, a)
    return spec.cell_to_world(*a), spec.cell_to_world(*b), dist * res

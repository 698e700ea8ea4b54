"""Inflation of an occupancy grid by the robot radius, and the distance transform.

The configuration space of a disc robot on a grid: a cell is blocked for the robot's
centre when an obstacle lies within ``radius_m`` of it. Thresholding scipy's exact
Euclidean distance transform is faster than a binary dilation with a disc and gives
the same set.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import distance_transform_edt


def distance_to_obstacles_m(occupied: np.ndarray, resolution_m: float) -> np.ndarray:
    """Euclidean distance from each cell centre to the nearest obstacle cell centre.

    Off-map space counts as obstacle (the world is bounded by walls): the border of
    the grid is at most one cell from an obstacle.

    Args:
        occupied: ``(H, W) bool``, True = obstacle.
        resolution_m: Cell side [m/px].

    Returns:
        ``(H, W) float`` distances [m]; 0 on obstacle cells.
    """
    padded = np.pad(~occupied, 1, constant_values=False)
    return distance_transform_edt(padded)[1:-1, 1:-1] * resolution_m


def inflate(occupied: np.ndarray, radius_m: float, resolution_m: float) -> np.ndarray:
    """Cells within ``radius_m`` of an obstacle (or of the map edge).

    A cell is blocked when the distance between its centre and an obstacle cell's
    centre is at most ``radius_m``: a conservative disc test at cell resolution.

    Args:
        occupied: ``(H, W) bool``, True = obstacle.
        radius_m: Inflation radius [m] (the robot radius).
        resolution_m: Cell side [m/px].

    Returns:
        ``(H, W) bool``, True = the robot's centre may not be there.
    """
    return distance_to_obstacles_m(occupied, resolution_m) <= radius_m

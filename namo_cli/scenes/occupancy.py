"""A static map as an occupancy image: the data both the scene and its map reader share.

:mod:`namo_cli.scenes.rosmap` reads ROS ``map_server`` files into an
:class:`OccupancyImage`; :mod:`namo_cli.scenes.scene` holds one in a
:class:`~namo_cli.scenes.scene.Scene`. Both import this module, which imports neither
(imports point down: occupancy <- rosmap <- scene).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class OccupancyImage:
    """A static map read from a ROS map_server image, already thresholded.

    Attributes:
        occupied: ``(H, W) bool``, row 0 at the map's lowest y (flipped from the image).
        resolution_m: Cell side of the image [m/px].
        origin_x_m, origin_y_m: Position of the image's lower-left corner [m]: in the map's
            own frame as :func:`~namo_cli.scenes.rosmap.load_ros_map` reads it, in the
            scene frame once a scene holds it (the scene's ``origin_m`` subtracted).
        source: The YAML file it came from.
    """

    occupied: np.ndarray
    resolution_m: float
    origin_x_m: float
    origin_y_m: float
    source: str = ""

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)`` the image covers [m]."""
        h, w = self.occupied.shape
        return (
            self.origin_x_m,
            self.origin_y_m,
            self.origin_x_m + w * self.resolution_m,
            self.origin_y_m + h * self.resolution_m,
        )

    def shifted(self, dx_m: float, dy_m: float) -> OccupancyImage:
        """The same image with its origin moved by ``(dx_m, dy_m)`` [m]."""
        return OccupancyImage(
            occupied=self.occupied,
            resolution_m=self.resolution_m,
            origin_x_m=self.origin_x_m + dx_m,
            origin_y_m=self.origin_y_m + dy_m,
            source=self.source,
        )

    def __eq__(self, other: object) -> bool:
        # Value equality: the pixels compared as arrays, not by identity.
        if not isinstance(other, OccupancyImage):
            return NotImplemented
        return (
            self.source == other.source
            and self.resolution_m == other.resolution_m
            and self.origin_x_m == other.origin_x_m
            and self.origin_y_m == other.origin_y_m
            and self.occupied.shape == other.occupied.shape
            and bool(np.array_equal(self.occupied, other.occupied))
        )

    def __hash__(self) -> int:
        return hash(
            (self.source, self.resolution_m, self.origin_x_m, self.origin_y_m, self.occupied.shape)
        )

"""The robot's 2-D lidar, and detection of movable obstacles (DESIGN.md section 2).

One scan is one pybullet ``rayTestBatch``: ``sensing.lidar_rays`` horizontal rays from
the robot's centre at :data:`LIDAR_HEIGHT_M`, ray ``k`` at world angle
``2 pi k / n``, each up to ``sensing.lidar_range_m``. The robot's own cylinder is left
out by its collision-filter group, so a ray starting inside it still reports what lies
beyond (and a wall the robot touches is seen at the robot's radius).

A movable box is *detected* when a ray hits it within ``sensing.detection_range_m``
(paper IV-A.1: the lidar identifies and localises a movable obstacle by its id). Its
pose is then read exactly from the world; the realistic tier adds noise elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from namo_cli.params import SensingParams
from namo_cli.sim.robot import ROBOT_COLLISION_GROUP
from namo_cli.sim.world import World

LIDAR_HEIGHT_M = 0.2
"""Height of the scan plane [m]: above the robot's 2 mm lift, below boxes (0.4 m) and walls."""
_RAY_MASK = ~ROBOT_COLLISION_GROUP


@dataclass(frozen=True, eq=False)
class LidarScan:
    """One lidar scan in the world frame.

    Attributes:
        origin_xy: Where the rays start ``(x [m], y [m])``.
        angles_rad: ``(n,) float`` world angle of each ray [rad].
        ranges_m: ``(n,) float`` distance to the first hit from the origin [m];
            ``max_range_m`` where the ray hits nothing.
        hit_body: ``(n,) int`` body id of the first hit, -1 for none, :data:`PERSON_HIT`
            for a person.
        max_range_m: The lidar's range [m].
    """

    origin_xy: tuple[float, float]
    angles_rad: np.ndarray
    ranges_m: np.ndarray
    hit_body: np.ndarray
    max_range_m: float

    @property
    def hit(self) -> np.ndarray:
        """``(n,) bool``: the ray hit a pybullet body within range (a person is none)."""
        return self.hit_body >= 0

    @property
    def person(self) -> np.ndarray:
        """``(n,) bool``: the ray hit a person (what the robot's people tracker reports)."""
        return self.hit_body == PERSON_HIT

    def endpoints(self) -> np.ndarray:
        """``(n, 2)`` world points where each ray ends (hit point or maximum range) [m]."""
        x, y = self.origin_xy
        return np.stack(
            [
                x + self.ranges_m * np.cos(self.angles_rad),
                y + self.ranges_m * np.sin(self.angles_rad),
            ],
            axis=1,
        )


#: ``hit_body`` of a ray that met a person (not a pybullet body: never a box).
PERSON_HIT = -2


def ray_angles(n: int) -> np.ndarray:
    """``(n,) float``: world angles ``2 pi k / n`` of the rays [rad]."""
    return 2.0 * np.pi * np.arange(n) / n


def scan(
    world: World,
    robot_pose: tuple[float, float, float],
    sensing: SensingParams,
    *,
    height_m: float = LIDAR_HEIGHT_M,
) -> LidarScan:
    """Cast one scan from the robot's centre.

    Args:
        world: The world to sense.
        robot_pose: ``(x [m], y [m], yaw [rad])``; the rays are in world angles, so the
            yaw does not change the scan (it is taken for the caller's convenience).
        sensing: Ray count and range.
        height_m: Height of the scan plane [m].

    Returns:
        The scan (about 1-2 ms for 360 rays in a small scene).
    """
    n = sensing.lidar_rays
    reach = sensing.lidar_range_m
    x, y = robot_pose[0], robot_pose[1]
    angles = ray_angles(n)
    starts = np.empty((n, 3))
    starts[:, 0], starts[:, 1], starts[:, 2] = x, y, height_m
    ends = np.empty((n, 3))
    ends[:, 0] = x + reach * np.cos(angles)
    ends[:, 1] = y + reach * np.sin(angles)
    ends[:, 2] = height_m
    results = pb.rayTestBatch(
        starts.tolist(),
        ends.tolist(),
        numThreads=1,
        collisionFilterMask=_RAY_MASK,
        physicsClientId=world.client,
    )
    hit_body = np.fromiter((r[0] for r in results), dtype=np.int64, count=n)
    fraction = np.fromiter((r[2] for r in results), dtype=np.float64, count=n)
    ranges = np.where(hit_body >= 0, fraction * reach, reach)
    if world.companion is not None:
        _add_people(ranges, hit_body, x, y, angles, world.companion.sensed_discs())
    return LidarScan((x, y), angles, ranges, hit_body, reach)


def _add_people(
    ranges: np.ndarray,
    hit_body: np.ndarray,
    x: float,
    y: float,
    angles: np.ndarray,
    discs: np.ndarray,
) -> None:
    """Shorten the rays that meet a person's disc first (in place; body :data:`PERSON_HIT`).

    People are kinematic discs, not pybullet bodies (they must not push the robot or the
    boxes): the rays meet them analytically, at the scan plane.
    """
    if not len(discs):
        return
    ux, uy = np.cos(angles)[:, None], np.sin(angles)[:, None]  # (n, 1)
    dx, dy, r = discs[None, :, 0] - x, discs[None, :, 1] - y, discs[None, :, 2]
    along = dx * ux + dy * uy  # (n, P): the centre's projection on the ray
    miss2 = dx * dx + dy * dy - along * along
    inside = r * r - miss2
    t = along - np.sqrt(np.maximum(inside, 0.0))
    t = np.where((inside > 0.0) & (t > 0.0), t, np.inf).min(axis=1)
    nearer = t < ranges
    ranges[nearer] = t[nearer]
    hit_body[nearer] = PERSON_HIT


def detect_boxes(lidar: LidarScan, world: World, sensing: SensingParams) -> list[str]:
    """Names of the movable boxes some ray hits within ``sensing.detection_range_m``.

    Args:
        lidar: A scan from :func:`scan`.
        world: The world it was cast in (maps body ids to box names).
        sensing: The detection range.

    Returns:
        Box names, nearest first (by their closest hit).
    """
    near = lidar.hit & (lidar.ranges_m <= sensing.detection_range_m)
    closest: dict[str, float] = {}
    for body, r in zip(lidar.hit_body[near].tolist(), lidar.ranges_m[near].tolist(), strict=True):
        name = world.box_name(body)
        if name is not None and r < closest.get(name, np.inf):
            closest[name] = r
    return sorted(closest, key=closest.__getitem__)

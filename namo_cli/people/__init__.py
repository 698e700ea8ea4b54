"""Pedestrians: waypoints in a building, a social force crowd, and the robot's local planner.

Pure 2D kinematics on the static occupancy grid (no pybullet): see
:mod:`namo_cli.people.waypoints`, :mod:`namo_cli.people.crowd` and
:mod:`namo_cli.people.local_planner`.
"""

from namo_cli.people.crowd import Crowd, CrowdConfig, Trip, box_discs, surface_gaps
from namo_cli.people.local_planner import (
    LocalCommand,
    LocalPlannerConfig,
    local_velocity,
    pull_may_proceed,
    static_clearance,
)
from namo_cli.people.waypoints import WaypointConfig, Waypoints, find_waypoints

__all__ = [
    "Crowd",
    "CrowdConfig",
    "LocalCommand",
    "LocalPlannerConfig",
    "Trip",
    "WaypointConfig",
    "Waypoints",
    "box_discs",
    "find_waypoints",
    "local_velocity",
    "pull_may_proceed",
    "static_clearance",
    "surface_gaps",
]

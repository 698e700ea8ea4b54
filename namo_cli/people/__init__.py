"""Pedestrians: waypoints in a building, a social force crowd, and the robot's local planner.

Pure 2D kinematics on the static occupancy grid: :mod:`namo_cli.people.waypoints`,
:mod:`namo_cli.people.crowd`, :mod:`namo_cli.people.local_planner` and
:mod:`namo_cli.people.stock_delay` (what a stock pose costs the people who walk past it);
:mod:`namo_cli.people.pedestrians` puts a crowd into a pybullet world (both tiers).
"""

from namo_cli.people.crowd import Crowd, CrowdConfig, Trip, box_discs, surface_gaps
from namo_cli.people.local_planner import (
    LocalCommand,
    LocalPlannerConfig,
    local_velocity,
    static_clearance,
)
from namo_cli.people.stock_delay import (
    CONDITIONS,
    StockDelayConfig,
    episode_stock_delays,
    stock_pose_delay,
    summarise_stock_delay,
)
from namo_cli.people.waypoints import WaypointConfig, Waypoints, find_waypoints

__all__ = [
    "CONDITIONS",
    "Crowd",
    "CrowdConfig",
    "LocalCommand",
    "LocalPlannerConfig",
    "StockDelayConfig",
    "Trip",
    "WaypointConfig",
    "Waypoints",
    "box_discs",
    "episode_stock_delays",
    "find_waypoints",
    "local_velocity",
    "static_clearance",
    "stock_pose_delay",
    "summarise_stock_delay",
    "surface_gaps",
]

"""People walking in a robot's world: the crowd as the world's companion, and the robot's
motion guard.

:func:`attach_pedestrians` puts a :class:`~namo_cli.people.crowd.Crowd` into a
:class:`~namo_cli.sim.world.World` (both tiers): the world advances it before every
physics step and saves and restores it with its own state (so the oracle's branches
replay the same people), the lidar sees the people as discs, and the robot's velocity
passes through :meth:`Pedestrians.guard` before it reaches the motors.

What the people see. They walk to waypoints read off the static map (doors, corridor
ends, junctions: :func:`find_waypoints`) and route on the static map with every box at
rest where it stands (re-routed within :data:`MAP_CHECK_PERIOD_S` when a box is picked up
or set down elsewhere): a box left in a corridor closes it to them until it is moved, and
one set down in an alcove does not. Every box, the robot and a carried box are also
discs they avoid and never walk into (the crowd's non-penetration).

What the robot does (the motion guard, both tiers, every motion: following a path,
docking, pulling, turning):

* **Stop short.** A velocity that moves the robot's disc, or the carried box's discs,
  towards a person is capped at ``sqrt(2 a d)``, ``d`` the travel left before the gap
  would fall below ``people.safety_margin_m`` and ``a`` the robot's acceleration limit:
  the robot can always stop in time, and it slows smoothly as someone steps into its
  way. Moving away or sideways is never cut. People then pass around it (their social
  force), or give up and walk elsewhere after a while, as people do in a doorway that a
  robot holds.
* **Sliding along a wall.** A base flush against a wall or box slides along it when
  commanded into it (:meth:`~namo_cli.sim.robot.HolonomicRobot.contact_normals`): the
  slide is checked like any motion, before it happens (checked only a step later, each
  restart of a command away from a person but into the wall crept ~0.5 mm nearer, and
  at the busy level 5 of 219 Table V episodes ended with a 1-3 mm contact).
* **A pull pauses.** While the robot holds a box, the box's discs count as the
  robot's, each at its own velocity (the base's plus the turn's ``wz x r``): the whole
  command is scaled down until none of them moves towards a person closer than the
  margin allows, so a pull (or a turn with the box) stops rather than sweep the box into
  someone, and goes on once they have passed. A person beside or behind the box, whom
  it moves away from, does not stop it (a stricter rule, pausing whenever anyone was
  within 0.3 m, held a pull in scene A for 250 s while people queued past it).
* **Creep** (the differential drive, ``people.realistic_follower: creep``, the default
  there). Where the margin would stop it, the robot may still close in at
  ``people.creep_speed_mps`` (0.1 m/s) until the gap is ``people.creep_margin_m``
  (0.05 m), braking in time as before: a robot that stands in a narrow corridor or a
  junction holds the people who wait for it to move, and they it. The holonomic tier's
  dynamic-window follower steps aside instead and does not creep.
* **Yield.** A wait of the robot alone that lasts ``people.yield_after_s`` turns into
  backing away from the nearest person at ``people.yield_speed_mps`` for as long as the
  wait goes on, under the same stopping rule (never into someone behind): a person
  caught between the robot and a box in a corridor (who can neither pass nor turn round)
  then has a way out. A pull is never backed out of.

Time held back is execution time (the paper's total time counts waiting); the world
counts it apart (:attr:`World.held_s`) so that a follower that waits is not "stuck".

A robot-person contact is a gap below ``-CONTACT_TOLERANCE_M`` between a person and the
robot or its carried box; :meth:`Pedestrians.metrics` counts them (rising edges, per
person) and must report zero.
"""

from __future__ import annotations

import copy
import math
import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from namo_cli.errors import SceneError
from namo_cli.geometry.grid import rasterize_rectangle
from namo_cli.params import PeopleParams
from namo_cli.people.crowd import Crowd, CrowdConfig, box_discs, surface_gaps
from namo_cli.people.waypoints import WaypointConfig, find_waypoints
from namo_cli.scenes.raster import SceneGrid
from namo_cli.scenes.scene import Scene
from namo_cli.sim.diffdrive import DiffDriveRobot
from namo_cli.sim.world import World

#: How often the people look whether a box moved, to re-route [s].
MAP_CHECK_PERIOD_S = 0.5
#: A person and the robot (or its box) overlapping by more than this touch [m].
CONTACT_TOLERANCE_M = 1e-3
#: Columns a benchmark row gains from :meth:`Pedestrians.metrics`.
PEOPLE_COLUMNS: tuple[str, ...] = (
    "people",
    "people_contacts",
    "people_min_gap_m",
    "people_held_s",
    "people_delay_mean_s",
    "people_trips",
    "people_seen_per_m2",
    "people_yields",
    "people_pockets",
)


def people_rng(scene_name: str, seed: int) -> np.random.Generator:
    """The people's generator of an episode: its own stream of ``(scene, seed)``, so the
    start/goal draw and every other draw are the same with and without people."""
    return np.random.default_rng([seed, zlib.crc32(scene_name.encode()), 0x9E0])


@dataclass
class _State:
    """The copyable part: the crowd and what was counted."""

    crowd: Crowd
    #: Box poses (x, y, yaw) on the people's map; a held box is left out (None).
    map_poses: dict[str, tuple[float, float, float] | None] = field(default_factory=dict)
    map_updates: int = 0
    touching: set[int] = field(default_factory=set)
    contacts: int = 0
    min_gap_m: float = math.inf
    holding: bool = False
    held_since_s: float = math.nan  # when the robot's current wait began
    yields: int = 0  # waits that turned into backing away
    pockets: int = 0  # standoffs in which the follower gave way in a pocket (pocket.py)
    # What the last step saw (the guard reads it before the next step) and when the
    # people's map is next checked: without them a restored branch would re-route no one
    # until the time the discarded branch had reached.
    moving: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # robot + held box discs
    now_s: float = 0.0
    yaw: float = 0.0
    actual: tuple[float, float] = (0.0, 0.0)  # the base's measured velocity [m/s]
    walls: list[tuple[float, float]] = field(default_factory=list)  # contact normals (robot)
    next_map_check_s: float = 0.0


class Pedestrians:
    """The crowd of one world (see the module docstring); build with :func:`attach_pedestrians`."""

    def __init__(
        self, crowd: Crowd, params: PeopleParams, robot_radius_m: float, accel_mps2: float,
        box_sizes: dict[str, tuple[float, float]], static: np.ndarray | None = None,
    ) -> None:  # fmt: skip
        self.static = static  # the static map (walls), for a local planner
        self.params = params
        self.robot_radius_m = robot_radius_m
        self.accel_mps2 = accel_mps2
        self.box_sizes = box_sizes
        self.s = _State(crowd)
        #: The base moves only along its heading (a differential drive): backing away is
        #: then along it too.
        self.along_heading = False
        self.creep_mps = 0.0  # the differential drive's creep (install)

    def install(self, world: World) -> Pedestrians:
        """Make these people ``world``'s companion and guard its robot; returns self."""
        assert world.robot is not None
        self.along_heading = isinstance(world.robot, DiffDriveRobot)
        creeps = self.along_heading and self.params.realistic_follower == "creep"
        self.creep_mps = self.params.creep_speed_mps if creeps else 0.0
        world.companion = self
        world.robot.motion_guard = self.guard
        return self

    def obstacles(self, world: World, destination_xy_m: tuple[float, float]) -> np.ndarray:
        """``(H, W) bool`` on the crowd's grid: what a local planner keeps clear of on its
        way to ``destination_xy_m`` [m]: the static map and every box where it stands now,
        except the one the robot holds and any the destination is next to (a docking
        pose is within a few cm of its box: the planner's clearance would never let the
        robot arrive)."""
        spec = self.s.crowd.spec
        out = np.zeros(spec.shape, dtype=bool) if self.static is None else self.static.copy()
        held = world.robot.holding if world.robot is not None else None
        dx, dy = destination_xy_m
        for name, body in world.box_ids.items():
            if body == held:
                continue
            x, y, yaw = world.box_pose(name)
            size = self.box_sizes[name]
            if math.hypot(dx - x, dy - y) <= 0.5 * math.hypot(*size) + self.robot_radius_m + 0.3:
                continue
            out |= rasterize_rectangle(spec, (x, y), size, yaw)
        return out

    @property
    def crowd(self) -> Crowd:
        """The crowd (its state is this object's)."""
        return self.s.crowd

    # ------------------------------------------------------------------ Companion

    def before_step(self, world: World) -> None:
        robot = world.robot
        assert robot is not None
        dt = world.sim.time_step_s
        self.s.now_s = world.time_s
        self.s.yaw = robot.state()[2]
        x, y, _, vx, vy, _ = robot.state()
        self.s.actual = (vx, vy)
        self.s.walls = robot.contact_normals()
        held = robot.holding
        moving = [np.array([[x, y, self.robot_radius_m]])]
        others = []
        for name, body in world.box_ids.items():
            bx, by, byaw = world.box_pose(name)
            discs = box_discs((bx, by), self.box_sizes[name], byaw)
            (moving if body == held else others).append(discs)
        self.s.moving = np.vstack(moving)
        if world.time_s + 1e-9 >= self.s.next_map_check_s:
            self.s.next_map_check_s = world.time_s + MAP_CHECK_PERIOD_S
            self._refresh_map(world, held)
        extra = np.vstack([self.s.moving, *others])
        vel = np.zeros((len(extra), 2))
        vel[: len(self.s.moving)] = (vx, vy)
        crowd = self.s.crowd
        crowd.step(dt, extra, vel)
        if crowd.count:
            gaps = surface_gaps(crowd.positions, crowd.radii, self.s.moving).min(axis=1)
            self.s.min_gap_m = min(self.s.min_gap_m, float(gaps.min()))
            now = set(np.flatnonzero(gaps < -CONTACT_TOLERANCE_M).tolist())
            self.s.contacts += len(now - self.s.touching)
            self.s.touching = now

    def _refresh_map(self, world: World, held: int | None) -> None:
        """Re-route the people when a box was picked up or came to rest elsewhere: they
        plan on the static map and every box at rest (where they see it)."""
        poses: dict[str, tuple[float, float, float] | None] = {}
        for name, body in world.box_ids.items():
            poses[name] = None if body == held else world.box_pose(name)
        old = self.s.map_poses
        changed = set(poses) != set(old) or any(
            (p is None) != (old[n] is None)
            or (p is not None and math.hypot(p[0] - old[n][0], p[1] - old[n][1]) > 0.05)  # type: ignore[index]
            for n, p in poses.items()
        )
        if not changed or self.static is None:
            return
        spec = self.s.crowd.spec
        occupied = self.static.copy()
        for name, pose in poses.items():
            if pose is not None:
                occupied |= rasterize_rectangle(spec, pose[:2], self.box_sizes[name], pose[2])
        self.s.crowd.set_map(occupied)
        self.s.map_poses = poses
        self.s.map_updates += 1

    def sensed_discs(self) -> np.ndarray:
        crowd = self.s.crowd
        return np.hstack([crowd.positions, crowd.radii[:, None]])

    @property
    def holding_robot(self) -> bool:
        return self.s.holding

    def snapshot(self) -> _State:
        return copy.deepcopy(self.s)

    def restore(self, state: _State) -> None:
        self.s = copy.deepcopy(state)

    # ------------------------------------------------------------------ the guard

    def guard(self, vx: float, vy: float, wz: float) -> tuple[float, float, float]:
        """The robot's velocity, cut back for people (see the module docstring).

        Every moving disc (the robot, the carried box's) moves at the base's velocity
        plus the turn's ``wz x r``; the command is scaled by the largest factor in [0, 1]
        from which each of them stops short of the people it moves towards.
        """
        was_holding, self.s.holding = self.s.holding, False
        crowd = self.s.crowd
        moving = self.s.moving
        if not crowd.count or not len(moving) or (vx, vy, wz) == (0.0, 0.0, 0.0):
            self.s.held_since_s = math.nan
            return vx, vy, wz
        rx = moving[:, 0] - moving[0, 0]
        ry = moving[:, 1] - moving[0, 1]
        dvx, dvy = vx - wz * ry, vy + wz * rx  # (M,) each disc's velocity
        speed = np.hypot(dvx, dvy)
        people, radii = crowd.positions, crowd.radii
        margin, accel = self.params.safety_margin_m, self.accel_mps2
        scale = 1.0

        def cap_along(discs: np.ndarray, ux: float, uy: float) -> float:
            cap = _stopping_speed(discs, people, radii, ux, uy, margin, accel)
            if cap < self.creep_mps:
                # Creeping: close in slowly rather than stand; people make room.
                near = _stopping_speed(
                    discs, people, radii, ux, uy, self.params.creep_margin_m, accel
                )
                cap = max(cap, min(self.creep_mps, near))
            return cap

        for k in np.flatnonzero(speed > 1e-9):
            cap = cap_along(moving[k : k + 1], dvx[k] / speed[k], dvy[k] / speed[k])
            scale = min(scale, cap / float(speed[k]))
        # The base may not go where it is sent (sliding along a wall drops the blocked
        # component): what it does now is checked too, and cut in the same proportion.
        ax, ay = self.s.actual
        actual = math.hypot(ax, ay)
        if actual > 1e-3:
            scale = min(scale, cap_along(moving, ax / actual, ay / actual) / actual)
        # Flush against a wall the base slides along it: a command into the wall and away
        # from a person can still bring the base nearer to them (the slide is checked
        # before it happens, not a step later, when each restart would gain ~0.5 mm).
        sx, sy = vx, vy
        for nx, ny in self.s.walls:
            into = sx * nx + sy * ny
            if into < 0.0:
                sx, sy = sx - into * nx, sy - into * ny
        slide = math.hypot(sx, sy)
        if (sx, sy) != (vx, vy) and slide > 1e-9:
            # Down to the creep margin, not the safety margin: a base pressed into a wall
            # by people on one side may still slide clear of them on the other.
            cap = _stopping_speed(
                moving[:1], people, radii, sx / slide, sy / slide,
                self.params.creep_margin_m, accel,
            )  # fmt: skip
            scale = min(scale, cap / slide)
        if scale >= 1.0:
            self.s.held_since_s = math.nan
            return vx, vy, wz
        self.s.holding = True
        if not was_holding or math.isnan(self.s.held_since_s):
            self.s.held_since_s = self.s.now_s
        patience = self.params.yield_after_s
        if len(moving) == 1 and self.s.now_s - self.s.held_since_s >= patience > 0:
            # Waited long enough: someone cannot get past (a person caught between the
            # robot and a box in a corridor): back away from the nearest person.
            d = people - moving[0, :2]
            near = int(np.argmin(np.hypot(d[:, 0], d[:, 1])))
            away = -d[near] / max(float(np.hypot(*d[near])), 1e-9)
            if self.along_heading:
                h = np.array([math.cos(self.s.yaw), math.sin(self.s.yaw)])
                away = h * (1.0 if float(away @ h) >= 0.0 else -1.0)
            if self.s.now_s - self.s.held_since_s < patience + 1e-9:
                self.s.yields += 1
            # Backing away is itself a motion: never into someone behind (in a crowded
            # junction there is; then the robot stands).
            v = min(self.params.yield_speed_mps, cap_along(moving, float(away[0]), float(away[1])))
            return float(away[0] * v), float(away[1] * v), 0.0
        return vx * scale, vy * scale, wz * scale

    # ------------------------------------------------------------------ the record

    @staticmethod
    def no_one() -> dict[str, Any]:
        """:meth:`metrics` of a scene where no one can walk (fewer than two waypoints)."""
        return {
            "people": 0,
            "people_contacts": 0,
            "people_min_gap_m": math.nan,
            "people_delay_mean_s": math.nan,
            "people_trips": 0,
            "people_yields": 0,
            "people_pockets": 0,
        }

    def metrics(self) -> dict[str, Any]:
        """People count, robot-person contacts, the smallest gap [m], time the robot was
        held back [s] (set by the caller from the world), the people's mean delay [s]
        and completed trips."""
        crowd = self.s.crowd
        return {
            "people": crowd.count,
            "people_contacts": self.s.contacts,
            "people_min_gap_m": self.s.min_gap_m if crowd.count else math.nan,
            "people_delay_mean_s": float(crowd.delay_s.mean()) if crowd.count else math.nan,
            "people_trips": len(crowd.trips),
            "people_yields": self.s.yields,
            "people_pockets": self.s.pockets,
            "people_map_updates": self.s.map_updates,
        }


def _stopping_speed(
    moving: np.ndarray,
    people: np.ndarray,
    radii: np.ndarray,
    ux: float,
    uy: float,
    margin_m: float,
    accel_mps2: float,
) -> float:
    """Largest speed along ``(ux, uy)`` from which every moving disc stops before its gap
    to a person it moves towards falls below ``margin_m`` [m/s]."""
    dx = people[:, None, 0] - moving[None, :, 0]  # (P, M)
    dy = people[:, None, 1] - moving[None, :, 1]
    along = dx * ux + dy * uy
    reach = radii[:, None] + moving[None, :, 2] + margin_m
    lateral2 = dx * dx + dy * dy - along * along
    ahead = (along > 0.0) & (lateral2 < reach * reach)
    if not ahead.any():
        return math.inf
    travel = along - np.sqrt(np.maximum(reach * reach - lateral2, 0.0))
    left = float(np.maximum(travel[ahead], 0.0).min())
    return math.sqrt(2.0 * accel_mps2 * left)


def attach_pedestrians(
    world: World,
    scene: Scene,
    grid: SceneGrid,
    params: PeopleParams,
    robot_radius_m: float,
    accel_mps2: float,
    start_xy_m: tuple[float, float],
    rng: np.random.Generator,
) -> Pedestrians | None:
    """Put ``params.count(free area)`` people into ``world`` and guard its robot.

    Args:
        world: A built world with its robot.
        scene: The scene (box sizes).
        grid: Its raster (static map, boxes).
        params: The people section; ``level: none`` attaches nothing.
        robot_radius_m: The platform's robot radius [m].
        accel_mps2: The platform's braking (acceleration) limit [m/s^2].
        start_xy_m: The robot's start, kept clear at spawn [m].
        rng: The people's generator (:func:`people_rng`).

    Returns:
        The attached pedestrians, or None when no one walks (level none, or a scene with
        fewer than two waypoints a person can reach: then no one can walk there).
    """
    res = grid.spec.resolution_m
    free_area = float((~grid.static).sum()) * res * res
    count = params.count(free_area)
    if count == 0 or world.robot is None:
        return None
    try:
        waypoints = find_waypoints(
            grid.static, grid.spec, WaypointConfig(radius_m=params.radius_m), rng
        )
        config = CrowdConfig(
            count=count,
            speed_min_mps=params.speed_min_mps,
            speed_max_mps=params.speed_max_mps,
            radius_m=params.radius_m,
        )
        avoid = [np.array([[*start_xy_m, robot_radius_m + params.spawn_clearance_m]])]
        for box in scene.boxes:
            discs = box_discs((box.x_m, box.y_m), (box.size_x_m, box.size_y_m), box.yaw_rad)
            avoid.append(discs + np.array([0.0, 0.0, config.spawn_gap_m]))
        # People route round the boxes where they stand (re-routed when one moves).
        walls_and_boxes = grid.static | grid.boxes_union
        crowd = Crowd.spawn(walls_and_boxes, grid.spec, waypoints.xy, config, rng, np.vstack(avoid))
    except SceneError:
        return None
    sizes = {b.name: (b.size_x_m, b.size_y_m) for b in scene.boxes}
    people = Pedestrians(crowd, params, robot_radius_m, accel_mps2, sizes, grid.static)
    people.s.map_poses = {b.name: (b.x_m, b.y_m, b.yaw_rad) for b in scene.boxes}
    return people.install(world)

"""The realistic platform (the paper's Gazebo tier): differential drive, noise, slips.

The robot acts on estimates (:class:`~namo_cli.sim.noise.Perception`: localisation
drift and jitter, lidar and box-pose noise), drives a differential-drive base
(:mod:`namo_cli.sim.drive`) and removes boxes with docking, retried loads and slips
(:mod:`namo_cli.removal.diffdrive`). It recovers (:class:`~namo_cli.platforms.base.Recovery`):
a box that slipped, was let go after a stuck pull, or was put down a few cm off where it
still blocks the way is re-estimated where it lies and decided about again; a removal
that failed before the box moved falls back to a detour; a robot stuck on the way
re-plans from where it is, at most ``realistic.max_replans`` times. The contact log and
the localisation error go into the episode's extra metrics.
"""

from __future__ import annotations

import copy
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.params import Params
from namo_cli.people.dwa_drive import drive_path_among_people
from namo_cli.people.pedestrians import Pedestrians
from namo_cli.platforms.base import Monitor, Recovery, StepHook
from namo_cli.removal.diffdrive import LOOK_FRAMES, execute_realistic_removal
from namo_cli.removal.diffdrive_plan import plan_realistic_removal
from namo_cli.removal.types import RemovalOutcome, RemovalPlan
from namo_cli.scenes.scene import Scene
from namo_cli.sim.carrot import rollout_time_s
from namo_cli.sim.diffdrive import RealisticWorld
from namo_cli.sim.drive import drive_path
from namo_cli.sim.lidar import LidarScan
from namo_cli.sim.noise import Perception, noise_generators
from namo_cli.timing import PlanningClock

#: Scans whose visible space is joined at a detection (0.5 s at the 10 Hz monitor).
VISIBILITY_SCANS = 5


def traverse_time_s(length_m: float, path_xy: np.ndarray, yaw_rad: float, params: Params) -> float:
    """Time to follow ``(N, 2)`` path [m] with the differential drive from standstill at
    heading ``yaw_rad`` [rad] to a stop at its end [s]: the drive's own control law rolled
    out without noise (:func:`~namo_cli.sim.carrot.rollout_time_s`), so its turns in place,
    its slowing into corners, accelerating and braking are all in it, times
    ``1 + realistic.traverse_slowdown`` for what the noise adds on average (measured by
    ``namo calibrate-drive``). ``length_m`` is the grid length, for a path of one point."""
    if len(path_xy) < 2:
        return length_m / params.robot.speed_mps
    rollout = rollout_time_s(path_xy, yaw_rad, params.realistic, params.sim)
    return rollout * (1.0 + params.realistic.traverse_slowdown)


@dataclass(eq=False)
class RealisticPlatform:
    """Differential drive on estimates, with the realistic tier's recovery.

    ``params`` has the realistic base's robot section
    (:func:`~namo_cli.platforms.tiers.realistic_params`).
    """

    params: Params
    world: RealisticWorld
    perception: Perception
    planning_margin_m: float
    decision_margin_m: float
    recovery: Recovery
    recent: deque[LidarScan] = field(default_factory=lambda: deque(maxlen=VISIBILITY_SCANS))

    @classmethod
    def build(
        cls,
        scene: Scene,
        params: Params,
        start_xy_m: tuple[float, float],
        seed: int,
        gui: bool = False,
    ) -> RealisticPlatform:
        """The scene's realistic world, the base at ``start_xy_m`` (yaw 0), the noise
        drawn from ``(params.seed, scene, seed)``."""
        rp = params.realistic
        gens = noise_generators(params.seed, scene.name, seed)
        world = RealisticWorld.build(scene, params, (*start_xy_m, 0.0), gens["command"], gui)
        return cls(
            params,
            world,
            Perception(rp, gens),
            rp.planning_margin_m,
            rp.decision_margin_m,
            Recovery(rp.max_replans, redecide_misplaced=True, recover_failed_removal=True),
        )

    def pose(self) -> tuple[float, float, float]:
        return self.perception.pose(self.world)

    def localise(self, true_xy_m: tuple[float, float]) -> tuple[float, float]:
        x, y, _ = self.perception.pose(self.world)
        return (x, y)

    def observe(self) -> tuple[tuple[float, float, float], LidarScan]:
        self.perception.record_error(self.world)
        pose = self.perception.pose(self.world)
        sc = self.perception.scan(self.world, self.params.sensing)
        self.recent.append(sc)
        return pose, sc

    def box_estimate(self, name: str, frames: int = 1) -> tuple[float, float, float]:
        return self.perception.box_estimate(self.world, name, frames)

    def follow(self, path_xy: np.ndarray, monitor: Monitor, budget_s: float) -> str:
        p = self.params
        people = self.world.companion
        if isinstance(people, Pedestrians) and p.people.realistic_follower == "dwa":
            result = drive_path_among_people(
                self.world, self.world.base, self.perception, path_xy, p.realistic, p.sim,
                people, static=people.obstacles(self.world, tuple(path_xy[-1])),
                spec=people.crowd.spec, budget_s=budget_s, monitor=monitor,
            )  # fmt: skip
            return result.reason
        result = drive_path(
            self.world,
            self.world.base,
            self.perception,
            path_xy,
            p.realistic,
            p.sim,
            monitor=monitor,
            budget_s=budget_s,
        )
        return result.reason

    def traverse_s(
        self, length_m: float, path_xy: np.ndarray, yaw_rad: float | None = None
    ) -> float:
        """The drive's noise-free time along the path (:func:`traverse_time_s`), from
        ``yaw_rad`` (its own heading when None)."""
        yaw = self.pose()[2] if yaw_rad is None else yaw_rad
        return traverse_time_s(length_m, path_xy, yaw, self.params)

    def visible_area(self, belief: Belief, name: str, last_scan: LidarScan) -> np.ndarray:
        """The union of the last :data:`VISIBILITY_SCANS` scans (one noisy scan leaves
        holes), each range extended by two standard deviations of the lidar noise, widened
        by two standard deviations of the position estimate, so that noise alone does not
        rule out a stock pose against a wall."""
        r = self.params.realistic
        return belief.visible_area(
            list(self.recent),
            name,
            range_slack_m=2.0 * r.lidar_range_std_m,
            band_m=2.0 * math.hypot(r.localisation_drift_m, r.localisation_jitter_m),
        )

    def plan_removal(
        self,
        belief: Belief,
        box: KnownBox,
        stock_xy_m: tuple[float, float],
        clock: PlanningClock,
        goal_xy_m: tuple[float, float],
    ) -> RemovalPlan | str:
        x, y, _ = self.pose()
        return plan_realistic_removal(
            belief, box, (x, y), stock_xy_m, self.params, clock, goal_xy_m
        )

    def execute_removal(
        self,
        belief: Belief,
        box: KnownBox,
        stock_xy_m: tuple[float, float],
        plan: RemovalPlan,
        clock: PlanningClock,
        budget_s: float,
        on_step: StepHook,
        goal_xy_m: tuple[float, float],
    ) -> RemovalOutcome:
        return execute_realistic_removal(
            self.world,
            belief,
            box,
            stock_xy_m,
            plan,
            self.params,
            self.perception,
            clock,
            budget_s,
            on_step,
            goal_xy_m,
        )

    def look_at_box(self, name: str, outcome: RemovalOutcome) -> tuple[float, float, float]:
        return self.perception.box_estimate(self.world, name, LOOK_FRAMES)

    def metrics(self) -> dict[str, Any]:
        return {**self.world.contacts.summary(), **self.perception.summary()}

    def snapshot(self) -> tuple[int, Perception, deque[LidarScan]]:
        return self.world.save_state(), copy.deepcopy(self.perception), copy.copy(self.recent)

    def restore(self, snap: tuple[int, Perception, deque[LidarScan]]) -> None:
        world_state, perception, recent = snap
        self.world.restore_state(world_state)
        self.perception = copy.deepcopy(perception)
        self.recent = copy.copy(recent)

    def discard(self, snap: tuple[int, Perception, deque[LidarScan]]) -> None:
        self.world.discard_state(snap[0])

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> RealisticPlatform:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: The platform class this module registers (:mod:`namo_cli.platforms.tiers`).
PLATFORM = RealisticPlatform


def removal_in_fresh_world(
    scene: Scene,
    belief: Belief,
    box_name: str,
    robot_pose: tuple[float, float, float],
    stock_xy_m: tuple[float, float],
    params: Params,
    clock: PlanningClock,
    seed: int,
    budget_s: float,
    goal_xy_m: tuple[float, float] | None = None,
) -> tuple[RemovalPlan | str, RemovalOutcome | None]:
    """One realistic removal from scratch (a removal-time sample).

    Builds the scene's realistic world with the base at ``robot_pose``, draws the noise
    from ``(params.seed, scene, seed)``, estimates the box through it, plans and executes
    the removal with its retries. ``params`` has the realistic base's robot section;
    ``belief`` (static map, known boxes) is copied with the base's radius and planning
    margin, the box's entry replaced by its estimate.

    Returns:
        The plan (or why none exists) and the outcome (None when unplanned); the
        outcome's ``box_final`` is the true pose. Planning time is in ``clock``.
    """
    rp = params.realistic
    gens = noise_generators(params.seed, scene.name, seed)
    mine = Belief(belief.spec, belief.static, params.robot.radius_m, rp.planning_margin_m)
    mine.boxes = dict(belief.boxes)
    mine.avoid = set(belief.avoid)
    with RealisticWorld.build(scene, params, robot_pose, gens["command"]) as world:
        perception = Perception(rp, gens)
        size = mine.boxes[box_name].size_m
        seen = KnownBox(box_name, perception.box_estimate(world, box_name), size)
        mine.boxes[box_name] = seen
        x, y, _ = perception.pose(world)
        plan = plan_realistic_removal(mine, seen, (x, y), stock_xy_m, params, clock, goal_xy_m)
        if isinstance(plan, str):
            return plan, None
        outcome = execute_realistic_removal(
            world,
            mine,
            seen,
            stock_xy_m,
            plan,
            params,
            perception,
            clock,
            budget_s,
            goal_xy_m=goal_xy_m,
        )
        return plan, outcome

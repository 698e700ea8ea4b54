"""The simple platform (the paper's pybullet tier): holonomic base, exact sensing.

The robot knows its pose and the boxes' poses exactly, sees one lidar scan at a time,
follows paths with the PID follower and removes boxes with the holonomic executor
(:mod:`namo_cli.removal.holonomic`). One recovery is on
(:class:`~namo_cli.platforms.base.Recovery`): a box that physics leaves where it still
blocks the way (pulled out of a doorway, it can catch on the jamb and stay in it) is
decided about again. Failed removals do not happen here, and the exact holonomic base is
never stuck on its own: only with people walking (``people.level`` not ``none``) may it
re-plan when they leave it stuck, ``people.stuck_replans`` times.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.params import Params
from namo_cli.people.dwa_follow import follow_path_among_people
from namo_cli.people.pedestrians import Pedestrians
from namo_cli.platforms.base import Monitor, Recovery, StepHook
from namo_cli.removal.holonomic import execute_removal, plan_box_removal
from namo_cli.removal.types import RemovalOutcome, RemovalPlan
from namo_cli.scenes.scene import Scene
from namo_cli.sim.follower import follow_path
from namo_cli.sim.lidar import LidarScan, scan
from namo_cli.sim.world import World
from namo_cli.timing import PlanningClock


@dataclass(eq=False)
class SimplePlatform:
    """Holonomic base, exact pose, exact box poses, one scan per monitor tick."""

    params: Params
    world: World
    planning_margin_m: float = Belief.margin_m
    decision_margin_m: float = 0.0
    recovery: Recovery = field(default_factory=lambda: Recovery(redecide_misplaced=True))

    @classmethod
    def build(
        cls,
        scene: Scene,
        params: Params,
        start_xy_m: tuple[float, float],
        seed: int,
        gui: bool = False,
    ) -> SimplePlatform:
        """The scene's world with the holonomic base at ``start_xy_m`` (yaw 0); ``seed``
        is unused (nothing here is random)."""
        del seed
        world = World.from_scene(
            scene, params.robot, params.sim, gui, start_pose=(*start_xy_m, 0.0)
        )
        # Only people can leave the exact holonomic base stuck: then it re-plans from
        # where it stands, as the realistic platform does.
        replans = params.people.stuck_replans if params.people.level != "none" else 0
        return cls(params, world, recovery=Recovery(replans, redecide_misplaced=True))

    def pose(self) -> tuple[float, float, float]:
        assert self.world.robot is not None
        return self.world.robot.pose()

    def localise(self, true_xy_m: tuple[float, float]) -> tuple[float, float]:
        return true_xy_m

    def observe(self) -> tuple[tuple[float, float, float], LidarScan]:
        pose = self.pose()
        return pose, scan(self.world, pose, self.params.sensing)

    def box_estimate(self, name: str, frames: int = 1) -> tuple[float, float, float]:
        return self.world.box_pose(name)

    def follow(self, path_xy: np.ndarray, monitor: Monitor, budget_s: float) -> str:
        """Follow with the PID follower, or, with people about, with the dynamic window
        that steps aside for them (:mod:`namo_cli.people.dwa_follow`)."""
        assert self.world.robot is not None
        p = self.params
        people = self.world.companion
        if isinstance(people, Pedestrians):
            result = follow_path_among_people(
                self.world, self.world.robot, path_xy, p.robot, p.sim, people,
                static=people.obstacles(self.world, tuple(path_xy[-1])), spec=people.crowd.spec,
                monitor=monitor, budget_s=budget_s,
            )  # fmt: skip
            return "reached" if result.reached else result.reason
        result = follow_path(
            self.world,
            self.world.robot,
            path_xy,
            p.robot,
            p.sim,
            monitor=monitor,
            budget_s=budget_s,
        )
        return "reached" if result.reached else result.reason

    def traverse_s(
        self, length_m: float, path_xy: np.ndarray, yaw_rad: float | None = None
    ) -> float:
        """Eq. (4): length / cruise speed (a holonomic base needs no turns)."""
        return length_m / self.params.robot.speed_mps

    def visible_area(self, belief: Belief, name: str, last_scan: LidarScan) -> np.ndarray:
        # The rays are read from where the robot stands now, after braking to rest.
        x, y, _ = self.pose()
        return belief.visible_area([last_scan], name, origin_xy=(x, y))

    def plan_removal(
        self,
        belief: Belief,
        box: KnownBox,
        stock_xy_m: tuple[float, float],
        clock: PlanningClock,
        goal_xy_m: tuple[float, float],
    ) -> RemovalPlan | str:
        x, y, yaw = self.pose()
        return plan_box_removal(belief, box, (x, y), yaw, stock_xy_m, self.params, clock)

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
        return execute_removal(self.world, box, plan, self.params, budget_s, on_step)

    def look_at_box(self, name: str, outcome: RemovalOutcome) -> tuple[float, float, float]:
        return outcome.box_final

    def metrics(self) -> dict[str, Any]:
        return {}

    def snapshot(self) -> int:
        return self.world.save_state()

    def restore(self, snap: int) -> None:
        self.world.restore_state(snap)

    def discard(self, snap: int) -> None:
        self.world.discard_state(snap)

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> SimplePlatform:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: The platform class this module registers (:mod:`namo_cli.platforms.tiers`).
PLATFORM = SimplePlatform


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
    """One removal from scratch (a removal-time sample): plan on ``belief``, then execute
    in the scene's world with the robot at ``robot_pose``; ``seed`` is unused.

    Returns:
        The plan (or why none exists) and the outcome (None when unplanned).
    """
    del seed, goal_xy_m
    known = belief.boxes[box_name]
    plan = plan_box_removal(belief, known, robot_pose[:2], robot_pose[2], stock_xy_m, params, clock)
    if isinstance(plan, str):
        return plan, None
    with World.from_scene(scene, params.robot, params.sim, start_pose=robot_pose) as world:
        return plan, execute_removal(world, known, plan, params, budget_s)

"""The platform contract: everything the episode loop asks of a robot and its world.

A platform owns the pybullet world of one episode and answers, in the robot's terms:
where am I (as I know it), what do I see, how do I follow a path, what is the visible
free space at a detection, how do I plan and execute a removal, what did I measure. The
episode loop (:class:`namo_cli.episode.EpisodeRunner`) is written once against this
Protocol; a tier is a registry entry (:mod:`namo_cli.platforms.tiers`) that builds one.

What a platform can recover from is data (:class:`Recovery`), not a subclass: the exact
simple platform needs none of it; the realistic one re-plans when stuck and decides
again about a box that did not end where it was meant to.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.params import Params
from namo_cli.removal.types import RemovalOutcome, RemovalPlan
from namo_cli.sim.lidar import LidarScan
from namo_cli.sim.world import World
from namo_cli.timing import PlanningClock

#: Called with the world every monitor period of a path follow; True stops the robot.
Monitor = Callable[[World], bool]
#: Called with the world after every physics step of a removal.
StepHook = Callable[[World], None]


@dataclass(frozen=True)
class Recovery:
    """What the episode loop may do when execution does not go as planned.

    Attributes:
        max_replans: Re-plans from where the robot is when it gets stuck on the way
            (0: being stuck ends the episode).
        redecide_misplaced: A removed box whose resting place still blocks the way (or
            makes it :data:`~namo_cli.episode.IN_THE_WAY_M` longer than its stock pose
            would have) becomes undecided again, to be detected and decided anew.
        recover_failed_removal: A removal that failed after the box moved (a slip, a
            stuck pull) re-detects the box and decides again; one that failed before it
            moved falls back to a detour. Without it, a failed removal ends the episode.
    """

    max_replans: int = 0
    redecide_misplaced: bool = False
    recover_failed_removal: bool = False


class Platform(Protocol):
    """A robot in its world, as the episode loop uses it.

    Attributes:
        params: The parameters in force (the robot section is this platform's base).
        world: The pybullet world (true state: for the record, never for decisions).
        planning_margin_m: The belief's planning clearance beyond the radius [m].
        decision_margin_m: Extra clearance the strategies plan with [m].
        recovery: What the loop may do when execution goes wrong.
    """

    params: Params
    world: World
    planning_margin_m: float
    decision_margin_m: float
    recovery: Recovery

    def pose(self) -> tuple[float, float, float]:
        """The robot's pose as it knows it ``(x [m], y [m], yaw [rad])``."""
        ...

    def localise(self, true_xy_m: tuple[float, float]) -> tuple[float, float]:
        """Where the robot believes it is when it truly stands at ``true_xy_m`` (now)."""
        ...

    def observe(self) -> tuple[tuple[float, float, float], LidarScan]:
        """One monitor tick: the known pose and a lidar scan (remembered for
        :meth:`visible_area`)."""
        ...

    def box_estimate(self, name: str, frames: int = 1) -> tuple[float, float, float]:
        """The pose of box ``name`` as the robot sees it, averaged over ``frames``."""
        ...

    def follow(self, path_xy: np.ndarray, monitor: Monitor, budget_s: float) -> str:
        """Follow ``(N, 2)`` path [m]; the reason it stopped (``reached``, ``monitor``,
        ``stuck``, ``budget``)."""
        ...

    def traverse_s(
        self, length_m: float, path_xy: np.ndarray, yaw_rad: float | None = None
    ) -> float:
        """Predicted time to follow a path of ``length_m`` through ``(N, 2)`` points [m]
        from where the robot is [s], starting at heading ``yaw_rad`` [rad] (the robot's
        own when None; a removal's rest starts at the heading its pull ends with)."""
        ...

    def visible_area(self, belief: Belief, name: str, last_scan: LidarScan) -> np.ndarray:
        """``(H, W) bool`` free space seen at the detection of box ``name``."""
        ...

    def plan_removal(
        self,
        belief: Belief,
        box: KnownBox,
        stock_xy_m: tuple[float, float],
        clock: PlanningClock,
        goal_xy_m: tuple[float, float],
    ) -> RemovalPlan | str:
        """Plan removing ``box`` to the stock pose from where the robot is; or why not."""
        ...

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
        """Execute a planned removal within ``budget_s`` of simulated time."""
        ...

    def look_at_box(self, name: str, outcome: RemovalOutcome) -> tuple[float, float, float]:
        """Where the robot believes box ``name`` is after handling it (``outcome``)."""
        ...

    def metrics(self) -> dict[str, Any]:
        """What only this platform measures (contacts, localisation error), at the end."""
        ...

    def snapshot(self) -> Any:
        """Save world and platform state; pair with :meth:`restore`."""
        ...

    def restore(self, snap: Any) -> None:
        """Return to a snapshot (it can be restored again)."""
        ...

    def discard(self, snap: Any) -> None:
        """Free a snapshot."""
        ...

    def close(self) -> None:
        """Disconnect the world."""
        ...

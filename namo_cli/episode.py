"""One NAMO episode: start and goal drawn from the scene's regions, then plan, follow,
detect, decide and act until the goal is reached or the episode fails (paper Fig. 1).

Total time = execution time (simulated) + planning time (wall clock of the planning
code, :class:`~namo_cli.timing.PlanningClock`). The record keeps every decision with
the estimates it was made on, the planning-time breakdown and the trajectory.

The loop lives in :class:`EpisodeRunner`, written once against the
:class:`~namo_cli.platforms.base.Platform` contract: the tier (simple or realistic) is
the platform injected into it, chosen by name from :mod:`namo_cli.platforms.tiers`.
Its state (platform snapshot + the robot's belief, clock and record) can be saved and
restored: the ``oracle`` strategy runs both options of a decision to completion in
copies and keeps the faster.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.decision import Decision, Detection
from namo_cli.failures import Failure, failure_of_follow
from namo_cli.geometry.astar import GridPath
from namo_cli.geometry.social import social_cost_map
from namo_cli.params import Params
from namo_cli.people.density import DensityEstimate, expected_delay_s
from namo_cli.people.pedestrians import Pedestrians, attach_pedestrians, people_rng
from namo_cli.platforms.base import Platform
from namo_cli.platforms.tiers import tier_spec
from namo_cli.removal.types import PULL_CLEARANCE_M, RemovalOutcome
from namo_cli.scenes.raster import SceneGrid, rasterize_scene
from namo_cli.scenes.scenarios import draw_start_goal, episode_rng
from namo_cli.scenes.scene import Scene
from namo_cli.sim.lidar import LidarScan, detect_boxes
from namo_cli.sim.world import World
from namo_cli.stock.known_space import KnownSpaceSearch, StockWatch, unseen_parts
from namo_cli.stock.proposers import StockProposer
from namo_cli.strategies import (
    DEAD_END_PART,
    Strategy,
    StrategyContext,
    propose_dead_end_stock,
)
from namo_cli.timing import PlanningClock

#: Decisions per episode after which it fails (a strategy that keeps re-deciding).
MAX_DECISIONS = 12
#: Seconds between trajectory samples in the record [s].
TRAJECTORY_PERIOD_S = 0.2
#: A removed box whose real resting place makes the way this much longer than its stock
#: pose would have [m] still blocks it: it is decided about again (where the platform's
#: recovery allows).
IN_THE_WAY_M = 2.0


@dataclass
class EpisodeRecord:
    """Everything one episode measured (one row of ``episodes.parquet``).

    Times are seconds: ``execution_s`` simulated, ``planning_s`` wall clock,
    ``total_s`` their sum (NaN when the episode failed). ``trajectory_xy_m`` is the
    robot's true path, ``(N, 2)``, sampled every :data:`TRAJECTORY_PERIOD_S` of simulated
    time (at ``trajectory_t_s``; ``box_trajectories`` has every box's ``[t, x, y, yaw]``
    at the same samples, ``paths`` the path being followed from each time on: what an
    animation needs; ``people_tracks`` has the pedestrians' ``t_s`` and ``xy_m``
    ``(T, P, 2)`` at the same samples when people walk). ``extra`` holds the recovery
    counts (re-plans, load attempts, slips), the goal error and what only the platform
    measures (contacts, localisation error).
    """

    scene: str
    strategy: str
    seed: int
    success: bool = False
    failure_reason: str = ""
    failure_detail: str = ""
    total_s: float = math.nan
    planning_s: float = 0.0
    execution_s: float = 0.0
    planning_breakdown_s: dict[str, float] = field(default_factory=dict)
    decisions: list[dict[str, Any]] = field(default_factory=list)
    removals: list[dict[str, Any]] = field(default_factory=list)
    start_xy_m: tuple[float, float] = (math.nan, math.nan)
    goal_xy_m: tuple[float, float] = (math.nan, math.nan)
    initial_path_m: float = math.nan
    initial_path_xy_m: list[list[float]] = field(default_factory=list)
    path_length_m: float = 0.0
    boxes_initial: dict[str, list[float]] = field(default_factory=dict)
    boxes_final: dict[str, list[float]] = field(default_factory=dict)
    trajectory_xy_m: list[list[float]] = field(default_factory=list)
    trajectory_t_s: list[float] = field(default_factory=list)
    box_trajectories: dict[str, list[list[float]]] = field(default_factory=dict)
    paths: list[dict[str, Any]] = field(default_factory=list)
    wall_s: float = 0.0
    tier: str = "simple"
    extra: dict[str, Any] = field(default_factory=dict)
    people_tracks: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data."""
        return asdict(self)


@dataclass
class _State:
    """The copyable part of an episode (the platform is saved separately)."""

    belief: Belief
    clock: PlanningClock
    record: EpisodeRecord
    path: GridPath | None
    trajectory: list[list[float]]
    next_sample_t: float
    done: bool = False
    times: list[float] = field(default_factory=list)
    box_tracks: dict[str, list[list[float]]] = field(default_factory=dict)
    paths: list[dict[str, Any]] = field(default_factory=list)
    excluded_stock: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    density: DensityEstimate | None = None  # people seen so far (only when people walk)
    people_t: list[float] = field(default_factory=list)
    people_xy: list[list[list[float]]] = field(default_factory=list)
    bypassed: set[str] = field(default_factory=set)  # boxes avoided by a detour decision


class EpisodeRunner:
    """Runs one episode, decision by decision, on any platform.

    ``run()`` plays the whole episode with ``strategy``. For branching (the oracle),
    ``advance()`` runs until the next decision and returns its :class:`Detection` (or
    ``None`` when the episode ended); ``apply(decision)`` executes one; ``snapshot()``
    and ``restore()`` save and restore everything.
    """

    def __init__(
        self,
        scene: Scene,
        strategy_name: str,
        seed: int,
        platform: Platform,
        proposer: StockProposer,
        grid: SceneGrid,
        social_cost: np.ndarray,
        start: tuple[float, float],
        goal: tuple[float, float],
        tier: str = "simple",
    ) -> None:
        """Set up the episode on ``platform`` and plan the first path."""
        self.scene = scene
        self.platform = platform
        self.params = platform.params
        self.grid = grid
        self.spec = grid.spec
        self.goal = goal
        self.wall0 = time.perf_counter()
        radius = self.params.robot.radius_m
        record = EpisodeRecord(scene=scene.name, strategy=strategy_name, seed=seed, tier=tier)
        record.start_xy_m, record.goal_xy_m = start, goal
        record.boxes_initial = {b.name: [b.x_m, b.y_m, b.yaw_rad] for b in scene.boxes}
        record.extra.update({"replans": [], "slips": 0, "load_attempts": 0, "load_failures": 0})
        belief = Belief(self.spec, grid.static, radius, platform.planning_margin_m)
        belief.static_distance_m()  # part of loading the known map, not of a plan
        self.s = _State(belief, PlanningClock(), record, None, [], 0.0)
        if isinstance(platform.world.companion, Pedestrians):
            self.s.density = DensityEstimate()
        self.proposer = proposer
        self.social_cost = social_cost
        self._last_scan: LidarScan | None = None
        self._blocking: str | None = None
        # The removal plans made while deciding (by box and stock centre): nothing moves
        # between a decision and its removal, so the removal executes the one its
        # acceptance test planned.
        self._decision_plans: dict[tuple[str, float, float], Any] = {}
        self._sample(self.world)
        with self.s.clock.measure("global_path"):
            self.s.path = self.s.belief.plan(platform.localise(start), goal)
        if self.s.path is None:
            self._finish(False, Failure.NO_PATH_TO_GOAL)
        else:
            record.initial_path_m = self.s.path.length_m
            record.initial_path_xy_m = self.spec.cells_to_world(self.s.path.cells).round(4).tolist()

    # ------------------------------------------------------------------ state

    @property
    def world(self) -> World:
        return self.platform.world

    @property
    def record(self) -> EpisodeRecord:
        return self.s.record

    @property
    def context(self) -> StrategyContext:
        """The strategies' view: the robot's map with the platform's decision margin.

        A stock pose is proposed (and a detour planned) with that much more clearance than
        the robot re-plans with afterwards: a box put down a few cm off, or estimated a
        few cm off, still leaves the path it was moved for open.
        """
        p, belief = self.params, self.s.belief
        extra = self.platform.decision_margin_m
        if extra:
            belief = dataclasses.replace(belief, margin_m=belief.margin_m + extra)
        own, clock, platform = self.s.belief, self.s.clock, self.platform

        plans: dict[tuple[str, float, float], Any] = {}
        self._decision_plans = plans

        def plan_removal(box: KnownBox, stock_xy: tuple[float, float]) -> Any:
            # On the robot's own map, as the removal will be executed (see _remove); once
            # per pose (the known-space search plans the pose it accepts, `ours` again).
            key = _plan_key(box.name, stock_xy)
            if key not in plans:
                plans[key] = platform.plan_removal(
                    own, own.boxes[box.name], stock_xy, clock, self.goal
                )
            return plans[key]

        known_space = None
        if p.stock.known_space:
            known_space = KnownSpaceSearch.for_proposer(
                self.proposer, p.stock.unseen_occupied_p, p.stock.unseen_revisit_s, PULL_CLEARANCE_M
            )
        return StrategyContext(
            belief,
            clock,
            self.proposer,
            self.social_cost,
            p.robot.speed_mps,
            p.robot.radius_m,
            planning_belief=own,
            traverse_s=lambda path, yaw_rad=None: platform.traverse_s(
                path.length_m, self.spec.cells_to_world(path.cells), yaw_rad
            ),
            plan_removal=plan_removal,
            known_space=known_space,
            excluded_stock={n: tuple(xy) for n, xy in self.s.excluded_stock.items()},
            scan=self._last_scan,
            people_delay_s=self._people_delay(),
            pulled_open=p.stock.in_view_test == "pulled_open",
            dead_end_window_px=p.stock.dead_end_window_px,
        )

    def _people_delay(self) -> Any:
        """Expected delay [s] of a distance [m] among the people seen so far, or None."""
        if self.s.density is None:
            return None
        rho, k = self.s.density.per_m2, self.params.people.delay_k_s_m
        return lambda length_m: expected_delay_s(length_m, rho, k)

    def snapshot(self) -> tuple[Any, _State]:
        """Save platform and episode state; pair with :meth:`restore`."""
        return self.platform.snapshot(), copy.deepcopy(self.s)

    def restore(self, snap: tuple[Any, _State]) -> None:
        """Return to a snapshot (it can be restored again)."""
        platform_state, state = snap
        self.platform.restore(platform_state)
        self.s = copy.deepcopy(state)

    def discard(self, snap: tuple[Any, _State]) -> None:
        """Free a snapshot's saved world."""
        self.platform.discard(snap[0])

    def _sample(self, world: World) -> None:
        if world.time_s + 1e-9 >= self.s.next_sample_t:
            x, y, _ = world.robot.pose()  # type: ignore[union-attr]
            t = round(world.time_s, 4)
            self.s.trajectory.append([round(x, 4), round(y, 4)])
            self.s.times.append(t)
            for name in world.box_ids:
                bx, by, byaw = world.box_pose(name)
                track = self.s.box_tracks.setdefault(name, [])
                track.append([t, round(bx, 4), round(by, 4), round(byaw, 4)])
            if isinstance(world.companion, Pedestrians):
                self.s.people_t.append(t)
                self.s.people_xy.append(world.companion.crowd.positions.round(3).tolist())
            self.s.next_sample_t = world.time_s + TRAJECTORY_PERIOD_S

    # ------------------------------------------------------------------ the loop

    def run(self, strategy: Strategy) -> EpisodeRecord:
        """Play the episode to its end with ``strategy``."""
        while True:
            detection = self.advance()
            if detection is None:
                return self.record
            self.apply(detection, strategy.decide(detection, self.context))

    def advance(self) -> Detection | None:
        """Follow the current path until a box blocks it; return that detection.

        A robot stuck on the way re-plans from where it is, as often as the platform's
        recovery allows. Returns ``None`` when the episode has ended (goal reached or
        failed).
        """
        while True:
            if self.s.done:
                return None
            reason = self._follow()
            if reason == "reached":
                self._finish(True, None)
                return None
            if reason == "monitor":
                if len(self.record.decisions) >= MAX_DECISIONS:
                    self._finish(False, Failure.TOO_MANY_DECISIONS)
                    return None
                return self._detection()
            replans = self.record.extra["replans"]
            if reason != "stuck" or len(replans) >= self.platform.recovery.max_replans:
                self._finish(False, failure_of_follow(reason), reason)
                return None
            x, y, _ = self.platform.pose()
            replans.append({"t_s": round(self.world.time_s, 3), "robot_xy_m": [x, y]})
            with self.s.clock.measure("global_path"):
                self.s.path = self.s.belief.plan((x, y), self.goal)
            if self.s.path is None:
                self._finish(False, Failure.STUCK_NO_PATH)
                return None

    def _follow(self) -> str:
        platform, spec, belief = self.platform, self.spec, self.s.belief
        assert self.s.path is not None
        path_xy = spec.cells_to_world(self.s.path.cells)
        path_xy[-1] = self.goal
        cells = self.s.path.cells
        # The path in force from now on, thinned to every 4th cell (for pictures).
        self.s.paths.append(
            {"t_s": round(self.world.time_s, 4), "xy_m": path_xy[::4].round(3).tolist()}
        )

        def monitor(w: World) -> bool:
            self._sample(w)
            pose, sc = platform.observe()
            self._note_boxes(sc, w)
            if self.s.density is not None:
                self.s.density.update(sc)
            # Is a box not yet decided about on the part of the path still ahead?
            here = np.array(spec.world_to_cell(pose[0], pose[1]))
            k = int(np.argmin(np.abs(cells - here).sum(axis=1)))
            for name in belief.undecided():
                if belief.path_blocked_by(name, cells[k:]):
                    self._last_scan, self._blocking = sc, name
                    return True
            return False

        return platform.follow(
            path_xy, monitor, self.params.sim.episode_budget_s - self.world.time_s
        )

    def _note_boxes(self, sc: LidarScan, w: World) -> None:
        """Put every box the scan detects, and the robot does not know yet, in its map."""
        belief = self.s.belief
        for name in detect_boxes(sc, w, self.params.sensing):
            if name not in belief.boxes and name != _held_name(w):
                bx = self.scene.box(name)
                belief.boxes[name] = KnownBox(
                    name, self.platform.box_estimate(name), (bx.size_x_m, bx.size_y_m)
                )

    def _detection(self) -> Detection:
        name, sc = self._blocking, self._last_scan
        assert name is not None and sc is not None
        belief = self.s.belief
        x, y, yaw = self.platform.pose()
        with self.s.clock.measure("global_path"):
            through = belief.plan((x, y), self.goal)
            visible = self.platform.visible_area(belief, name, sc)
        path = through if through is not None else self.s.path
        assert path is not None
        return Detection(belief.boxes[name], (x, y), self.goal, path, visible, yaw)

    def apply(self, detection: Detection, decision: Decision) -> None:
        """Execute ``decision`` for ``detection`` and record it."""
        s, world = self.s, self.world
        name = detection.box.name
        x, y = detection.robot_xy_m
        entry: dict[str, Any] = {
            "box": name,
            "t_s": world.time_s,
            "robot_xy_m": [x, y],
            "action": decision.action,
            "reason": decision.reason,
            "bypass_time_s": decision.bypass_time_s,
            "removal_time_s": decision.removal_time_s,
            "stock_xy_m": None
            if decision.stock is None
            else [decision.stock.x_m, decision.stock.y_m],
        }
        if decision.parts:
            entry["estimate_parts"] = dict(decision.parts)
        if decision.stock is not None and decision.stock.unseen is not None:
            entry["stock_unseen"] = asdict(decision.stock.unseen)
        s.record.decisions.append(entry)
        if decision.action == "fail":
            if decision.failure is Failure.NO_DETOUR_NO_STOCK:
                if self._reconsider_bypassed(name, detection.robot_xy_m, entry):
                    return
                # Nothing to take back: the box must go farther than the proposer looks.
                stock = propose_dead_end_stock(detection, self.context)
                if stock is not None:
                    entry["fallback"] = "dead end: a stock pose farther away"
                    parts = {**unseen_parts(stock), DEAD_END_PART: 1.0}
                    farther = Decision(
                        "remove", "dead end: removal farther", stock=stock, parts=parts
                    )
                    self.apply(detection, farther)
                    return
            self._finish(False, decision.failure or Failure.NO_DETOUR_NO_STOCK, decision.reason)
            return
        if decision.action == "bypass":
            assert decision.detour is not None
            s.belief.avoid.add(name)
            s.bypassed.add(name)
            s.path = decision.detour
            return
        assert decision.stock is not None
        self._remove(detection, decision, entry)

    def _remove(self, detection: Detection, decision: Decision, entry: dict[str, Any]) -> None:
        """Plan and execute a decided removal; recover from what went wrong as the
        platform's recovery allows."""
        s, world, params, platform = self.s, self.world, self.params, self.platform
        name = detection.box.name
        assert decision.stock is not None
        box = s.belief.boxes[name]
        stock_xy = (decision.stock.x_m, decision.stock.y_m)
        # The plan made while deciding (nothing has moved since), or a new one.
        planned = (
            decision.plan
            or self._decision_plans.get(_plan_key(name, stock_xy))
            or platform.plan_removal(s.belief, box, stock_xy, s.clock, self.goal)
        )
        unseen = decision.stock.unseen is not None
        if isinstance(planned, str):
            # Reported, never hidden: the removal cannot be planned; detour instead (or,
            # to a pose out of view, decide again without it).
            entry["removal_failure"] = planned
            if unseen:
                self._revisit(name, stock_xy, f"stock pose unreachable: {planned}", entry)
            else:
                self._fall_back(name, detection.robot_xy_m, planned, entry)
            return
        if unseen:
            approached = self._approach_unseen(box, stock_xy, planned, entry)
            if approached is None:
                return
            planned = approached
        outcome = platform.execute_removal(
            s.belief,
            box,
            stock_xy,
            planned,
            s.clock,
            params.sim.episode_budget_s - world.time_s,
            self._sample,
            self.goal,
        )
        self._record_removal(name, stock_xy, planned, outcome)
        size = box.size_m
        rx, ry, _ = platform.pose()
        recovery = platform.recovery
        if outcome.success:
            seen = KnownBox(name, platform.look_at_box(name, outcome), size)
            s.belief.boxes[name] = seen
            s.belief.avoid.add(name)
            at_stock = s.belief.with_box(KnownBox(name, (*stock_xy, seen.pose[2]), size))
            with s.clock.measure("global_path"):
                s.path = s.belief.plan((rx, ry), self.goal)
                if recovery.redecide_misplaced:
                    expected = at_stock.plan((rx, ry), self.goal)
            if not recovery.redecide_misplaced:
                # For the record only, not the robot's thinking: outside the clock.
                expected = at_stock.plan((rx, ry), self.goal)
            misplaced = recovery.redecide_misplaced and (
                s.path is None
                or (expected is not None and s.path.length_m > expected.length_m + IN_THE_WAY_M)
            )
            self._record_rest(s.path, expected, entry, misplaced)
            if misplaced:
                # Put down where it still blocks the way it was moved for (a few cm off
                # its stock pose): undecided again, to be detected and decided anew.
                s.belief.avoid.discard(name)
                entry["outcome"] = "put down in the way: re-detected, to be decided again"
                with s.clock.measure("global_path"):
                    s.path = s.belief.plan((rx, ry), self.goal)
            if s.path is None:
                self._finish(False, Failure.NO_PATH_AFTER_REMOVAL)
            return
        if not recovery.recover_failed_removal:
            s.belief.boxes[name] = KnownBox(name, outcome.box_final, size)
            s.belief.avoid.add(name)
            self._finish(False, Failure.REMOVAL_FAILED, outcome.reason)
            return
        if outcome.reason == "budget" or world.time_s >= params.sim.episode_budget_s:
            self._finish(False, Failure.BUDGET, outcome.reason)
            return
        if outcome.loaded:
            # The box moved (it slipped, or was let go after a stuck pull): re-detect it
            # where it lies; it is undecided again, and its strategy decides anew when it
            # blocks the path.
            s.belief.boxes[name] = KnownBox(name, platform.look_at_box(name, outcome), size)
            s.belief.avoid.discard(name)
            entry["outcome"] = f"{outcome.reason}: re-detected, to be decided again"
            with s.clock.measure("global_path"):
                s.path = s.belief.plan((rx, ry), self.goal)
            if s.path is None:
                self._finish(False, Failure.REMOVAL_FAILED_NO_PATH, outcome.reason)
            return
        entry["removal_failure"] = outcome.reason
        self._fall_back(name, (rx, ry), outcome.reason, entry)

    def _approach_unseen(
        self, box: KnownBox, stock_xy: tuple[float, float], planned: Any, entry: dict[str, Any]
    ) -> Any:
        """Walk to the grasp of a removal to a stock pose out of view, scanning; the plan
        from there, or None when the pose was revisited away (or the episode ended).

        The robot stops as soon as the pose, or the pull's way to it, is seen taken
        (:class:`~namo_cli.stock.known_space.StockWatch`: a revisit); at the grasp it
        plans the removal again from where it stands (unreachable, or the new pull's way
        seen taken: a revisit).
        """
        s, platform, name = self.s, self.platform, box.name
        watch = StockWatch(s.belief, box, stock_xy, planned.pull.box_poses, PULL_CLEARANCE_M)
        seen: list[str] = []
        last: list[LidarScan] = []

        def look(w: World) -> bool:
            _, sc = platform.observe()
            last[:] = [sc]
            self._note_boxes(sc, w)
            taken = watch.taken_by(sc)
            if taken is not None:
                seen.append(taken)
            return taken is not None

        def monitor(w: World) -> bool:
            self._sample(w)
            return look(w)

        if not look(self.world):
            reason = platform.follow(
                planned.nav_xy, monitor, self.params.sim.episode_budget_s - self.world.time_s
            )
            if reason == "budget":
                self._finish(False, Failure.BUDGET, "approach to an unseen stock pose")
                return None
            look(self.world)
        if not seen:
            planned = platform.plan_removal(
                s.belief, s.belief.boxes[name], stock_xy, s.clock, self.goal
            )
            if isinstance(planned, str):
                entry["removal_failure"] = planned
                self._revisit(name, stock_xy, f"stock pose unreachable: {planned}", entry)
                return None
            # The pull planned from the grasp may sweep elsewhere: watch its way too.
            again = StockWatch(s.belief, box, stock_xy, planned.pull.box_poses, PULL_CLEARANCE_M)
            taken = again.taken_by(last[0])
            if taken is None:
                return planned
            seen.append(taken)
        self._revisit(name, stock_xy, f"stock pose taken: {seen[0]} on it or its way", entry)
        return None

    def _revisit(
        self, name: str, stock_xy: tuple[float, float], why: str, entry: dict[str, Any]
    ) -> None:
        """Give up a stock pose out of view: box ``name`` is undecided again (detected and
        decided anew from here), and no proposal for it comes near that pose again."""
        s = self.s
        s.excluded_stock.setdefault(name, []).append(stock_xy)
        s.belief.avoid.discard(name)
        entry["revisit"] = why
        x, y, _ = self.platform.pose()
        with s.clock.measure("global_path"):
            s.path = s.belief.plan((x, y), self.goal)
        if s.path is None:
            self._finish(False, Failure.STUCK_NO_PATH, why)

    def _record_removal(
        self, name: str, stock_xy: tuple[float, float], planned: Any, outcome: RemovalOutcome
    ) -> None:
        extra = self.record.extra
        extra["load_attempts"] += len(outcome.attempts)
        extra["load_failures"] += sum(1 for a in outcome.attempts if a.get("result") != "ok")
        extra["slips"] += int(outcome.slipped)
        fx, fy = outcome.box_final[:2]
        self.record.removals.append(
            {
                "box": name,
                "success": outcome.success,
                "reason": outcome.reason,
                "execution_s": outcome.execution_s,
                "actions": outcome.actions,
                "task_plan": list(outcome.task_plan),
                "stock_xy_m": list(stock_xy),
                "box_final": list(outcome.box_final),
                # Where physics left the box against where it was to go [m] (a box
                # pulled out of a doorway can catch on the jamb).
                "stock_error_m": math.hypot(fx - stock_xy[0], fy - stock_xy[1]),
                "pull_length_m": planned.pull.length_m,
                "pull_end_xy_m": [float(v) for v in planned.pull.robot_poses[-1][:2]],
                "robot_after_xy_m": list(self.platform.pose()[:2]),
                # The clearance the pull kept from obstacles [m]: 0 for a flush pull.
                "pull_clearance_m": planned.pull_clearance_m,
                "attempts": outcome.attempts,
                "slipped": outcome.slipped,
            }
        )

    def _record_rest(
        self,
        path: GridPath | None,
        at_stock: GridPath | None,
        entry: dict[str, Any],
        redecided: bool,
    ) -> None:
        """The rest of the way after a removal, beside what it should have been (issue
        13: a box set down against a jamb re-blocks the passage it cleared).

        ``rest_path_m`` is planned from where the robot stands with the box where it
        lies; ``rest_path_at_stock_m`` from there with the box exactly at its stock pose;
        ``rest_predicted_m`` is the decision's own rest (from the predicted drop-off),
        when it estimated one. ``None`` where no path exists.
        """
        predicted = (entry.get("estimate_parts") or {}).get("rest_length_m")
        self.record.removals[-1].update(
            rest_path_m=None if path is None else path.length_m,
            rest_path_at_stock_m=None if at_stock is None else at_stock.length_m,
            rest_predicted_m=predicted,
            rest_redecided=redecided,
        )

    def _fall_back(
        self, name: str, xy: tuple[float, float], reason: str, entry: dict[str, Any]
    ) -> None:
        """The removal failed before the box moved: detour round it, or fail with the reason."""
        s = self.s
        s.belief.avoid.add(name)
        with s.clock.measure("detour"):
            s.path = s.belief.plan(xy, self.goal)
        if s.path is not None:
            s.bypassed.add(name)
            entry["fallback"] = "bypass"
        elif not self._reconsider_bypassed(name, xy, entry):
            self._finish(False, Failure.REMOVAL_UNPLANNED_NO_DETOUR, reason)

    def _reconsider_bypassed(
        self, name: str, xy: tuple[float, float], entry: dict[str, Any]
    ) -> bool:
        """A dead end at box ``name`` (no detour, and it cannot be moved): take back the
        earlier bypass decisions and re-plan with ``name`` an obstacle. The boxes taken
        back are undecided again, so the robot meets them on the new path and decides
        anew, knowing the dead end (a detour into it no longer exists).

        Returns:
            Whether a path to the goal exists that way (else nothing changes).
        """
        s = self.s
        released = s.bypassed - {name}
        if not released:
            return False
        s.belief.avoid -= released
        s.belief.avoid.add(name)
        with s.clock.measure("detour"):
            path = s.belief.plan(xy, self.goal)
        if path is None:
            s.belief.avoid |= released
            return False
        s.bypassed -= released
        s.path = path
        entry["fallback"] = (
            "dead end: bypass decisions taken back (" + ", ".join(sorted(released)) + ")"
        )
        return True

    def _finish(self, success: bool, failure: Failure | None, detail: str = "") -> None:
        s, world = self.s, self.world
        self._sample(world)
        record = s.record
        record.success = success
        record.failure_reason = "" if failure is None else failure.value
        record.failure_detail = detail
        record.execution_s = world.time_s
        record.planning_s = s.clock.total_s
        record.planning_breakdown_s = dict(s.clock.components)
        record.total_s = record.execution_s + record.planning_s if success else math.nan
        pts = np.asarray(s.trajectory, dtype=float)
        record.path_length_m = (
            float(np.hypot(*np.diff(pts, axis=0).T).sum()) if len(pts) > 1 else 0.0
        )
        record.trajectory_xy_m = s.trajectory
        record.trajectory_t_s = s.times
        record.box_trajectories = s.box_tracks
        if s.people_t:
            record.people_tracks = {"t_s": s.people_t, "xy_m": s.people_xy}
        record.paths = s.paths
        record.boxes_final = {n: list(world.box_pose(n)) for n in world.box_ids}
        record.wall_s = time.perf_counter() - self.wall0
        x, y, _ = world.robot.pose()  # type: ignore[union-attr]
        record.extra.update(self.platform.metrics())
        if self.params.people.level != "none":
            people = world.companion
            record.extra.update(
                people.metrics() if isinstance(people, Pedestrians) else Pedestrians.no_one()
            )
            record.extra["people_held_s"] = world.held_s
            if s.density is not None:
                record.extra["people_seen_per_m2"] = s.density.per_m2
        record.extra["goal_error_m"] = math.hypot(x - self.goal[0], y - self.goal[1])
        record.extra["n_replans"] = len(record.extra["replans"])
        s.done = True


def _held_name(world: World) -> str | None:
    held = world.robot.holding if world.robot is not None else None
    return None if held is None else world.box_name(held)


def _plan_key(box: str, stock_xy_m: tuple[float, float]) -> tuple[str, float, float]:
    """The key of a removal plan made while deciding: the box and its stock centre."""
    return (box, float(stock_xy_m[0]), float(stock_xy_m[1]))


def run_episode(
    scene: Scene,
    strategy: Strategy,
    seed: int,
    params: Params,
    proposer: StockProposer,
    *,
    social_cost: np.ndarray | None = None,
    gui: bool = False,
    tier: str = "simple",
) -> EpisodeRecord:
    """Run one episode and return its record.

    Args:
        scene: The scene (validated).
        strategy: What to do at each detection (a strategy with a ``play(runner)``
            method, such as the oracle, drives the runner itself).
        seed: Seed of the start/goal draw (and of the platform's noise).
        params: Parameters (robot, sensing, sim, stock); the tier's platform replaces
            what its base differs in.
        proposer: The stock-region proposer the strategy uses.
        social_cost: The scene's social cost map ``(H, W)``; computed when None (it is
            prior knowledge of the static map, so it is not charged as planning time).
        gui: Watch in a pybullet GUI where a display exists.
        tier: A registered tier (:data:`namo_cli.platforms.tiers.TIERS`).

    Raises:
        NamoInputError: Unknown tier.
        RuntimeError: A strategy's ``play`` returned before the episode ended.
    """
    spec = tier_spec(tier)
    params = spec.effective_params(params)
    res = params.grid.resolution_m
    grid = rasterize_scene(scene, res)
    if social_cost is None:
        social_cost = social_cost_map(grid.static, res, params.social)
    clearance = spec.start_clearance(params)
    start, goal = draw_start_goal(scene, grid, clearance, episode_rng(scene.name, seed))
    with spec.build(scene, params, start, seed, gui) as platform:
        if params.people.level != "none":
            attach_pedestrians(
                platform.world, scene, grid, params.people, params.robot.radius_m,
                params.robot.accel_mps2, start, people_rng(scene.name, seed),
            )  # fmt: skip
        runner = EpisodeRunner(
            scene, strategy.name, seed, platform, proposer, grid, social_cost, start, goal, tier
        )
        play = getattr(strategy, "play", None)
        record = play(runner) if play is not None else runner.run(strategy)
    if not (record.success or record.failure_reason):
        # A strategy that drives the runner itself (play) must play to the end; an
        # unfinished record would count as a failure with no reason.
        raise RuntimeError(f"strategy {strategy.name!r} returned before its episode ended")
    return record


def warm_up(params: Params, *, removal: bool = True) -> None:
    """Load the compiled planners once (numba caches, the PDDL domain).

    The first call of a numba function loads (or compiles) its machine code; charging
    that one-off cost to the first episode's planning time would be dishonest about
    what a running robot pays per decision, so workers call this before timing.
    """
    from namo_cli.geometry.astar import shortest_path
    from namo_cli.geometry.grid import GridSpec
    from namo_cli.geometry.pathmap import dilated_path
    from namo_cli.planning.motion import plan_pull
    from namo_cli.planning.task import plan_removal

    spec = GridSpec((48, 48), params.grid.resolution_m)
    free = np.ones(spec.shape, dtype=bool)
    path = shortest_path(free, (2, 2), (40, 40), spec.resolution_m)
    assert path is not None
    dilated_path(spec, path.cells, params.robot.radius_m)
    from namo_cli.geometry.visibility import visibility_from_ranges

    visibility_from_ranges(np.full(8, 0.5), np.linspace(0, 6, 8), 0.6, 0.6, spec)
    if not removal:
        return  # a strategy that never removes a box never plans a pull or a task
    plan_pull(
        ~free, spec, (0.3, 0.6), 0.0, (0.6, 0.6, 0.0), (0.2, 0.2), (0.6, 0.9), 0.1, window_m=1.0
    )
    plan_removal(["box"])

"""One NAMO episode: start and goal drawn from the scene's regions, then plan, follow,
detect, decide and act until the goal is reached or the episode fails (paper Fig. 1).

Total time = execution time (simulated) + planning time (wall clock of the planning
code, :class:`~namo_cli.timing.PlanningClock`). The record keeps every decision with
the estimates it was made on, the planning-time breakdown and the trajectory.

The loop lives in :class:`EpisodeRunner`, whose state (world snapshot + the robot's
belief, clock and record) can be saved and restored: the ``oracle`` strategy runs both
options of a decision to completion in copies and keeps the faster.
"""

from __future__ import annotations

import copy
import math
import time
import zlib
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.errors import NamoInputError, SceneError
from namo_cli.geometry.astar import GridPath
from namo_cli.geometry.inflate import inflate
from namo_cli.geometry.social import social_cost_map
from namo_cli.geometry.visibility import visibility_from_ranges
from namo_cli.interaction import execute_removal, plan_box_removal
from namo_cli.params import Params
from namo_cli.scenes.raster import SceneGrid, rasterize_scene
from namo_cli.scenes.scene import Scene
from namo_cli.sim.follower import follow_path
from namo_cli.sim.lidar import LidarScan, detect_boxes, scan
from namo_cli.sim.world import World
from namo_cli.stock.proposers import StockProposer
from namo_cli.strategies import Decision, Detection, Strategy, StrategyContext
from namo_cli.timing import PlanningClock

#: Decisions per episode after which it fails (a strategy that keeps re-deciding).
MAX_DECISIONS = 12
#: Seconds between trajectory samples in the record [s].
TRAJECTORY_PERIOD_S = 0.2


@dataclass
class EpisodeRecord:
    """Everything one episode measured (one row of ``episodes.parquet``).

    Times are seconds: ``execution_s`` simulated, ``planning_s`` wall clock,
    ``total_s`` their sum (NaN when the episode failed). ``trajectory_xy_m`` is the
    robot's path, ``(N, 2)``, sampled every :data:`TRAJECTORY_PERIOD_S` of simulated time.
    ``realistic`` holds what only the realistic tier measures (collisions, load attempts,
    slips, localisation error; :mod:`namo_cli.realistic.episode`); empty in the simple tier.
    """

    scene: str
    strategy: str
    seed: int
    success: bool = False
    failure_reason: str = ""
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
    wall_s: float = 0.0
    tier: str = "simple"
    realistic: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data."""
        return asdict(self)


def episode_rng(scene_name: str, seed: int) -> np.random.Generator:
    """The generator of an episode's start/goal draw: a stable function of scene and seed."""
    return np.random.default_rng([seed, zlib.crc32(scene_name.encode())])


def draw_start_goal(
    scene: Scene, grid: SceneGrid, clearance_m: float, rng: np.random.Generator
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Uniform start and goal cells in the regions, ``clearance_m`` from walls and boxes.

    Raises:
        SceneError: A region has no such cell.
    """
    blocked = inflate(grid.static | grid.boxes_union, clearance_m, grid.spec.resolution_m)
    out = []
    for label, region in (("start", grid.start_region), ("goal", grid.goal_region)):
        rows, cols = np.nonzero(region & ~blocked)
        if rows.size == 0:
            raise SceneError(
                f"scene '{scene.name}': no {label} pose with {clearance_m} m clearance"
            )
        k = int(rng.integers(rows.size))
        out.append(grid.spec.cell_to_world(int(rows[k]), int(cols[k])))
    return out[0], out[1]


@dataclass
class _State:
    """The copyable part of an episode (the world is saved separately)."""

    belief: Belief
    clock: PlanningClock
    record: EpisodeRecord
    path: GridPath | None
    trajectory: list[list[float]]
    next_sample_t: float
    done: bool = False


class EpisodeRunner:
    """Runs one episode, decision by decision.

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
        params: Params,
        proposer: StockProposer,
        world: World,
        grid: SceneGrid,
        social_cost: np.ndarray,
        start: tuple[float, float],
        goal: tuple[float, float],
        *,
        margin_m: float = Belief.margin_m,
    ) -> None:
        """Set up the episode and plan the first path (``margin_m``: the belief's
        planning clearance beyond the radius [m])."""
        self.scene = scene
        self.params = params
        self.world = world
        self.grid = grid
        self.spec = grid.spec
        self.goal = goal
        self.wall0 = time.perf_counter()
        radius = params.robot.radius_m
        record = EpisodeRecord(scene=scene.name, strategy=strategy_name, seed=seed)
        record.start_xy_m, record.goal_xy_m = start, goal
        record.boxes_initial = {b.name: [b.x_m, b.y_m, b.yaw_rad] for b in scene.boxes}
        self.s = _State(
            Belief(self.spec, grid.static, radius, margin_m), PlanningClock(), record, None, [], 0.0
        )
        self.proposer = proposer
        self.social_cost = social_cost
        self._last_scan: LidarScan | None = None
        self._blocking: str | None = None
        self._sample(world)
        with self.s.clock.measure("global_path"):
            self.s.path = self.s.belief.plan(self._localised(start), goal)
        if self.s.path is None:
            self._finish(False, "no_path_to_goal")
        else:
            record.initial_path_m = self.s.path.length_m
            record.initial_path_xy_m = self.spec.cells_to_world(self.s.path.cells).round(4).tolist()

    # ------------------------------------------------------------------ state

    @property
    def record(self) -> EpisodeRecord:
        return self.s.record

    @property
    def context(self) -> StrategyContext:
        p = self.params
        return StrategyContext(
            self.s.belief,
            self.s.clock,
            self.proposer,
            self.social_cost,
            p.robot.speed_mps,
            p.robot.radius_m,
        )

    def snapshot(self) -> tuple[int, _State]:
        """Save world and episode state; pair with :meth:`restore`."""
        return self.world.save_state(), copy.deepcopy(self.s)

    def restore(self, snap: tuple[int, _State]) -> None:
        """Return to a snapshot (it can be restored again)."""
        world_state, state = snap
        self.world.restore_state(world_state)
        self.s = copy.deepcopy(state)

    def _localised(self, xy: tuple[float, float]) -> tuple[float, float]:
        """Where the robot believes a true position is: exact here, noisy in the realistic tier."""
        return xy

    def _pose(self) -> tuple[float, float, float]:
        """The robot's pose as it knows it: the true one here, estimated in the realistic tier."""
        return self.world.robot.pose()  # type: ignore[union-attr]

    def _sample(self, world: World) -> None:
        if world.time_s + 1e-9 >= self.s.next_sample_t:
            x, y, _ = world.robot.pose()  # type: ignore[union-attr]
            self.s.trajectory.append([round(x, 4), round(y, 4)])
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

        Returns ``None`` when the episode has ended (goal reached or failed).
        """
        if self.s.done:
            return None
        world, robot, spec, belief = self.world, self.world.robot, self.spec, self.s.belief
        assert robot is not None and self.s.path is not None
        path_xy = spec.cells_to_world(self.s.path.cells)
        path_xy[-1] = self.goal
        cells = self.s.path.cells
        params = self.params

        def monitor(w: World) -> bool:
            self._sample(w)
            pose = w.robot.pose()  # type: ignore[union-attr]
            sc = scan(w, pose, params.sensing)
            for name in detect_boxes(sc, w, params.sensing):
                if name not in belief.boxes and name != _held_name(w):
                    bx = self.scene.box(name)
                    belief.boxes[name] = KnownBox(
                        name, w.box_pose(name), (bx.size_x_m, bx.size_y_m)
                    )
            # Is a box not yet decided about on the part of the path still ahead?
            here = np.array(spec.world_to_cell(pose[0], pose[1]))
            k = int(np.argmin(np.abs(cells - here).sum(axis=1)))
            for name in belief.undecided():
                if belief.path_blocked_by(name, cells[k:]):
                    self._last_scan, self._blocking = sc, name
                    return True
            return False

        result = follow_path(
            world,
            robot,
            path_xy,
            params.robot,
            params.sim,
            monitor=monitor,
            budget_s=params.sim.episode_budget_s - world.time_s,
        )
        if result.reached:
            self._finish(True, "")
            return None
        if result.reason != "monitor":
            self._finish(False, result.reason)
            return None
        if len(self.record.decisions) >= MAX_DECISIONS:
            self._finish(False, "too_many_decisions")
            return None
        return self._detection()

    def _detection(self) -> Detection:
        name, sc = self._blocking, self._last_scan
        assert name is not None and sc is not None
        belief = self.s.belief
        x, y, _ = self._pose()
        with self.s.clock.measure("global_path"):
            through = belief.plan((x, y), self.goal)
            visible = visibility_from_ranges(
                sc.ranges_m,
                sc.angles_rad,
                x,
                y,
                self.spec,
                occupied=belief.obstacles(belief.all_except(name)),
            )
            # The detected box's own footprint counts as clear: it is what is moved.
            visible |= belief.box_mask(name) & ~self.grid.static
        path = through if through is not None else self.s.path
        assert path is not None
        return Detection(belief.boxes[name], (x, y), self.goal, path, visible)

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
        s.record.decisions.append(entry)
        if decision.action == "fail":
            self._finish(False, decision.reason)
            return
        if decision.action == "bypass":
            assert decision.detour is not None
            s.belief.avoid.add(name)
            s.path = decision.detour
            return
        assert decision.stock is not None
        self._remove(detection, decision, entry)

    def _remove(self, detection: Detection, decision: Decision, entry: dict[str, Any]) -> None:
        """Plan and execute a decided removal; fall back to a detour when it cannot be planned."""
        s, world, params = self.s, self.world, self.params
        name = detection.box.name
        x, y = detection.robot_xy_m
        yaw = self._pose()[2]
        assert decision.stock is not None
        box = s.belief.boxes[name]
        stock_xy = (decision.stock.x_m, decision.stock.y_m)
        planned = plan_box_removal(s.belief, box, (x, y), yaw, stock_xy, params, s.clock)
        if isinstance(planned, str):
            # Reported, never hidden: the removal cannot be planned; detour instead.
            entry["removal_failure"] = planned
            s.belief.avoid.add(name)
            with s.clock.measure("detour"):
                s.path = s.belief.plan((x, y), self.goal)
            if s.path is None:
                self._finish(False, f"removal_{planned}_and_no_detour")
            else:
                entry["fallback"] = "bypass"
            return
        outcome = execute_removal(
            world, box, planned, params, params.sim.episode_budget_s - world.time_s, self._sample
        )
        s.record.removals.append(
            {
                "box": name,
                "success": outcome.success,
                "reason": outcome.reason,
                "execution_s": outcome.execution_s,
                "actions": outcome.actions,
                "task_plan": list(outcome.task_plan),
                "stock_xy_m": list(stock_xy),
                "box_final": list(outcome.box_final),
                "pull_length_m": planned.pull.length_m,
            }
        )
        s.belief.boxes[name] = KnownBox(name, outcome.box_final, box.size_m)
        s.belief.avoid.add(name)
        if not outcome.success:
            self._finish(False, f"removal_{outcome.reason}")
            return
        rx, ry, _ = world.robot.pose()  # type: ignore[union-attr]
        with s.clock.measure("global_path"):
            s.path = s.belief.plan((rx, ry), self.goal)
        if s.path is None:
            self._finish(False, "no_path_after_removal")

    def _finish(self, success: bool, reason: str) -> None:
        s, world = self.s, self.world
        self._sample(world)
        record = s.record
        record.success = success
        record.failure_reason = reason
        record.execution_s = world.time_s
        record.planning_s = s.clock.total_s
        record.planning_breakdown_s = dict(s.clock.components)
        record.total_s = record.execution_s + record.planning_s if success else math.nan
        pts = np.asarray(s.trajectory, dtype=float)
        record.path_length_m = (
            float(np.hypot(*np.diff(pts, axis=0).T).sum()) if len(pts) > 1 else 0.0
        )
        record.trajectory_xy_m = s.trajectory
        record.boxes_final = {n: list(world.box_pose(n)) for n in world.box_ids}
        record.wall_s = time.perf_counter() - self.wall0
        s.done = True


def _held_name(world: World) -> str | None:
    held = world.robot.holding if world.robot is not None else None
    return None if held is None else world.box_name(held)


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
        seed: Seed of the start/goal draw.
        params: Parameters (robot, sensing, sim, stock).
        proposer: The stock-region proposer the strategy uses.
        social_cost: The scene's social cost map ``(H, W)``; computed when None (it is
            prior knowledge of the static map, so it is not charged as planning time).
        gui: Watch in a pybullet GUI where a display exists.
        tier: ``simple`` (the pybullet tier: holonomic base, exact sensing) or
            ``realistic`` (:mod:`namo_cli.realistic`: differential drive, noise, slips,
            recovery).

    Raises:
        NamoInputError: Unknown tier.
    """
    if tier == "realistic":
        from namo_cli.realistic.episode import run_realistic_episode

        return run_realistic_episode(
            scene, strategy, seed, params, proposer, social_cost=social_cost, gui=gui
        )
    if tier != "simple":
        raise NamoInputError(f"unknown tier '{tier}' (known: simple, realistic)")
    res = params.grid.resolution_m
    grid = rasterize_scene(scene, res)
    if social_cost is None:
        social_cost = social_cost_map(grid.static, res, params.social)
    clearance = params.robot.radius_m + Belief.margin_m
    start, goal = draw_start_goal(scene, grid, clearance, episode_rng(scene.name, seed))
    with World.from_scene(scene, params.robot, params.sim, gui, start_pose=(*start, 0.0)) as world:
        runner = EpisodeRunner(
            scene, strategy.name, seed, params, proposer, world, grid, social_cost, start, goal
        )
        play = getattr(strategy, "play", None)
        return play(runner) if play is not None else runner.run(strategy)


def warm_up(params: Params) -> None:
    """Load the compiled planners once (numba caches, FFT plans, the PDDL planner).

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
    visibility_from_ranges(np.full(8, 0.5), np.linspace(0, 6, 8), 0.6, 0.6, spec)
    plan_pull(
        ~free, spec, (0.3, 0.6), 0.0, (0.6, 0.6, 0.0), (0.2, 0.2), (0.6, 0.9), 0.1, window_m=1.0
    )
    plan_removal(["box"])

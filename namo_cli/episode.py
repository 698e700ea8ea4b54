"""One NAMO episode: start and goal drawn from the scene's regions, then plan, follow,
detect, decide and act until the goal is reached or the episode fails (paper Fig. 1).

Total time = execution time (simulated) + planning time (wall clock of the planning
code, :class:`~namo_cli.timing.PlanningClock`). The record keeps every decision with
the estimates it was made on, the planning-time breakdown and the trajectory.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.errors import SceneError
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
from namo_cli.strategies import Detection, Strategy, StrategyContext
from namo_cli.timing import PlanningClock

#: Decisions per episode after which it fails (a strategy that keeps re-deciding).
MAX_DECISIONS = 12
#: Seconds between trajectory samples in the record [s].
TRAJECTORY_PERIOD_S = 0.2


@dataclass
class EpisodeRecord:
    """Everything one episode measured (one row of ``episodes.parquet``).

    Times are seconds: ``execution_s`` simulated, ``planning_s`` wall clock,
    ``total_s`` their sum. ``trajectory_xy_m`` is the robot's path, ``(N, 2)``, sampled
    every :data:`TRAJECTORY_PERIOD_S` of simulated time.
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


class _Trajectory:
    def __init__(self, world: World) -> None:
        self.points: list[list[float]] = []
        self.next_t = 0.0
        self.world = world

    def sample(self, world: World) -> None:
        if world.time_s + 1e-9 >= self.next_t:
            x, y, _ = world.robot.pose()  # type: ignore[union-attr]
            self.points.append([round(x, 4), round(y, 4)])
            self.next_t = world.time_s + TRAJECTORY_PERIOD_S


def run_episode(
    scene: Scene,
    strategy: Strategy,
    seed: int,
    params: Params,
    proposer: StockProposer,
    *,
    social_cost: np.ndarray | None = None,
    gui: bool = False,
) -> EpisodeRecord:
    """Run one episode and return its record.

    Args:
        scene: The scene (validated).
        strategy: What to do at each detection.
        seed: Seed of the start/goal draw.
        params: Parameters (robot, sensing, sim, stock).
        proposer: The stock-region proposer the strategy uses.
        social_cost: The scene's social cost map ``(H, W)``; computed when None (it is
            prior knowledge of the static map, so it is not charged as planning time).
        gui: Watch in a pybullet GUI where a display exists.
    """
    import time

    wall0 = time.perf_counter()
    res, radius = params.grid.resolution_m, params.robot.radius_m
    grid = rasterize_scene(scene, res)
    spec = grid.spec
    if social_cost is None:
        social_cost = social_cost_map(grid.static, res, params.social)
    belief = Belief(spec, grid.static, radius)
    clearance = radius + belief.margin_m
    start, goal = draw_start_goal(scene, grid, clearance, episode_rng(scene.name, seed))
    record = EpisodeRecord(scene=scene.name, strategy=strategy.name, seed=seed)
    record.start_xy_m, record.goal_xy_m = start, goal
    record.boxes_initial = {b.name: [b.x_m, b.y_m, b.yaw_rad] for b in scene.boxes}
    clock = PlanningClock()
    ctx = StrategyContext(belief, clock, proposer, social_cost, params.robot.speed_mps, radius)
    budget = params.sim.episode_budget_s

    with World.from_scene(scene, params.robot, params.sim, gui, start_pose=(*start, 0.0)) as world:
        robot = world.robot
        assert robot is not None
        trajectory = _Trajectory(world)
        trajectory.sample(world)
        with clock.measure("global_path"):
            path = belief.plan(start, goal)
        if path is None:
            return _finish(record, world, clock, trajectory, wall0, False, "no_path_to_goal")
        record.initial_path_m = path.length_m
        record.initial_path_xy_m = spec.cells_to_world(path.cells).round(4).tolist()
        handled: set[str] = set()
        last_scan: list[LidarScan] = []
        blocking: list[str] = []

        while True:
            path_xy = spec.cells_to_world(path.cells)
            path_xy[-1] = goal
            cells = path.cells

            def monitor(w: World, cells: np.ndarray = cells) -> bool:
                trajectory.sample(w)
                pose = w.robot.pose()  # type: ignore[union-attr]
                sc = scan(w, pose, params.sensing)
                for name in detect_boxes(sc, w, params.sensing):
                    if name not in belief.boxes:
                        bx = scene.box(name)
                        belief.boxes[name] = KnownBox(
                            name, w.box_pose(name), (bx.size_x_m, bx.size_y_m)
                        )
                # Is a box not yet decided about on the part of the path still ahead?
                here = np.array(spec.world_to_cell(pose[0], pose[1]))
                k = int(np.argmin(np.abs(cells - here).sum(axis=1)))
                for name in belief.undecided():
                    if belief.path_blocked_by(name, cells[k:]):
                        last_scan[:] = [sc]
                        blocking[:] = [name]
                        return True
                return False

            left = budget - world.time_s
            result = follow_path(
                world, robot, path_xy, params.robot, params.sim, monitor=monitor, budget_s=left
            )
            if result.reached:
                return _finish(record, world, clock, trajectory, wall0, True, "")
            if result.reason != "monitor":
                return _finish(record, world, clock, trajectory, wall0, False, result.reason)
            if len(record.decisions) >= MAX_DECISIONS:
                return _finish(record, world, clock, trajectory, wall0, False, "too_many_decisions")
            name = blocking[0]
            x, y, yaw = robot.pose()
            with clock.measure("global_path"):
                through = belief.plan((x, y), goal)
                visible = visibility_from_ranges(
                    last_scan[0].ranges_m,
                    last_scan[0].angles_rad,
                    x,
                    y,
                    spec,
                    occupied=belief.obstacles(belief.all_except(name)),
                )
                visible |= belief.box_mask(name) & ~grid.static
            if through is None:
                through = path
            detection = Detection(belief.boxes[name], (x, y), goal, through, visible)
            decision = strategy.decide(detection, ctx)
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
                "repeat": name in handled,
            }
            record.decisions.append(entry)
            handled.add(name)
            if decision.action == "fail":
                return _finish(record, world, clock, trajectory, wall0, False, decision.reason)
            if decision.action == "bypass":
                assert decision.detour is not None
                belief.avoid.add(name)
                path = decision.detour
                continue
            # remove
            assert decision.stock is not None
            box = belief.boxes[name]
            planned = plan_box_removal(
                belief, box, (x, y), yaw, (decision.stock.x_m, decision.stock.y_m), params, clock
            )
            if isinstance(planned, str):
                entry["removal_failure"] = planned
                belief.avoid.add(name)
                with clock.measure("detour"):
                    detour = belief.plan((x, y), goal)
                if detour is None:
                    return _finish(
                        record, world, clock, trajectory, wall0, False, f"removal_{planned}"
                    )
                entry["fallback"] = "bypass"
                path = detour
                continue
            outcome = execute_removal(
                world, box, planned, params, budget - world.time_s, on_step=trajectory.sample
            )
            record.removals.append(
                {
                    "box": name,
                    "success": outcome.success,
                    "reason": outcome.reason,
                    "execution_s": outcome.execution_s,
                    "actions": outcome.actions,
                    "task_plan": list(outcome.task_plan),
                    "stock_xy_m": [decision.stock.x_m, decision.stock.y_m],
                    "box_final": list(outcome.box_final),
                    "pull_length_m": planned.pull.length_m,
                }
            )
            belief.boxes[name] = KnownBox(name, outcome.box_final, box.size_m)
            belief.avoid.add(name)
            if not outcome.success:
                return _finish(
                    record, world, clock, trajectory, wall0, False, f"removal_{outcome.reason}"
                )
            x, y, _ = robot.pose()
            with clock.measure("global_path"):
                replanned = belief.plan((x, y), goal)
            if replanned is None:
                return _finish(
                    record, world, clock, trajectory, wall0, False, "no_path_after_removal"
                )
            path = replanned


def _finish(
    record: EpisodeRecord,
    world: World,
    clock: PlanningClock,
    trajectory: _Trajectory,
    wall0: float,
    success: bool,
    reason: str,
) -> EpisodeRecord:
    import time

    trajectory.sample(world)
    record.success = success
    record.failure_reason = reason
    record.execution_s = world.time_s
    record.planning_s = clock.total_s
    record.planning_breakdown_s = dict(clock.components)
    record.total_s = record.execution_s + record.planning_s if success else math.nan
    pts = np.asarray(trajectory.points, dtype=float)
    record.path_length_m = float(np.hypot(*np.diff(pts, axis=0).T).sum()) if len(pts) > 1 else 0.0
    record.trajectory_xy_m = trajectory.points
    record.boxes_final = {name: list(world.box_pose(name)) for name in world.box_ids}
    record.wall_s = time.perf_counter() - wall0
    return record

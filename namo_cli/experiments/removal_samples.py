"""Removal-time samples: one real removal in pybullet per sample (paper III-C, IV-A.3).

"We randomly generate robot positions around the movable obstacle and apply the stock
region prediction method to find the stock region position. The robot motion is planned
and executed to move the obstacle to the stock region. The total planning and execution
time c is recorded." One sample, fully determined by ``(params.seed, sample index)``:

1. a scene of ``collect_costs.scenes`` (training layouts only) or one of
   ``collect_costs.procedural_maps`` procedural layouts, its own boxes removed;
2. a start and a goal in its regions (:func:`namo_cli.scenes.scenarios.draw_start_goal`) and the
   A* path between them on the static map;
3. one box (sides in ``collect_costs.box_size_*``) centred on a path cell at a random
   arc length, clear of walls and of the start;
4. the robot position, uniform over the ring around the box centre from its half
   diagonal + the robot radius out to detection range + half diagonal, kept when: the
   robot's disc is clear (planner clearance), the box blocks the robot's shortest path
   to the goal, a lidar ray of the pybullet scan hits the box within
   ``sensing.detection_range_m`` (line of sight), the configured proposer finds a stock
   pose, and the three masks hold both footprints.
   Yaw 0, as in episodes (the path follower holds the yaw). A rejected position is
   redrawn (``draws`` counts the attempts);
5. in a fresh pybullet world with the robot at that pose, the tier's platform plans and
   executes the removal until the box is unloaded
   (:meth:`namo_cli.platforms.tiers.TierSpec.removal_in_fresh_world`).

**What c (``total_s``) counts**: from the robot at rest at its detection pose until the
unload arm motion ends. ``planning_s`` is the wall clock (``time.perf_counter``) of the
planning code: the stock proposal (the visibility map from the scan, the stock
situation and the proposer: ``stock_planning_s``), the task plan (PDDL, LAPKT:
``task_planning_s``) and the motion plans (grasp pose, A* to it, the pull lattice:
``motion_planning_s``). ``execution_s`` is simulated time: nav to the grasp pose,
load (arm motion), the pull, unload (arm motion). Not counted: the lidar scan itself
(sensing), building the world, and the drive back to the path afterwards (the decision
adds the remaining path to the goal separately). Each worker process runs one warm-up
sample first, so JIT and cache loading never land in a sample's planning time.

A removal that cannot be planned or executed, or leaves the box farther than
``collect_costs.stock_tolerance_m`` from its stock pose, is kept with ``success=False``
and its ``failure_reason``; ``total_s`` is then the time spent until it failed.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from namo_cli.artifacts import params_digest
from namo_cli.belief import Belief, KnownBox, distance_to_box_m
from namo_cli.cost.dataset import MASK_COLUMNS, empty_row
from namo_cli.cost.feature_estimator import plan_lengths, plan_rotation_rad
from namo_cli.cost.masks import mask_window, masks_fit, removal_masks
from namo_cli.decision import Detection
from namo_cli.errors import SceneError
from namo_cli.geometry.astar import GridPath
from namo_cli.geometry.grid import rasterize_rectangle
from namo_cli.geometry.social import social_cost_map
from namo_cli.params import Params
from namo_cli.platforms.tiers import tier_spec
from namo_cli.scenes.procedural import generate_scene
from namo_cli.scenes.raster import SceneGrid, rasterize_scene
from namo_cli.scenes.registry import resolve_scene
from namo_cli.scenes.scenarios import box_index_on_path, draw_start_goal
from namo_cli.scenes.scene import MovableBox, Scene
from namo_cli.sim.lidar import LidarScan, detect_boxes, scan
from namo_cli.sim.world import World
from namo_cli.stock.proposers import SamplingProposer, StockProposal, StockProposer
from namo_cli.strategies import StrategyContext, propose_stock
from namo_cli.timing import PlanningClock

#: Scene kinds never used for data (the paper's test environments).
FORBIDDEN_KINDS: frozenset[str] = frozenset({"evaluation", "realistic"})
#: Salt of the sample generators' seed sequence (a stream of this stage's own).
SAMPLE_SALT = 0xC057
#: Robot positions tried around one placed box before a new box is drawn.
ROBOT_CANDIDATES = 40
#: Extra arc length kept between the box and the path's ends [m].
_PATH_END_MARGIN_M = 0.3
_BOX_NAME = "box1"


def sample_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of sample ``index``: a function of ``(seed, index)`` alone."""
    return np.random.default_rng([seed, SAMPLE_SALT, index])


#: Stock parameters of the known-space search, which removal samples never run.
KNOWN_SPACE_KEYS: tuple[str, ...] = ("known_space", "unseen_occupied_p", "unseen_revisit_s")


def params_hash(params: Params) -> str:
    """Hash of every parameter a sample depends on (not ``n``, ``workers``).

    Rows with another hash were made with other parameters and must not be mixed in.
    """
    d = params.to_dict()
    keys = ["seed", "grid", "robot", "sensing", "social", "sim", "stock", "cost"]
    data = {k: d[k] for k in keys}
    # A sample's stock pose is always in view (its context has no known-space search).
    for key in KNOWN_SPACE_KEYS:
        data["stock"].pop(key, None)
    data["collect_costs"] = {
        k: v for k, v in d["collect_costs"].items() if k not in ("n", "workers")
    }
    if params.stock.proposer == "rl":
        data["train_stock"] = d["train_stock"]
    return params_digest(data)


def check_scenes(params: Params) -> list[Scene]:
    """The sample scenes, resolved; evaluation and realistic ones are refused.

    Raises:
        SceneError: Unknown scene, or one of the paper's test environments.
    """
    scenes = []
    for name in params.collect_costs.scenes:
        scene = resolve_scene(name)
        if scene.kind in FORBIDDEN_KINDS:
            raise SceneError(
                f"collect_costs.scenes: '{name}' is an {scene.kind} environment; "
                "cost data come from training layouts only"
            )
        scenes.append(dataclasses.replace(scene, boxes=()))
    rng = np.random.default_rng([params.seed, 0x636F7374])  # "cost": a stream of its own
    for i in range(params.collect_costs.procedural_maps):
        scene = generate_scene(
            rng,
            params.maps.procedural,
            name=f"cost_proc_{i:03d}",
            robot_radius_m=params.robot.radius_m,
            resolution_m=params.grid.resolution_m,
        )
        scenes.append(dataclasses.replace(scene, boxes=()))
    return scenes


@dataclass(frozen=True, eq=False)
class _SceneSetup:
    scene: Scene
    grid: SceneGrid
    social: np.ndarray


@dataclass(frozen=True, eq=False)
class _Situation:
    setup: _SceneSetup
    start: tuple[float, float]
    goal: tuple[float, float]
    box: MovableBox
    robot_xy: tuple[float, float]
    belief: Belief
    stock: StockProposal
    clock: PlanningClock
    draws: int


class SampleRunner:
    """Runs samples in one process: scenes and the proposer are prepared once.

    Args:
        params: All parameters.
        proposer: The stock-region proposer (``namo_cli.factory.make_proposer``); a
            sampling proposer is re-seeded per sample so samples stay independent.
    """

    def __init__(self, params: Params, proposer: StockProposer) -> None:
        self.params = params
        self.proposer = proposer
        self.scenes = check_scenes(params)
        self.hash = params_hash(params)
        self._setups: dict[str, _SceneSetup] = {}

    def _setup(self, k: int) -> _SceneSetup:
        scene = self.scenes[k]
        if scene.name not in self._setups:
            res = self.params.grid.resolution_m
            grid = rasterize_scene(scene, res)
            # Prior knowledge of the static map: not charged as planning time.
            social = social_cost_map(grid.static, res, self.params.social)
            self._setups[scene.name] = _SceneSetup(scene, grid, social)
        return self._setups[scene.name]

    def _proposer_for(self, rng: np.random.Generator) -> StockProposer:
        if isinstance(self.proposer, SamplingProposer):
            seed = int(rng.integers(2**31))
            return dataclasses.replace(self.proposer, seed=seed)
        return self.proposer

    def warm_up(self) -> None:
        """Run one sample and discard it: JIT compilation and caches load here."""
        self.run(0)

    # ------------------------------------------------------------------ drawing

    def _place_box(
        self,
        setup: _SceneSetup,
        path: GridPath,
        start: tuple[float, float],
        rng: np.random.Generator,
    ) -> MovableBox | None:
        cc, spec = self.params.collect_costs, setup.grid.spec
        size = rng.uniform(cc.box_size_min_m, cc.box_size_max_m, size=2)
        yaw = float(rng.uniform(0.0, cc.box_yaw_max_rad)) if cc.box_yaw_max_rad > 0 else 0.0
        half_diag = float(np.hypot(*size)) / 2.0
        margin = self.params.robot.radius_m + half_diag + _PATH_END_MARGIN_M
        k = box_index_on_path(path.cells, spec.resolution_m, margin, margin, rng)
        if k is None:
            return None
        x, y = spec.cell_to_world(*path.cells[k])
        box = MovableBox(_BOX_NAME, x, y, float(size[0]), float(size[1]), yaw)
        known = KnownBox(_BOX_NAME, (x, y, yaw), (box.size_x_m, box.size_y_m))
        footprint = rasterize_rectangle(spec, (x, y), known.size_m, yaw)
        if (footprint & setup.grid.static).any():
            return None
        clear = self.params.robot.radius_m + 0.05
        if distance_to_box_m(np.array([start]), known)[0] <= clear:
            return None
        return box

    def _draw_robot(
        self,
        setup: _SceneSetup,
        box: MovableBox,
        goal: tuple[float, float],
        rng: np.random.Generator,
        proposer: StockProposer,
    ) -> tuple[tuple[float, float], Belief, StockProposal, PlanningClock, int] | None:
        p = self.params
        spec = setup.grid.spec
        known = KnownBox(box.name, (box.x_m, box.y_m, box.yaw_rad), (box.size_x_m, box.size_y_m))
        belief = Belief(spec, setup.grid.static, p.robot.radius_m)
        belief.boxes[box.name] = known
        free = belief.free(boxes={box.name})
        half_diag = math.hypot(box.size_x_m, box.size_y_m) / 2.0
        r_min = half_diag + p.robot.radius_m
        r_max = p.sensing.detection_range_m + half_diag
        scene = dataclasses.replace(setup.scene, boxes=(box,))
        with World.from_scene(
            scene, p.robot, p.sim, start_pose=(*setup.scene.start_region.center, 0.0)
        ) as world:
            assert world.robot is not None
            for attempt in range(1, ROBOT_CANDIDATES + 1):
                rho = math.sqrt(rng.uniform(r_min**2, r_max**2))
                phi = rng.uniform(-math.pi, math.pi)
                xy = (box.x_m + rho * math.cos(phi), box.y_m + rho * math.sin(phi))
                cell = spec.world_to_cell(*xy)
                if not spec.contains(*cell) or not free[cell]:
                    continue
                world.robot.teleport(xy[0], xy[1], 0.0)
                lidar = scan(world, (xy[0], xy[1], 0.0), p.sensing)
                if box.name not in detect_boxes(lidar, world, p.sensing):
                    continue
                path = belief.plan(xy, goal, boxes=())
                if path is None or not belief.path_blocked_by(box.name, path.cells):
                    continue
                clock = PlanningClock()
                stock = self._propose(belief, setup, known, xy, goal, path, lidar, clock, proposer)
                if stock is None:
                    continue
                stock_xy = (stock.x_m, stock.y_m)
                if not masks_fit(
                    spec,
                    xy,
                    known.pose,
                    known.size_m,
                    stock_xy,
                    p.cost.mask_px,
                    p.cost.mask_resolution_m,
                ):
                    continue
                return xy, belief, stock, clock, attempt
        return None

    def _propose(
        self,
        belief: Belief,
        setup: _SceneSetup,
        box: KnownBox,
        robot_xy: tuple[float, float],
        goal: tuple[float, float],
        path: GridPath,
        lidar: LidarScan,
        clock: PlanningClock,
        proposer: StockProposer,
    ) -> StockProposal | None:
        """The stock pose, as an episode's strategy proposes it (timed in ``clock``)."""
        p = self.params
        with clock.measure("stock_proposal"):
            visible = belief.visible_area([lidar], box.name)
        ctx = StrategyContext(
            belief, clock, proposer, setup.social, p.robot.speed_mps, p.robot.radius_m
        )
        return propose_stock(Detection(box, robot_xy, goal, path, visible), ctx)

    def draw(self, index: int) -> _Situation | None:
        """Draw the situation of sample ``index`` (steps 1-4 of the module docstring)."""
        p = self.params
        # Repeats of one situation share its draw; each run's noise is seeded by its index.
        rng = sample_rng(p.seed, index // p.collect_costs.repeats)
        proposer = self._proposer_for(rng)
        draws = 0
        for _ in range(p.collect_costs.max_draws):
            setup = self._setup(int(rng.integers(len(self.scenes))))
            belief = Belief(setup.grid.spec, setup.grid.static, p.robot.radius_m)
            clearance = p.robot.radius_m + belief.margin_m
            start, goal = draw_start_goal(setup.scene, setup.grid, clearance, rng)
            path = belief.plan(start, goal)
            draws += 1
            if path is None:
                continue
            box = self._place_box(setup, path, start, rng)
            if box is None:
                continue
            found = self._draw_robot(setup, box, goal, rng, proposer)
            if found is None:
                draws += ROBOT_CANDIDATES
                continue
            robot_xy, belief, stock, clock, attempts = found
            draws += attempts - 1
            return _Situation(setup, start, goal, box, robot_xy, belief, stock, clock, draws)
        return None

    # ------------------------------------------------------------------ running

    def run(self, index: int) -> dict[str, Any]:
        """Draw, plan and execute sample ``index``; return its dataset row."""
        wall0 = time.perf_counter()
        p = self.params
        row = empty_row(p, index, self.hash, self.proposer.name)
        row["situation_index"] = index // p.collect_costs.repeats
        sit = self.draw(index)
        if sit is None:
            row.update(failure_reason="no_situation", wall_s=time.perf_counter() - wall0)
            return row
        box = sit.box
        known = sit.belief.boxes[box.name]
        stock_xy = (sit.stock.x_m, sit.stock.y_m)
        spec = sit.setup.grid.spec
        masks = removal_masks(
            sit.setup.grid.static,
            spec,
            sit.robot_xy,
            known.pose,
            known.size_m,
            stock_xy,
            p.cost.mask_px,
            p.cost.mask_resolution_m,
        )
        window = mask_window(spec, sit.robot_xy, p.cost.mask_px, p.cost.mask_resolution_m)
        row.update(
            scene=sit.setup.scene.name,
            start_x_m=sit.start[0],
            start_y_m=sit.start[1],
            goal_x_m=sit.goal[0],
            goal_y_m=sit.goal[1],
            robot_x_m=sit.robot_xy[0],
            robot_y_m=sit.robot_xy[1],
            box_x_m=box.x_m,
            box_y_m=box.y_m,
            box_yaw_rad=box.yaw_rad,
            box_size_x_m=box.size_x_m,
            box_size_y_m=box.size_y_m,
            stock_x_m=stock_xy[0],
            stock_y_m=stock_xy[1],
            stock_move_m=sit.stock.move_m,
            stock_social_cost=sit.stock.social_cost,
            draws=sit.draws,
            mask_origin_x_m=window.coarse.origin_x_m,
            mask_origin_y_m=window.coarse.origin_y_m,
            **dict(
                zip(MASK_COLUMNS, (np.packbits(m.ravel()).tobytes() for m in masks), strict=True)
            ),
        )
        clock = sit.clock
        scene = dataclasses.replace(sit.setup.scene, boxes=(box,))
        start_pose = (*sit.robot_xy, 0.0)
        budget = p.collect_costs.removal_budget_s
        tier = tier_spec(p.collect_costs.tier)
        planned, outcome = tier.removal_in_fresh_world(
            scene,
            sit.belief,
            box.name,
            start_pose,
            stock_xy,
            tier.effective_params(p),
            clock,
            index,
            budget,
            sit.goal,
        )
        _timings(row, clock)
        if isinstance(planned, str):
            row.update(failure_reason=planned, total_s=row["planning_s"])
            row["wall_s"] = time.perf_counter() - wall0
            return row
        # The same lengths the decision-time estimator reads (one definition).
        row["nav_length_m"], row["pull_length_m"] = plan_lengths(planned)
        row["pull_rotation_rad"] = plan_rotation_rad(planned)
        assert outcome is not None
        _action_times(row, outcome.actions)
        fx, fy, fyaw = outcome.box_final
        off = math.hypot(fx - stock_xy[0], fy - stock_xy[1])
        success = outcome.success and off <= p.collect_costs.stock_tolerance_m
        reason = "" if success else (outcome.reason if not outcome.success else "box_off_stock")
        row.update(
            success=success,
            failure_reason=reason,
            execution_s=outcome.execution_s,
            total_s=row["planning_s"] + outcome.execution_s,
            box_final_x_m=fx,
            box_final_y_m=fy,
            box_final_yaw_rad=fyaw,
            wall_s=time.perf_counter() - wall0,
        )
        return row


def _action_times(row: dict[str, Any], actions: list[dict[str, Any]]) -> None:
    """Per-action simulated times: the first nav (to the grasp), loads, the pull (the nav
    after the last load), unloads; a realistic removal may retry loads in between."""
    for action, column in (("load", "load_s"), ("unload", "unload_s")):
        row[column] = sum(float(a["duration_s"]) for a in actions if a["action"] == action)
    names = [a["action"] for a in actions]
    navs = [k for k, name in enumerate(names) if name == "nav"]
    row["nav_s"] = float(actions[navs[0]]["duration_s"]) if navs else 0.0
    last_load = max((k for k, name in enumerate(names) if name == "load"), default=-1)
    pulls = [k for k in navs if k > last_load >= 0]
    row["pull_s"] = float(actions[pulls[0]]["duration_s"]) if pulls else 0.0


def _timings(row: dict[str, Any], clock: PlanningClock) -> None:
    c = clock.components
    row["stock_planning_s"] = c["stock_proposal"]
    row["task_planning_s"] = c["task_plan"]
    row["motion_planning_s"] = c["motion_plan"]
    row["planning_s"] = clock.total_s

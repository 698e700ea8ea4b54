"""One realistic-tier episode: the simple tier's loop on estimates, with recovery.

:class:`RealisticEpisodeRunner` is :class:`~namo_cli.episode.EpisodeRunner` with:

* the differential-drive base and its followers (:mod:`namo_cli.realistic.drive`),
  acting on the estimated pose; scans and box poses from
  :class:`~namo_cli.realistic.noise.Perception`;
* removals by :mod:`namo_cli.realistic.removal` (docking, retried loads, slips);
* recovery: a box that slipped (or was let go after a stuck pull, or was put down a few
  cm off its stock pose where it still blocks the way) is re-estimated where it lies
  and becomes undecided again, so the robot re-detects it on its path and its strategy
  decides again (remove or bypass); a removal that failed before the box moved
  (loads failed ``max_load_attempts`` times, no plan) falls back to a detour, as the
  simple tier does when a removal cannot be planned; a robot stuck on the way (a
  collision it cannot drive out of) re-plans from where it is, at most
  ``realistic.max_replans`` times;
* a contact log (:class:`~namo_cli.realistic.diffdrive.RealisticWorld`) and the
  localisation error, in ``record.realistic``;
* an episode ends on ``sim.episode_budget_s`` of simulated time at the latest (every
  follower and removal gets the time left), or after
  :data:`~namo_cli.episode.MAX_DECISIONS` decisions: it never hangs.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections import deque
from typing import Any

import numpy as np
from scipy.ndimage import binary_dilation

from namo_cli.belief import Belief, KnownBox
from namo_cli.episode import (
    MAX_DECISIONS,
    EpisodeRecord,
    EpisodeRunner,
    _held_name,
    draw_start_goal,
    episode_rng,
)
from namo_cli.geometry.astar import GridPath
from namo_cli.geometry.social import social_cost_map
from namo_cli.geometry.visibility import visibility_from_ranges
from namo_cli.params import Params
from namo_cli.realistic.diffdrive import RealisticWorld, realistic_params
from namo_cli.realistic.drive import drive_path
from namo_cli.realistic.noise import Perception, noise_generators
from namo_cli.realistic.planning import plan_realistic_removal
from namo_cli.realistic.removal import LOOK_FRAMES, execute_realistic_removal
from namo_cli.scenes.raster import SceneGrid, rasterize_scene
from namo_cli.scenes.scene import Scene
from namo_cli.sim.lidar import LidarScan, detect_boxes
from namo_cli.sim.world import World
from namo_cli.stock.proposers import StockProposer
from namo_cli.strategies import Decision, Detection, Strategy, StrategyContext

#: Scans whose visible space is joined at a detection (0.5 s at the 10 Hz monitor).
VISIBILITY_SCANS = 5
#: A removed box whose real resting place makes the way this much longer than its stock
#: pose would have [m] still blocks it: it is decided about again.
IN_THE_WAY_M = 2.0


class RealisticEpisodeRunner(EpisodeRunner):
    """The episode loop on estimates, with the realistic tier's recovery."""

    def __init__(
        self,
        scene: Scene,
        strategy_name: str,
        seed: int,
        params: Params,
        proposer: StockProposer,
        world: RealisticWorld,
        grid: SceneGrid,
        social_cost: np.ndarray,
        start: tuple[float, float],
        goal: tuple[float, float],
        perception: Perception,
    ) -> None:
        """As :class:`EpisodeRunner`; ``params`` has the realistic base's robot section."""
        self.perception = perception
        self._recent: deque[LidarScan] = deque(maxlen=VISIBILITY_SCANS)
        super().__init__(
            scene,
            strategy_name,
            seed,
            params,
            proposer,
            world,
            grid,
            social_cost,
            start,
            goal,
            margin_m=params.realistic.planning_margin_m,
        )
        self.record.tier = "realistic"
        self.record.realistic.update(
            {"replans": [], "slips": 0, "load_attempts": 0, "load_failures": 0}
        )

    @property
    def rworld(self) -> RealisticWorld:
        assert isinstance(self.world, RealisticWorld)
        return self.world

    @property
    def context(self) -> StrategyContext:
        """The strategies' view: the robot's map with the decision margin added.

        A stock pose is proposed (and a detour planned) for ``planning_margin_m +
        decision_margin_m`` of clearance, while the robot re-plans afterwards with
        ``planning_margin_m``: a box put down a few cm off, or estimated a few cm off,
        still leaves the path it was moved for open.
        """
        ctx = super().context
        extra = self.params.realistic.decision_margin_m
        wider = dataclasses.replace(ctx.belief, margin_m=ctx.belief.margin_m + extra)
        return dataclasses.replace(ctx, belief=wider)

    def _localised(self, xy: tuple[float, float]) -> tuple[float, float]:
        x, y, _ = self.perception.pose(self.world)
        return (x, y)

    def _pose(self) -> tuple[float, float, float]:
        return self.perception.pose(self.world)

    def snapshot(self) -> tuple[int, Any, Perception, deque[LidarScan]]:  # type: ignore[override]
        """Save world, episode state, the noise processes and the recent scans."""
        return (
            self.world.save_state(),
            copy.deepcopy(self.s),
            copy.deepcopy(self.perception),
            copy.copy(self._recent),
        )

    def restore(self, snap: tuple[int, Any, Perception, deque[LidarScan]]) -> None:  # type: ignore[override]
        world_state, state, perception, recent = snap
        self.world.restore_state(world_state)
        self.s = copy.deepcopy(state)
        self.perception = copy.deepcopy(perception)
        self._recent = copy.copy(recent)

    # ------------------------------------------------------------------ the loop

    def advance(self) -> Detection | None:
        """Follow the path on the estimated pose until a box blocks it; recover from stalls."""
        while True:
            if self.s.done:
                return None
            result = self._follow()
            if result == "reached":
                self._finish(True, "")
                return None
            if result == "monitor":
                if len(self.record.decisions) >= MAX_DECISIONS:
                    self._finish(False, "too_many_decisions")
                    return None
                return self._detection()
            replans = self.record.realistic["replans"]
            if result != "stuck" or len(replans) >= self.params.realistic.max_replans:
                self._finish(False, result)
                return None
            x, y, _ = self._pose()
            replans.append({"t_s": round(self.world.time_s, 3), "robot_xy_m": [x, y]})
            with self.s.clock.measure("global_path"):
                self.s.path = self.s.belief.plan((x, y), self.goal)
            if self.s.path is None:
                self._finish(False, "stuck_and_no_path")
                return None

    def _follow(self) -> str:
        world, spec, belief = self.world, self.spec, self.s.belief
        assert self.s.path is not None
        path_xy = spec.cells_to_world(self.s.path.cells)
        path_xy[-1] = self.goal
        cells = self.s.path.cells
        params, perception = self.params, self.perception

        def monitor(w: World) -> bool:
            self._sample(w)
            perception.record_error(w)
            pose = perception.pose(w)
            sc = perception.scan(w, params.sensing)
            self._recent.append(sc)
            for name in detect_boxes(sc, w, params.sensing):
                if name not in belief.boxes and name != _held_name(w):
                    bx = self.scene.box(name)
                    belief.boxes[name] = KnownBox(
                        name, perception.box_estimate(w, name), (bx.size_x_m, bx.size_y_m)
                    )
            here = np.array(spec.world_to_cell(pose[0], pose[1]))
            k = int(np.argmin(np.abs(cells - here).sum(axis=1)))
            for name in belief.undecided():
                if belief.path_blocked_by(name, cells[k:]):
                    self._last_scan, self._blocking = sc, name
                    return True
            return False

        result = drive_path(
            world,
            self.rworld.base,
            perception,
            path_xy,
            params.realistic,
            params.sim,
            monitor=monitor,
            budget_s=params.sim.episode_budget_s - world.time_s,
        )
        return result.reason

    def _detection(self) -> Detection:
        """The situation at a detection, with the visible space read through the noise.

        ``M_visi`` is the union of the last :data:`VISIBILITY_SCANS` scans (a local map of
        what the robot just saw: one noisy scan leaves holes), each range extended by two
        standard deviations of the lidar noise, and the union widened by two standard
        deviations of the position estimate (the known map clips both at obstacles), so
        that noise alone does not rule out a stock pose against a wall.
        """
        name = self._blocking
        assert name is not None
        belief = self.s.belief
        x, y, _ = self._pose()
        slack = 2.0 * self.params.realistic.lidar_range_std_m
        with self.s.clock.measure("global_path"):
            through = belief.plan((x, y), self.goal)
            occupied = belief.obstacles(belief.all_except(name))
            visible = np.zeros(self.spec.shape, dtype=bool)
            for sc in self._recent:
                ranges = np.minimum(sc.ranges_m + slack, sc.max_range_m)
                visible |= visibility_from_ranges(
                    ranges, sc.angles_rad, *sc.origin_xy, self.spec, occupied=occupied
                )
            # Seen, give or take the robot's own pose uncertainty: a pose error shifts the
            # whole scan against the map, leaving a seen strip along a wall unseen.
            band_px = int(round(self._pose_band_m() / self.spec.resolution_m))
            if band_px > 0:
                visible = binary_dilation(visible, iterations=band_px) & ~occupied
            # The detected box's own footprint counts as clear: it is what is moved.
            visible |= belief.box_mask(name) & ~self.grid.static
        path = through if through is not None else self.s.path
        assert path is not None
        return Detection(belief.boxes[name], (x, y), self.goal, path, visible)

    def _pose_band_m(self) -> float:
        """Two standard deviations of the position estimate's error [m]."""
        r = self.params.realistic
        return 2.0 * math.hypot(r.localisation_drift_m, r.localisation_jitter_m)

    def _remove(self, detection: Detection, decision: Decision, entry: dict[str, Any]) -> None:
        s, world, params = self.s, self.rworld, self.params
        name = detection.box.name
        assert decision.stock is not None
        x, y, _ = self._pose()
        box = s.belief.boxes[name]
        stock_xy = (decision.stock.x_m, decision.stock.y_m)
        planned = plan_realistic_removal(
            s.belief, box, (x, y), stock_xy, params, s.clock, self.goal
        )
        if isinstance(planned, str):
            entry["removal_failure"] = planned
            self._fall_back(name, (x, y), planned, entry)
            return
        outcome = execute_realistic_removal(
            world,
            s.belief,
            box,
            stock_xy,
            planned,
            params,
            self.perception,
            s.clock,
            params.sim.episode_budget_s - world.time_s,
            self._sample,
            self.goal,
        )
        real = self.record.realistic
        real["load_attempts"] += len(outcome.attempts)
        real["load_failures"] += sum(1 for a in outcome.attempts if a.get("result") != "ok")
        real["slips"] += int(outcome.slipped)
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
                "attempts": outcome.attempts,
                "slipped": outcome.slipped,
            }
        )
        size = box.size_m
        rx, ry, _ = self._pose()
        if outcome.success:
            seen = KnownBox(name, self.perception.box_estimate(world, name, LOOK_FRAMES), size)
            s.belief.boxes[name] = seen
            s.belief.avoid.add(name)
            with s.clock.measure("global_path"):
                s.path = s.belief.plan((rx, ry), self.goal)
                planned = self._path_with_box_at((rx, ry), name, (*stock_xy, seen.pose[2]))
            if s.path is None or (
                planned is not None and s.path.length_m > planned.length_m + IN_THE_WAY_M
            ):
                # Put down where it still blocks the way it was moved for (a few cm off
                # its stock pose): undecided again, to be detected and decided anew.
                s.belief.avoid.discard(name)
                entry["outcome"] = "put down in the way: re-detected, to be decided again"
                with s.clock.measure("global_path"):
                    s.path = s.belief.plan((rx, ry), self.goal)
                if s.path is None:
                    self._finish(False, "no_path_after_removal")
            return
        if outcome.reason == "budget" or world.time_s >= params.sim.episode_budget_s:
            self._finish(False, "budget")
            return
        if outcome.loaded:
            # The box moved (it slipped, or was let go after a stuck pull): re-detect it
            # where it lies; it is undecided again, and its strategy decides anew when it
            # blocks the path.
            s.belief.boxes[name] = KnownBox(
                name, self.perception.box_estimate(world, name, LOOK_FRAMES), size
            )
            s.belief.avoid.discard(name)
            entry["outcome"] = f"{outcome.reason}: re-detected, to be decided again"
            with s.clock.measure("global_path"):
                s.path = s.belief.plan((rx, ry), self.goal)
            if s.path is None:
                self._finish(False, f"removal_{outcome.reason}_and_no_path")
            return
        entry["removal_failure"] = outcome.reason
        self._fall_back(name, (rx, ry), outcome.reason, entry)

    def _path_with_box_at(
        self, start: tuple[float, float], name: str, pose: tuple[float, float, float]
    ) -> GridPath | None:
        """The path to the goal had the box landed exactly at ``pose``."""
        belief = self.s.belief
        trial = Belief(belief.spec, belief.static, belief.robot_radius_m, belief.margin_m)
        trial.boxes = {**belief.boxes, name: KnownBox(name, pose, belief.boxes[name].size_m)}
        trial.avoid = set(belief.avoid) | {name}
        return trial.plan(start, self.goal)

    def _fall_back(
        self, name: str, xy: tuple[float, float], reason: str, entry: dict[str, Any]
    ) -> None:
        """The removal failed before the box moved: detour round it, or fail with the reason."""
        s = self.s
        s.belief.avoid.add(name)
        with s.clock.measure("detour"):
            s.path = s.belief.plan(xy, self.goal)
        if s.path is None:
            self._finish(False, f"removal_{reason}_and_no_detour")
        else:
            entry["fallback"] = "bypass"

    def _finish(self, success: bool, reason: str) -> None:
        super()._finish(success, reason)
        world = self.world
        assert world.robot is not None
        x, y, _ = world.robot.pose()
        real = self.record.realistic
        real.update(self.rworld.contacts.summary())
        real.update(self.perception.summary())
        real["goal_error_m"] = math.hypot(x - self.goal[0], y - self.goal[1])
        real["n_replans"] = len(real.setdefault("replans", []))


def run_realistic_episode(
    scene: Scene,
    strategy: Strategy,
    seed: int,
    params: Params,
    proposer: StockProposer,
    *,
    social_cost: np.ndarray | None = None,
    gui: bool = False,
) -> EpisodeRecord:
    """Run one realistic-tier episode (see :func:`namo_cli.episode.run_episode`).

    The start and goal are drawn from ``(scene, seed)`` as in the simple tier (with the
    realistic base's clearance); the noise from ``(params.seed, scene, seed)``.
    """
    rparams = realistic_params(params)
    res = rparams.grid.resolution_m
    grid = rasterize_scene(scene, res)
    if social_cost is None:
        social_cost = social_cost_map(grid.static, res, rparams.social)
    # The decisions' clearance: the goal must be reachable for a detour planned with it.
    rp = rparams.realistic
    clearance = rparams.robot.radius_m + rp.planning_margin_m + rp.decision_margin_m
    start, goal = draw_start_goal(scene, grid, clearance, episode_rng(scene.name, seed))
    gens = noise_generators(params.seed, scene.name, seed)
    with RealisticWorld.build(scene, rparams, (*start, 0.0), gens["command"], gui) as world:
        runner = RealisticEpisodeRunner(
            scene,
            strategy.name,
            seed,
            rparams,
            proposer,
            world,
            grid,
            social_cost,
            start,
            goal,
            Perception(rparams.realistic, gens),
        )
        play = getattr(strategy, "play", None)
        return play(runner) if play is not None else runner.run(strategy)

"""The decision itself as a gymnasium environment: ``namo/Decision-v0`` (issue 14).

One ``reset(seed=)`` starts one episode of a tier (the simple one by default) on a scene
drawn with ``self.np_random`` from the configured training scenes, and runs it to the
first detection; one ``step(action)`` executes the decision for the current detection
and runs on to the next detection or the end (:class:`~namo_cli.episode.EpisodeRunner`'s
``apply`` then ``advance``).

**Actions** ``Discrete(2)``: ``0`` = bypass (the strategies' detour,
:func:`~namo_cli.strategies.plan_detour`), ``1`` = remove (the proposer's stock pose,
:func:`~namo_cli.strategies.propose_stock`, the ``search`` proposer by default). An
option that does not exist (no detour, no stock pose) falls back to the other one; with
neither, the episode fails (:attr:`~namo_cli.failures.Failure.NO_DETOUR_NO_STOCK`).
``info["fallback"]`` says when the executed option was not the chosen one.

**Reward** = minus the time [s] (simulated execution + wall-clock planning, the
episode's total-time measure) that elapsed from this detection to the next detection or
the end of the episode; a failed episode's last step also pays
:attr:`DecisionEnvConfig.failure_penalty_s`. The time before the first detection is the
same whatever the agent does and is not in any reward: the episode return is minus
(total time - time to the first detection), and ``info["total_s"]`` at the end gives the
total. Planning time is wall clock, so rewards are not bit-reproducible: the env is
registered ``nondeterministic=True``.

**Observation** ``Box(float32, (N_SCALARS + 3 * mask_px**2,))``: the scalars of
:data:`OBSERVATION_SCALARS` (what ``ours`` estimates, each in the unit given there, so
every entry is O(1)), then the three cost masks of
:func:`~namo_cli.cost.masks.removal_masks` (static map, box, box at the stock pose;
the stock channel is empty without a stock pose), flattened in C order, 0/1. After the
last step the observation is all zeros. :func:`decision_observation` computes it from a
detection and a strategy context alone, so a trained policy runs as a strategy
(:mod:`namo_cli.experiments.decision_policy`) on exactly the inputs it was trained on.

Scenes: the training layouts ``train_1..train_4`` and seeded family layouts of seed
:data:`TRAINING_FAMILY_SEED` (the benchmark's family sets use seed 0); an evaluation or
realistic scene (``a``-``f``, ``A``-``C``) is refused. Episode seeds are even, or odd
with ``heldout``, so held-out evaluation never meets a training start/goal draw.

Cost of a step: the episode's own simulation (~0.2-1.5 s of wall time per episode on
this machine, mostly lidar ray casts) plus a detour plan, a stock proposal, one A* for
the removal's remaining way and the masks (~10-60 ms) per detection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from namo_cli.cost.masks import removal_masks
from namo_cli.decision import Decision, Detection, bypass_time_s, removal_time_s
from namo_cli.episode import EpisodeRunner
from namo_cli.errors import ParamsError
from namo_cli.failures import Failure
from namo_cli.geometry.astar import GridPath
from namo_cli.geometry.social import social_cost_map
from namo_cli.params import Params, load_params
from namo_cli.platforms.base import Platform
from namo_cli.platforms.tiers import tier_spec
from namo_cli.scenes.families import parse_family_scene_name
from namo_cli.scenes.raster import SceneGrid, rasterize_scene
from namo_cli.scenes.registry import resolve_scene
from namo_cli.scenes.scenarios import draw_start_goal, episode_rng
from namo_cli.scenes.scene import Scene
from namo_cli.stock.proposers import SearchProposer, StockProposal, StockProposer
from namo_cli.strategies import StrategyContext, plan_detour, propose_stock

if TYPE_CHECKING:  # the cost network (torch) loads only when an estimator is given
    from namo_cli.cost.estimator import CostEstimator

ENV_ID = "namo/Decision-v0"
ENTRY_POINT = "namo_cli.experiments.decision_env:DecisionEnv"

BYPASS, REMOVE = 0, 1
ACTION_NAMES: tuple[str, str] = ("bypass", "remove")

#: Seed of the family layouts trained on (the benchmark's family sets are seed 0).
TRAINING_FAMILY_SEED = 1
#: Scene kinds never trained on: the paper's evaluation environments.
HELD_OUT_KINDS: frozenset[str] = frozenset({"evaluation", "realistic"})


def family_scenes(family: str, n: int, seed: int = TRAINING_FAMILY_SEED) -> tuple[str, ...]:
    """Names of the first ``n`` layouts of a family's seed-``seed`` set."""
    return tuple(f"{family}_s{seed}_{i:03d}" for i in range(n))


#: The default training distribution: Fig. 5's four cases and 24 family layouts (no
#: ``corridor_alcove``: with neither a detour nor a stock pose in view, it has nothing to
#: decide).
DEFAULT_SCENES: tuple[str, ...] = (
    "train_1",
    "train_2",
    "train_3",
    "train_4",
    *family_scenes("borderline", 16),
    *family_scenes("doorways", 4),
    *family_scenes("stools", 4),
)

#: The observation's scalars, in order: ``(name, unit, meaning)``. Lengths in units of
#: 10 m and times in minutes keep every entry O(1) for the policy network; each is
#: clipped to ``[0, SCALAR_HIGH]``.
OBSERVATION_SCALARS: tuple[tuple[str, str, str], ...] = (
    ("goal_distance", "10 m", "straight line robot -> goal"),
    ("path_length", "10 m", "current path to the goal, through the box"),
    ("has_detour", "-", "1 when a detour exists"),
    ("detour_length", "10 m", "detour round the box (0 without one)"),
    ("detour_ratio", "-", "detour / current path (0 without a detour)"),
    ("bypass_time", "min", "eq. (4): detour length / speed (0 without a detour)"),
    ("has_stock", "-", "1 when the proposer found a stock pose"),
    ("stock_move", "m", "box centre -> stock pose (0 without one)"),
    ("stock_social_cost", "-", "social cost at the stock pose, in [0, 1]"),
    ("removal_rest_time", "min", "eq. (5) without c_hat: drop-off -> goal, box stored"),
    ("removal_path_ratio", "-", "(removal rest length + 2 x stock move) / current path"),
    ("predicted_removal", "min", "c_hat of the removal-time estimator (0 without one)"),
    ("has_estimate", "-", "1 when an estimator gave c_hat"),
    ("box_distance", "m", "robot -> box centre"),
    ("box_long_side", "m", "longer side of the box"),
    ("box_short_side", "m", "shorter side of the box"),
    ("box_facing", "-", "|cos| of the angle between robot->box and the box's long side"),
    ("known_boxes", "10 boxes", "boxes the robot knows of"),
)
N_SCALARS = len(OBSERVATION_SCALARS)
#: Upper clip of every scalar (a detour 10x the path, 100 m, 10 min).
SCALAR_HIGH = 10.0


@dataclass(frozen=True)
class DecisionEnvConfig:
    """What ``namo/Decision-v0`` runs on (the ``decision_env`` params section).

    Attributes:
        scenes: Scene names (or scene files) drawn from at each reset; evaluation and
            realistic scenes are refused.
        tier: The tier whose platform runs the episodes.
        mask_px: Side of the three cost masks [px] (``cost.mask_px``); 0 leaves them out.
        mask_resolution_m: Mask cell side [m/px] (``cost.mask_resolution_m``).
        failure_penalty_s: Time [s] a failed episode's last step pays on top of the time
            it took (default: the episode budget, ``sim.episode_budget_s``: failing costs
            at least as much as the slowest success allowed).
        heldout: Draw odd episode seeds (evaluation) instead of even ones (training).
        max_draws: Episodes drawn per reset before giving up when none meets a box.
    """

    scenes: tuple[str, ...] = DEFAULT_SCENES
    tier: str = "simple"
    mask_px: int = 40
    mask_resolution_m: float = 0.225
    failure_penalty_s: float = 300.0
    heldout: bool = False
    max_draws: int = 20

    def __post_init__(self) -> None:
        if not self.scenes:
            raise ParamsError("decision_env.scenes must name at least one scene")
        if self.mask_px < 0 or self.mask_px % 2:
            raise ParamsError("decision_env.mask_px must be even and >= 0")
        if self.failure_penalty_s < 0:
            raise ParamsError("decision_env.failure_penalty_s must be >= 0")
        if self.max_draws < 1:
            raise ParamsError("decision_env.max_draws must be >= 1")


@dataclass(frozen=True, eq=False)
class DecisionOptions:
    """The two options of a detection, as planned for the observation.

    Attributes:
        detour: The detour, or None.
        stock: The stock pose, or None.
    """

    detour: GridPath | None
    stock: StockProposal | None


def observation_size(mask_px: int) -> int:
    """Length of the observation vector."""
    return N_SCALARS + 3 * mask_px * mask_px


def observation_space(mask_px: int) -> spaces.Box:
    """The env's observation space for masks of side ``mask_px``."""
    high = np.ones(observation_size(mask_px), dtype=np.float32)
    high[:N_SCALARS] = SCALAR_HIGH
    return spaces.Box(np.zeros_like(high), high, dtype=np.float32)


def plan_options(detection: Detection, ctx: StrategyContext) -> DecisionOptions:
    """The detour and the stock pose of a detection (each timed as planning)."""
    return DecisionOptions(plan_detour(detection, ctx), propose_stock(detection, ctx))


def decision_observation(
    detection: Detection,
    ctx: StrategyContext,
    options: DecisionOptions,
    mask_px: int = 40,
    mask_resolution_m: float = 0.225,
    estimator: CostEstimator | None = None,
) -> np.ndarray:
    """The observation of a detection (:data:`OBSERVATION_SCALARS`, then the masks).

    The remaining way after a removal (one A*), c_hat and the masks are timed as
    ``cost_estimation``: ``ours`` computes the same before it decides.

    Returns:
        ``(observation_size(mask_px),) float32``.
    """
    box, speed = detection.box, ctx.speed_mps
    rx, ry = detection.robot_xy_m
    path_m = max(detection.path.length_m, 1e-6)
    obs = np.zeros(observation_size(mask_px), dtype=np.float32)
    s = np.zeros(N_SCALARS)
    s[0] = math.hypot(detection.goal_xy_m[0] - rx, detection.goal_xy_m[1] - ry) / 10.0
    s[1] = path_m / 10.0
    if options.detour is not None:
        s[2] = 1.0
        s[3] = options.detour.length_m / 10.0
        s[4] = options.detour.length_m / path_m
        s[5] = bypass_time_s(options.detour, speed) / 60.0
    stock = options.stock
    with ctx.clock.measure("cost_estimation"):
        if stock is not None:
            rest_s = removal_time_s(0.0, ctx.belief, detection, stock, ctx.robot_radius_m, speed)
            s[6] = 1.0
            s[7] = stock.move_m
            s[8] = stock.social_cost
            s[9] = rest_s / 60.0
            s[10] = (rest_s * speed + 2.0 * stock.move_m) / path_m
            if estimator is not None:
                s[11] = (
                    estimator.predict_s(
                        ctx.belief.static,
                        ctx.belief.spec,
                        detection.robot_xy_m,
                        box.pose,
                        box.size_m,
                        (stock.x_m, stock.y_m),
                    )
                    / 60.0
                )
                s[12] = 1.0
        bx, by, yaw = box.pose
        s[13] = math.hypot(bx - rx, by - ry)
        s[14], s[15] = max(box.size_m), min(box.size_m)
        long_yaw = yaw if box.size_m[0] >= box.size_m[1] else yaw + math.pi / 2.0
        s[16] = abs(math.cos(math.atan2(by - ry, bx - rx) - long_yaw))
        s[17] = len(ctx.belief.boxes) / 10.0
        obs[:N_SCALARS] = np.clip(np.nan_to_num(s, nan=0.0, posinf=SCALAR_HIGH), 0, SCALAR_HIGH)
        if mask_px:
            stock_xy = box.pose[:2] if stock is None else (stock.x_m, stock.y_m)
            masks = removal_masks(
                ctx.belief.static,
                ctx.belief.spec,
                detection.robot_xy_m,
                box.pose,
                box.size_m,
                stock_xy,
                mask_px,
                mask_resolution_m,
            )
            if stock is None:
                masks[2] = False
            obs[N_SCALARS:] = masks.ravel()
    return obs


def action_decision(action: int, options: DecisionOptions, speed_mps: float) -> Decision:
    """The decision an action stands for: the chosen option, else the other, else fail.

    Args:
        action: :data:`BYPASS` or :data:`REMOVE`.
        options: The detection's detour and stock pose.
        speed_mps: Cruise speed [m/s] (for the recorded bypass estimate).
    """
    detour, stock = options.detour, options.stock
    bypass_s = bypass_time_s(detour, speed_mps)
    take_bypass = detour is not None and (action == BYPASS or stock is None)
    if take_bypass:
        why = "policy: bypass" if action == BYPASS else "policy: remove; no stock pose, bypass"
        return Decision("bypass", why, bypass_s, detour=detour, stock=stock)
    if stock is not None:
        why = "policy: remove" if action == REMOVE else "policy: bypass; no detour, remove"
        return Decision("remove", why, bypass_s, detour=detour, stock=stock)
    return Decision(
        "fail",
        "neither a detour nor a stock region",
        bypass_s,
        failure=Failure.NO_DETOUR_NO_STOCK,
    )


def check_training_scenes(names: tuple[str, ...]) -> None:
    """Refuse the evaluation environments (``a``-``f``, ``A``-``C``) as training scenes.

    Family layouts are accepted by name without being drawn (they are never evaluation
    scenes); shipped scenes and scene files are loaded to read their ``kind``.

    Raises:
        ParamsError: An evaluation or realistic scene is listed.
        SceneError: A name resolves to no scene.
    """
    for name in names:
        if parse_family_scene_name(name) is not None:
            continue
        kind = resolve_scene(name).kind
        if kind in HELD_OUT_KINDS:
            raise ParamsError(
                f"decision_env.scenes: '{name}' is an {kind} scene; train on training, "
                "procedural or family layouts only"
            )


@dataclass
class _SceneCache:
    scene: Scene
    grid: SceneGrid
    social: np.ndarray


@dataclass
class _Episode:
    runner: EpisodeRunner
    platform: Platform
    detection: Detection
    options: DecisionOptions
    mark_s: float
    first_detection_s: float
    steps: int = 0
    info: dict[str, Any] = field(default_factory=dict)


class DecisionEnv(gym.Env[np.ndarray, np.int64]):
    """``namo/Decision-v0``: bypass or remove at each detection, reward minus time.

    Args:
        params: Parameters (robot, sensing, sim, stock, social); defaults when None.
        config: Scenes, tier, masks, failure penalty.
        proposer: The stock-region proposer; default the ``search`` proposer with
            ``stock``'s window and social weight.
        estimator: A removal-time estimator for the ``predicted_removal`` entry (the
            cost network); the entry is 0 without one.
        render_mode: Only None (episodes are drawn by ``namo run --animate``).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (gymnasium's API)

    def __init__(
        self,
        params: Params | None = None,
        config: DecisionEnvConfig | None = None,
        proposer: StockProposer | None = None,
        estimator: CostEstimator | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise ParamsError(f"namo/Decision-v0 has no render mode '{render_mode}'")
        self.config = config if config is not None else DecisionEnvConfig()
        check_training_scenes(self.config.scenes)
        self.tier = tier_spec(self.config.tier)
        self.params = self.tier.effective_params(
            params if params is not None else load_params(None)
        )
        st = self.params.stock
        self.proposer = proposer or SearchProposer(
            window_px=st.search_window_px, social_weight_m=st.social_weight_m if st.social else 0.0
        )
        self.estimator = estimator
        self.action_space = spaces.Discrete(2)
        self.observation_space = observation_space(self.config.mask_px)
        self._scenes: dict[str, _SceneCache] = {}
        self._episode: _Episode | None = None

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new episode and run it to its first detection.

        Episodes whose robot meets no box on its way (nothing to decide) are skipped.

        Raises:
            RuntimeError: ``max_draws`` episodes in a row met no box.
        """
        super().reset(seed=seed)
        self._end_episode()
        for _ in range(self.config.max_draws):
            name = self.config.scenes[int(self.np_random.integers(len(self.config.scenes)))]
            episode_seed = 2 * int(self.np_random.integers(2**30)) + int(self.config.heldout)
            if self._start(name, episode_seed):
                ep = self._episode
                assert ep is not None
                return self._observe(ep), dict(ep.info)
        raise RuntimeError(
            f"namo/Decision-v0: {self.config.max_draws} episodes in a row met no box on the way"
        )

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Execute the decision for the current detection; run to the next one or the end."""
        ep = self._episode
        if ep is None:
            raise RuntimeError("namo/Decision-v0: call reset() before step()")
        chosen = int(action)
        if chosen not in (BYPASS, REMOVE):
            raise ValueError(f"namo/Decision-v0: action {action!r} is not 0 or 1")
        decision = action_decision(chosen, ep.options, self.params.robot.speed_mps)
        runner = ep.runner
        runner.apply(ep.detection, decision)
        detection = runner.advance()
        now = _elapsed_s(runner)
        reward = -(now - ep.mark_s)
        ep.steps += 1
        info = {
            **ep.info,
            "action": decision.action,
            "fallback": decision.action != ACTION_NAMES[chosen],
            "step_s": now - ep.mark_s,
        }
        if detection is None:
            record = runner.record
            if not record.success:
                reward -= self.config.failure_penalty_s
            info.update(
                success=record.success,
                failure_reason=record.failure_reason,
                total_s=now,
                first_detection_s=ep.first_detection_s,
                decisions=ep.steps,
            )
            self._end_episode()
            return np.zeros(self.observation_space.shape, np.float32), reward, True, False, info
        ep.detection, ep.mark_s = detection, now
        ep.options = plan_options(detection, runner.context)
        return self._observe(ep), reward, False, False, info

    def close(self) -> None:
        """Close the running episode's world."""
        self._end_episode()

    # ------------------------------------------------------------------ internals

    def _scene(self, name: str) -> _SceneCache:
        cached = self._scenes.get(name)
        if cached is None:
            scene = resolve_scene(name)
            res = self.params.grid.resolution_m
            grid = rasterize_scene(scene, res)
            social = social_cost_map(grid.static, res, self.params.social)
            cached = self._scenes[name] = _SceneCache(scene, grid, social)
        return cached

    def _start(self, name: str, episode_seed: int) -> bool:
        """Build the episode of ``(name, episode_seed)``; True when it reached a detection."""
        sc = self._scene(name)
        clearance = self.tier.start_clearance(self.params)
        start, goal = draw_start_goal(
            sc.scene, sc.grid, clearance, episode_rng(sc.scene.name, episode_seed)
        )
        platform = self.tier.build(sc.scene, self.params, start, episode_seed, False)
        try:
            runner = EpisodeRunner(
                sc.scene,
                "decision_env",
                episode_seed,
                platform,
                self.proposer,
                sc.grid,
                sc.social,
                start,
                goal,
                self.tier.name,
            )
            detection = runner.advance()
        except BaseException:
            platform.close()
            raise
        if detection is None:
            platform.close()
            return False
        now = _elapsed_s(runner)
        info = {"scene": sc.scene.name, "episode_seed": episode_seed}
        options = plan_options(detection, runner.context)
        self._episode = _Episode(runner, platform, detection, options, now, now, info=info)
        return True

    def _observe(self, ep: _Episode) -> np.ndarray:
        return decision_observation(
            ep.detection,
            ep.runner.context,
            ep.options,
            self.config.mask_px,
            self.config.mask_resolution_m,
            self.estimator,
        )

    def _end_episode(self) -> None:
        if self._episode is not None:
            self._episode.platform.close()
            self._episode = None


def _elapsed_s(runner: EpisodeRunner) -> float:
    """The episode's total time so far [s]: simulated execution + wall-clock planning."""
    return runner.world.time_s + runner.s.clock.total_s


def register_decision_env() -> None:
    """Register ``namo/Decision-v0`` with gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point=ENTRY_POINT, nondeterministic=True)

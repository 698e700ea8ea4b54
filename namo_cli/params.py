"""Typed, frozen, validated parameters: ``params.yaml`` -> :class:`Params`.

This is the only module that reads YAML parameters. Every section is a frozen dataclass;
every field carries its unit in its name (``_m``, ``_s``, ``_mps``) and a one-line doc in
its metadata (``namo params`` prints them). Loading rejects, with one line naming the
dotted key: unknown keys, wrong types, out-of-range values, malformed YAML.

Later stages add their own section here; a stage reads only its sections.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args, get_origin, get_type_hints

import yaml

from namo_cli.errors import ParamsError


def _p(default: Any, doc: str, **bounds: float) -> Any:
    """A parameter field: default, one-line doc, and optional ``gt/ge/lt/le`` bounds."""
    if isinstance(default, list):
        default = tuple(default)
    return field(default=default, metadata={"doc": doc, **bounds})


@dataclass(frozen=True)
class GridParams:
    """Rasterisation of scenes into occupancy grids (DESIGN.md section 2)."""

    resolution_m: float = _p(0.025, "cell size [m/px]; 80 px = 2 m as in the paper", gt=0, le=0.2)


@dataclass(frozen=True)
class RobotParams:
    """The holonomic base (the PR2 base is omnidirectional)."""

    radius_m: float = _p(0.25, "robot disc radius [m]; the map is inflated by it", gt=0, le=1.0)
    speed_mps: float = _p(0.5, "cruise speed [m/s]; bypass cost = detour length / speed", gt=0)
    accel_mps2: float = _p(1.0, "linear acceleration limit [m/s^2]", gt=0)
    yaw_rate_radps: float = _p(1.5, "maximum yaw rate [rad/s]", gt=0)


@dataclass(frozen=True)
class SensingParams:
    """Lidar and movable-obstacle detection."""

    lidar_rays: int = _p(360, "number of lidar rays over 360 degrees", ge=8, le=4096)
    lidar_range_m: float = _p(5.0, "lidar maximum range [m]", gt=0)
    detection_range_m: float = _p(
        2.0, "a movable box is detected when a ray hits it within this range [m]", gt=0
    )


@dataclass(frozen=True)
class SocialParams:
    """Social cost map of eq. (2)-(3), after Renault et al. (IROS 2020)."""

    allowance: Literal["half_width", "paper_double"] = _p(
        "half_width",
        "space allowance fed to f_conv: 'half_width' = d_obs (the public code of [4]); "
        "'paper_double' = 2 d_obs (eq. 3 as printed)",
    )
    decay_per_m: float = _p(
        0.95**10,
        "multiplicative decay of the skeleton's cost per metre away from the skeleton "
        "(0.95 per 0.1 m cell in the public code of [4])",
        gt=0,
        le=1,
    )
    f_conv_allowance_m: tuple[float, ...] = _p(
        [0.0, 0.275, 0.45, 0.70, 0.90, 1.20, 1.50],
        "f_conv breakpoints: space allowance [m] (increasing)",
    )
    f_conv_cost: tuple[float, ...] = _p(
        [1.0, 1.0, 0.90, 0.78, 0.70, 0.60, 0.50],
        "f_conv values at the breakpoints, in [0, 1]; constant beyond the last",
    )

    def __post_init__(self) -> None:
        a, c = self.f_conv_allowance_m, self.f_conv_cost
        if len(a) != len(c) or len(a) < 2:
            raise ParamsError(
                "social.f_conv_allowance_m and social.f_conv_cost must have the same length >= 2"
            )
        if any(b <= a_ for a_, b in itertools.pairwise(a)):
            raise ParamsError("social.f_conv_allowance_m must be strictly increasing")
        if any(not 0.0 <= v <= 1.0 for v in c):
            raise ParamsError("social.f_conv_cost values must lie in [0, 1]")


@dataclass(frozen=True)
class SimParams:
    """The pybullet world (DIRECT, fixed step; see ../shared/notes/pybullet.md)."""

    time_step_s: float = _p(
        1.0 / 60.0, "physics time step [s]; 1/60 matches 1/240 within 1 mm", gt=0, le=0.1
    )
    box_friction: float = _p(0.5, "lateral friction of movable boxes and the ground", ge=0)
    base_max_force_n: float = _p(300.0, "force of each holonomic base joint motor [N]", gt=0)
    grip_max_force_n: float = _p(
        200.0, "force of the pull constraint [N]; must exceed mu m g", gt=0
    )
    arm_motion_s: float = _p(1.0, "simulated time of one load or unload arm motion [s]", ge=0)
    grasp_standoff_m: float = _p(
        0.05, "gap between robot disc and box face when grasping [m]", ge=0
    )
    goal_tolerance_m: float = _p(
        0.1, "path following ends within this distance of the goal [m]", gt=0
    )
    follower_kp: float = _p(2.0, "PID proportional gain on cross-track error [1/s]", ge=0)
    follower_ki: float = _p(0.0, "PID integral gain [1/s^2]", ge=0)
    follower_kd: float = _p(0.1, "PID derivative gain [-]", ge=0)
    lookahead_m: float = _p(0.3, "carrot distance along the path [m]", gt=0)
    pull_lookahead_m: float = _p(
        0.1,
        "carrot distance along a pull's pose path (box travel) [m]; 0.3 cut the pull's "
        "corners and caught boxes on doorway jambs (see sim/pose_follower.py)",
        gt=0,
    )
    episode_budget_s: float = _p(300.0, "simulated time after which an episode fails [s]", gt=0)


@dataclass(frozen=True)
class StockParams:
    """Stock-region proposal (III-B), shared by every proposer and the strategies."""

    window_px: int = _p(80, "side of the local maps M_path, M_enve, M_visi [px] (80 = 2 m)", ge=16)
    step_px: int = _p(2, "one action moves the candidate this far [px] (2 in the paper)", ge=1)
    max_steps: int = _p(30, "N: at most this many policy steps per proposal", ge=1)
    proposer: Literal["search", "sampling", "rl"] = _p(
        "search", "proposer the strategies use: search, sampling or rl (needs train-stock)"
    )
    social: bool = _p(True, "propose with the social cost (w scost) or without (w/o scost)")
    search_window_px: int = _p(
        120, "side of the window the search and sampling baselines cover [px]", ge=16
    )
    dead_end_window_px: int = _p(
        320,
        "a dead end (no detour, no stock pose in the proposer's window) searches again, "
        "visible then known space, in a window this wide [px]; 0: no second search "
        "(namo_cli.strategies.propose_dead_end_stock)",
        ge=0,
    )
    social_weight_m: float = _p(
        1.0,
        "search/sampling w scost: metres of displacement one unit of social cost is worth",
        ge=0,
    )
    sampling_n: int = _p(50, "candidate poses the sampling baseline draws", ge=1)
    rl_config: Literal["paper", "improved"] = _p(
        "improved", "trained configuration the rl proposer loads: paper or improved"
    )
    min_start_goal_m: float = _p(
        2.5, "situations drawn anywhere on a map: start and goal at least this far apart [m]", ge=0
    )
    in_view_test: Literal["way_open", "pulled_open"] = _p(
        "pulled_open",
        "test of a stock pose in view: way_open (the way to the goal stays open from the "
        "translated drop-off) or pulled_open (the removal can be planned and the way stays "
        "open from where its pull really ends, also with the box 3 cm off; the out-of-view "
        "search always uses it)",
    )
    known_space: bool = _p(
        True,
        "when no visible stock pose keeps the way open, propose one in known free space out "
        "of view (namo_cli.stock.known_space)",
    )
    unseen_occupied_p: float = _p(
        0.2,
        "probability that a stock envelope wholly out of view holds an unseen movable",
        ge=0,
        le=1,
    )
    unseen_revisit_s: float = _p(
        10.0,
        "time lost when an unseen stock pose proves occupied (approach, decide again) [s]; "
        "penalty = unseen_occupied_p x unseen share x this",
        ge=0,
    )


@dataclass(frozen=True)
class StockPolicyParams:
    """One configuration of the stock-region policy: ``paper`` = appendix B as printed."""

    algorithm: Literal["ppo", "maskable_ppo"] = _p(
        "ppo", "ppo (SB3) or maskable_ppo (sb3-contrib: refused moves masked in training and use)"
    )
    encoder: Literal["paper", "improved"] = _p(
        "paper", "features extractor: paper (appendix B) or improved (keeps resolution)"
    )
    features_dim: int = _p(64, "width of the encoder's last fully connected layer", ge=1)
    share_features_extractor: bool = _p(
        True,
        "actor and critic share one encoder (in the actor's lr group; the value head at "
        "critic_lr); false = two encoders, one per learning rate, ~2x the training time",
    )
    step_px: int | None = _p(None, "one action moves this far [px]; null = stock.step_px", ge=1)
    feasible_only: bool = _p(
        False, "train only on situations where a valid pose lies within N moves"
    )
    mask_revisits: bool = _p(
        False, "maskable_ppo: also mask moves back to a visited pose (no cycles), train and use"
    )
    steps: int = _p(700_000, "total environment steps of training", ge=1)
    actor_lr: float = _p(3e-4, "actor learning rate (appendix B)", gt=0)
    critic_lr: float = _p(1e-3, "critic learning rate (appendix B)", gt=0)
    terminal_social_weight: float = _p(
        0.0,
        "w scost only: the success step also pays -weight x social cost of the final pose "
        "[reward units = steps]; 0 = eq. (1) as printed (success pays 0)",
        ge=0,
    )


@dataclass(frozen=True)
class ImprovedStockPolicyParams(StockPolicyParams):
    """The ``improved`` configuration: what ../shared/notes/stock-rl.md points to."""

    algorithm: Literal["ppo", "maskable_ppo"] = _p(
        "maskable_ppo",
        "ppo (SB3) or maskable_ppo (sb3-contrib: refused moves masked in training and use)",
    )
    encoder: Literal["paper", "improved"] = _p(
        "improved", "features extractor: paper (appendix B) or improved (keeps resolution)"
    )
    features_dim: int = _p(128, "width of the encoder's last fully connected layer", ge=1)
    step_px: int | None = _p(4, "one action moves this far [px]; null = stock.step_px", ge=1)
    feasible_only: bool = _p(
        True, "train only on situations where a valid pose lies within N moves"
    )
    mask_revisits: bool = _p(
        True, "maskable_ppo: also mask moves back to a visited pose (no cycles), train and use"
    )
    terminal_social_weight: float = _p(
        10.0,
        "w scost only: the success step also pays -weight x social cost of the final pose "
        "[reward units = steps]; 10 = stock.social_weight_m (1 m) / one 4 px move (0.1 m), "
        "the search baseline's trade-off; a departure from eq. (1) as printed",
        ge=0,
    )


@dataclass(frozen=True)
class TrainStockParams:
    """Stage ``train-stock``: PPO on the stock-region environment (III-B, appendix B)."""

    configs: tuple[str, ...] = _p(["paper", "improved"], "configurations to train")
    n_envs: int = _p(8, "parallel environments", ge=1)
    vec_env: Literal["dummy", "subproc"] = _p(
        "dummy", "dummy (one process) or subproc (one process per environment)"
    )
    n_steps: int = _p(256, "PPO rollout length per environment", ge=8)
    batch_size: int = _p(256, "PPO minibatch size", ge=8)
    n_epochs: int = _p(4, "PPO epochs per rollout (4: ~3x faster than 10, same plateau)", ge=1)
    gamma: float = _p(0.99, "discount factor", gt=0, le=1)
    gae_lambda: float = _p(0.95, "GAE lambda", ge=0, le=1)
    clip_range: float = _p(0.2, "PPO clipping", gt=0)
    ent_coef: float = _p(0.01, "entropy bonus", ge=0)
    situations: int = _p(6000, "situations in the training bank", ge=1)
    training_scene_share: float = _p(
        0.3,
        "share of situations drawn on Fig. 5's four training cases (rest: procedural)",
        ge=0,
        le=1,
    )
    procedural_maps: int = _p(200, "procedural maps the training bank draws on", ge=0)
    validation_situations: int = _p(
        200, "held-out procedural situations for the training curve's success rate", ge=1
    )
    validate_every_steps: int = _p(50_000, "steps between two points of the curve", ge=1)
    checkpoint_every_steps: int = _p(100_000, "steps between two checkpoints", ge=1)
    torch_threads: int = _p(1, "torch CPU threads per training process", ge=1)
    jobs: int = _p(
        2, "policies trained at once, one process each (1 = in the stage's process)", ge=1
    )
    paper: StockPolicyParams = field(default_factory=StockPolicyParams)
    improved: ImprovedStockPolicyParams = field(default_factory=ImprovedStockPolicyParams)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.configs) - {"paper", "improved"})
        if unknown or not self.configs:
            raise ParamsError(
                f"train_stock.configs must list paper and/or improved, got {list(self.configs)}"
            )


@dataclass(frozen=True)
class EvalStockParams:
    """Stage ``eval-stock``: Table I on unseen situations, and generalisation."""

    n: int = _p(300, "test situations on the Fig. 4 environments (paper: 300)", ge=1)
    scenes: tuple[str, ...] = _p(["pybullet_1", "pybullet_2"], "the test environments")
    heldout_n: int = _p(300, "test situations on held-out procedural maps", ge=0)
    heldout_maps: int = _p(100, "held-out procedural maps (a seed stream of their own)", ge=1)
    torch_threads: int = _p(1, "torch CPU threads while timing proposals (APT on one core)", ge=1)


@dataclass(frozen=True)
class ProceduralParams:
    """The seeded generator of random indoor layouts (rooms, corridors, doors)."""

    width_m: float = _p(8.0, "layout width [m]", gt=2, le=50)
    height_m: float = _p(6.0, "layout height [m]", gt=2, le=50)
    corridor_width_min_m: float = _p(0.8, "narrowest corridor [m]", gt=0)
    corridor_width_max_m: float = _p(1.6, "widest corridor [m]", gt=0)
    door_width_m: float = _p(0.9, "door opening [m]", gt=0)
    wall_thickness_m: float = _p(0.1, "interior wall thickness [m]", gt=0)
    box_size_min_m: float = _p(0.3, "smallest movable box side [m]", gt=0)
    box_size_max_m: float = _p(0.5, "largest movable box side [m]", gt=0)
    clutter_max: int = _p(3, "at most this many static clutter blocks per layout", ge=0, le=50)
    boxes: int = _p(1, "movable boxes placed on the shortest path", ge=1, le=5)

    def __post_init__(self) -> None:
        if self.corridor_width_min_m > self.corridor_width_max_m:
            raise ParamsError("maps.procedural.corridor_width_min_m exceeds corridor_width_max_m")
        if self.box_size_min_m > self.box_size_max_m:
            raise ParamsError("maps.procedural.box_size_min_m exceeds box_size_max_m")


@dataclass(frozen=True)
class MapsParams:
    """Stage ``generate-maps``: rasterise every scene and preview it."""

    random_count: int = _p(0, "procedural layouts to add beside the paper's scenes", ge=0)
    procedural: ProceduralParams = field(default_factory=ProceduralParams)


@dataclass(frozen=True)
class CostParams:
    """The removal-time estimator's input (III-C): three masks centred on the robot.

    Window: 40 px x 0.225 m = 9 m, centred on the robot. The box centre is at most
    detection range + half diagonal (2.0 + 0.35 m) from the robot, so a stock pose up to
    ~1.8 m beyond it (box footprint included) still fits in the worst direction.
    """

    model: Literal[
        "linear", "gbt", "gbt_geom", "linear_lengths", "linear_geom", "linear_baseline",
        "mean", "cnn",
    ] = _p(
        "linear",
        "the removal-time estimator `ours` uses: linear (ridge on 22 features known before "
        "acting, planned lengths included; the default: it meets the cross-validation "
        "targets on both tiers and transfers to the benchmark) | gbt (gradient-boosted trees "
        "on the same features: best cross-validated on pybullet, biased on Table II's d) | "
        "linear_lengths (a line through the planned lengths) | linear_baseline (a line "
        "through stock move and robot-box distance) | gbt_geom / linear_geom (no motion "
        "plan) | mean | cnn (appendix C as printed)",
    )  # fmt: skip
    target: Literal["execution_s", "total_s"] = _p(
        "execution_s",
        "what the estimator learns: execution_s (simulated, reproducible; planning enters "
        "the decision as measured) | total_s (planning + execution, as the paper)",
    )
    mask_px: int = _p(40, "side of the three cost masks [px] (40 in appendix C)", ge=8)
    mask_resolution_m: float = _p(
        0.225,
        "cell side of the cost masks [m/px], a multiple of grid.resolution_m; 40 px x "
        "0.225 m = 9 m, so robot, box (<= 2.35 m away) and stock pose always fit",
        gt=0,
    )


@dataclass(frozen=True)
class DecisionParams:
    """The decision of `ours` (eq. (4)-(5)), beyond the paper."""

    boxes_in_view: bool = _p(
        True,
        "cost each option's path to the goal with the boxes in view it would touch: the "
        "better of re-planning around them and one more removal each "
        "(namo_cli/boxes_in_view.py); false: the paper's one-step estimates",
    )
    rest_from: Literal["pull_end", "translated"] = _p(
        "pull_end",
        "where eq. (5)'s rest of the way starts: the end of the removal's planned pull "
        "(where the robot will stand), or the grasp offset translated to the stock pose "
        "(the estimate before the pull is planned; 0.15-0.67 m off in Table II)",
    )


@dataclass(frozen=True)
class CollectCostsParams:
    """Stage ``collect-costs``: real removals in pybullet -> the removal-time dataset."""

    n: int = _p(
        1000,
        "samples in the dataset (the paper: 100; its row is on the learning curve); a rerun "
        "with more continues",
        ge=1,
    )
    workers: int = _p(2, "parallel worker processes (each its own pybullet client)", ge=1)
    tier: Literal["simple", "realistic"] = _p(
        "simple", "simulation tier of the samples (and of the network train-cost trains)"
    )
    scenes: tuple[str, ...] = _p(
        [
            "train_1",
            "train_2",
            "train_3",
            "train_4",
            *(f"borderline_s9_{i:03d}" for i in range(12)),
            *(f"doorways_s9_{i:03d}" for i in range(8)),
            *(f"corridor_alcove_s9_{i:03d}" for i in range(4)),
        ],
        "scenes samples are drawn on (training layouts and layout families at seed 9, whose "
        "benchmark sets are drawn at seed 0; never the evaluation ones)",
    )
    procedural_maps: int = _p(
        20, "procedural layouts (maps.procedural, own seed stream) added to the scenes", ge=0
    )
    box_size_min_m: float = _p(0.3, "smallest side of the placed box [m]", gt=0)
    box_size_max_m: float = _p(0.5, "largest side of the placed box [m]", gt=0)
    box_yaw_max_rad: float = _p(0.0, "box yaw drawn in [0, this] [rad]", ge=0, le=1.5708)
    removal_budget_s: float = _p(60.0, "simulated time after which a removal fails [s]", gt=0)
    stock_tolerance_m: float = _p(
        0.1, "a removal succeeds when the box rests this close to its stock pose [m]", gt=0
    )
    max_draws: int = _p(300, "attempts at drawing a usable situation per sample", ge=1)
    repeats: int = _p(
        1,
        "runs of each drawn situation (sample i is situation i // repeats, its noise seeded "
        "by i): > 1 measures the realistic tier's noise floor",
        ge=1,
    )

    def __post_init__(self) -> None:
        if self.box_size_min_m > self.box_size_max_m:
            raise ParamsError("collect_costs.box_size_min_m exceeds box_size_max_m")
        if not self.scenes:
            raise ParamsError("collect_costs.scenes must name at least one scene")


@dataclass(frozen=True)
class TrainCostParams:
    """Stage ``train-cost``: the CNN removal-time estimator (III-C, appendix C)."""

    epochs: int = _p(500, "training epochs (appendix C: 500)", ge=1)
    lr: float = _p(1e-3, "Adam learning rate (appendix C: 0.001)", gt=0)
    batch_size: int = _p(8, "minibatch size", ge=2)
    weight_decay: float = _p(0.0, "Adam weight decay", ge=0)
    loss: Literal["l1", "mse"] = _p(
        "l1", "training loss on the normalised time (l1: d_abs is what is judged)"
    )
    augment: bool = _p(
        True,
        "train on the 8 rotations/flips of each sample (the grid planners are symmetric "
        "under them); beyond the paper",
    )
    tta: bool = _p(
        False,
        "predict the mean over the 8 rotations/flips of the masks (stored in the "
        "checkpoint; the estimator does the same): more accurate, ~3x slower; beyond the paper",
    )
    test_fraction: float = _p(
        0.2, "held-out share, split by sample seed (paper: 20/100)", gt=0, lt=1
    )
    cv_folds: int = _p(5, "folds of the cross-validation (0 = none)", ge=0)
    torch_threads: int = _p(1, "torch CPU threads during training", ge=1)
    network_max_n: int = _p(
        200,
        "largest learning-curve size the network families are cross-validated at in the "
        "estimator comparison (CPU time grows with n; 0 = no limit)",
        ge=0,
    )


@dataclass(frozen=True)
class BenchmarkParams:
    """Stage ``benchmark``: every strategy on the same seeded draws (Tables II and III)."""

    n: int = _p(100, "episodes per environment and strategy, pybullet tier (paper: 100)", ge=1)
    n_realistic: int = _p(10, "episodes per environment and strategy, realistic tier (10)", ge=1)
    envs: tuple[str, ...] = _p(["a", "b", "c", "d", "e", "f"], "pybullet-tier environments")
    envs_realistic: tuple[str, ...] = _p(["A", "B", "C"], "realistic-tier environments")
    strategies: tuple[str, ...] = _p(
        ["bypass", "removal", "detour_first", "ours", "oracle"],
        "strategies, in the tables' order (detour_first: namosim's agent, beyond the paper)",
    )
    oracle_max_depth: int = _p(
        6,
        "decisions the oracle searches both ways; later ones are finished by priority "
        "removal and by detour-first, the faster kept (<= 2^(depth+1) runs; exhaustive "
        "on Tables II-III)",
        ge=0,
    )
    workers: int = _p(0, "worker processes; 0 = the CPU count", ge=0)


@dataclass(frozen=True)
class RealisticParams:
    """The realistic tier (paper IV-B, Gazebo + Jackal there): a differential-drive base
    and the noise sources, each switched off by 0. Its episodes end on ``sim.episode_budget_s``.
    """

    radius_m: float = _p(
        0.25, "base disc radius [m]: the Jackal is 0.51 x 0.43 m, its length as diameter", gt=0
    )
    speed_mps: float = _p(0.5, "cruise speed [m/s] (the Jackal tops out at 2.0)", gt=0)
    accel_mps2: float = _p(1.0, "linear acceleration limit [m/s^2]", gt=0)
    yaw_rate_radps: float = _p(1.5, "largest commanded yaw rate [rad/s]", gt=0)
    yaw_accel_radps2: float = _p(3.0, "yaw acceleration limit [rad/s^2]", gt=0)
    turn_efficiency: float = _p(
        0.6,
        "share of the commanded yaw rate a skid-steer turn achieves (wheel slip; the "
        "pybullet Husky reached 0.31-0.37)",
        gt=0,
        le=1,
    )
    lidar_range_std_m: float = _p(0.02, "lidar range noise, std [m]", ge=0)
    localisation_drift_m: float = _p(
        0.02, "pose-estimate drift, stationary std per axis [m] (a bounded random walk)", ge=0
    )
    localisation_drift_rad: float = _p(0.015, "heading-estimate drift, stationary std [rad]", ge=0)
    localisation_drift_tau_s: float = _p(10.0, "correlation time of the drift [s]", gt=0)
    localisation_jitter_m: float = _p(0.01, "pose-estimate jitter per update, std [m]", ge=0)
    localisation_jitter_rad: float = _p(0.005, "heading jitter per update, std [rad]", ge=0)
    localisation_rate_hz: float = _p(10.0, "pose-estimate updates per second [Hz]", gt=0)
    box_pose_std_m: float = _p(0.02, "box-pose estimate noise per axis, std [m]", ge=0)
    box_yaw_std_rad: float = _p(0.03, "box-yaw estimate noise, std [rad]", ge=0)
    command_noise: float = _p(
        0.1, "velocity-command noise: relative std of executed v and omega [-]", ge=0
    )
    command_noise_tau_s: float = _p(0.5, "correlation time of the command noise [s]", gt=0)
    load_failure_prob: float = _p(0.1, "probability that one load attempt fails", ge=0, le=1)
    slip_prob: float = _p(0.1, "probability that the box slips off during one pull", ge=0, le=1)
    grasp_tolerance_m: float = _p(
        0.05, "a load fails when the gripper misses the real box face by more than this [m]", ge=0
    )
    max_load_attempts: int = _p(3, "load attempts per removal before it counts as failed", ge=1)
    forced_load_failures: int = _p(0, "the first k load attempts of an episode fail (tests)", ge=0)
    forced_slips: int = _p(0, "the first k pulls of an episode slip halfway (tests)", ge=0)
    slip_scatter_m: float = _p(0.05, "where a slipped box lands: std of its offset [m]", ge=0)
    pregrasp_m: float = _p(0.3, "straight docking approach before a grasp [m]", ge=0)
    planning_margin_m: float = _p(
        0.04, "clearance kept beyond the radius when planning [m] (simple tier: 0.03)", ge=0
    )
    max_replans: int = _p(3, "re-plans from where the robot is after it got stuck", ge=0)
    decision_margin_m: float = _p(
        0.04,
        "extra clearance decisions plan with (stock poses, detours) [m], so that a box put "
        "down a few cm off its stock pose still leaves the path open",
        ge=0,
    )
    traverse_slowdown: float = _p(
        0.028,
        "what the noise adds to the drive's time, as a share of its noise-free rollout: "
        "the traverse estimate is rollout x (1 + this) (measured by namo calibrate-drive "
        "on development layouts)",
        ge=0,
        le=1,
    )


@dataclass(frozen=True)
class PeopleParams:
    """Pedestrians (a platform option of both tiers, :mod:`namo_cli.people`): people walk
    between the scene's waypoints (doors, corridor ends) by the social force model; the
    robot waits or slows for them and a pull pauses. ``level: none`` leaves every episode
    exactly as without this section."""

    level: Literal["none", "light", "busy"] = _p(
        "none", "how many people walk: none, light or busy (the densities below)"
    )
    light_per_100m2: float = _p(3.0, "people per 100 m^2 of free floor at 'light'", ge=0)
    busy_per_100m2: float = _p(10.0, "people per 100 m^2 of free floor at 'busy'", ge=0)
    min_count: int = _p(1, "at least this many people at light and busy", ge=0)
    max_count: int = _p(40, "at most this many people", ge=0)
    speed_min_mps: float = _p(1.0, "slowest desired walking speed [m/s]", gt=0)
    speed_max_mps: float = _p(1.4, "fastest desired walking speed [m/s]", gt=0)
    radius_m: float = _p(0.25, "person disc radius [m]", gt=0)
    spawn_clearance_m: float = _p(
        1.0, "no one starts closer than this to the robot's start [m]", ge=0
    )
    safety_margin_m: float = _p(
        0.15,
        "the robot (and a carried box) never moves towards a person closer than this gap "
        "[m]; it brakes at its acceleration limit to stop short of it",
        ge=0,
    )
    realistic_follower: Literal["creep", "guard", "dwa"] = _p(
        "creep",
        "realistic tier among people: creep (the default: drive_path under the motion "
        "guard, which waits, backs away, and creeps at creep_speed_mps up to "
        "creep_margin_m from a person rather than stand), guard (the same, never creeping) "
        "or dwa (namo_cli/people/dwa_drive.py: also steps aside; in busy B/C it held the "
        "robot back 2-15x less but won no success and touched walls more)",
    )
    creep_speed_mps: float = _p(
        0.1,
        "realistic_follower creep: the speed [m/s] at which the robot may still close in on "
        "a person nearer than safety_margin_m, down to creep_margin_m",
        ge=0,
    )
    creep_margin_m: float = _p(
        0.05, "realistic_follower creep: the gap [m] creeping stops at", ge=0
    )
    yield_after_s: float = _p(
        5.0,
        "a wait of the robot (no box held) this long turns into backing away from the "
        "nearest person [s]; 0 = never",
        ge=0,
    )
    yield_speed_mps: float = _p(0.2, "speed of backing away [m/s]", gt=0)
    pocket_after_s: float = _p(
        5.0,
        "simple tier: a standoff with a person this long (the robot waiting, no progress) "
        "sends the robot to the nearest place off that person's route to let them by [s]; "
        "0 = never (namo_cli/people/pocket.py)",
        ge=0,
    )
    stuck_replans: int = _p(
        3,
        "simple tier, people walking: re-plans from where the robot is after people left it "
        "stuck (the holonomic base is never stuck otherwise; the realistic tier's are "
        "realistic.max_replans)",
        ge=0,
    )
    delay_k_s_m: float = _p(
        6.5,
        "the decision's expected delay among people: k x measured density [1/m^2] x "
        "distance [m], in [s]; k in [s m], calibrated on 40 borderline layouts "
        "(namo_cli/people/density.py); 0 = the decision ignores people",
        ge=0,
    )

    def __post_init__(self) -> None:
        if self.speed_min_mps > self.speed_max_mps:
            raise ParamsError("people: need speed_min_mps <= speed_max_mps")
        if self.min_count > self.max_count:
            raise ParamsError("people: need min_count <= max_count")

    def count(self, free_area_m2: float) -> int:
        """People at this level on ``free_area_m2`` [m^2] of free floor."""
        if self.level == "none":
            return 0
        density = self.light_per_100m2 if self.level == "light" else self.busy_per_100m2
        return int(min(self.max_count, max(self.min_count, round(density * free_area_m2 / 100))))


@dataclass(frozen=True)
class PeopleBenchParams:
    """Stage ``people``: Table V (beyond the paper), the strategies among pedestrians, and
    the delay each stock pose imposes on the people who walk past it afterwards."""

    envs: tuple[str, ...] = _p(["a", "b", "c", "d", "e", "f"], "scenes (corridors)")
    levels: tuple[str, ...] = _p(["none", "light", "busy"], "people.level of each row group")
    social: tuple[bool, ...] = _p([True, False], "stock.social of each row group (w/ w/o scost)")
    strategies: tuple[str, ...] = _p(
        ["bypass", "removal", "ours", "oracle"],
        "strategies (bypass runs only w scost: "
        "it never places a box, so the social cost cannot change it)",
    )
    n: int = _p(100, "episodes per scene, level, social setting and strategy", ge=1)
    tier: Literal["simple", "realistic"] = _p("simple", "the platform")
    delay_level: Literal["light", "busy"] = _p(
        "busy", "how many people walk past a stock pose in the delay study"
    )
    delay_duration_s: float = _p(120.0, "walk measured after each removal [s]", gt=0)
    delay_warmup_s: float = _p(10.0, "walk discarded before it [s]", ge=0)
    delay_seeds: int = _p(3, "crowd seeds per stock pose (paired across conditions)", ge=1)
    workers: int = _p(0, "worker processes; 0 = the CPU count", ge=0)

    def __post_init__(self) -> None:
        bad = sorted(set(self.levels) - {"none", "light", "busy"})
        if bad or not self.levels:
            raise ParamsError(f"people_bench.levels must be none, light or busy, got {bad}")


@dataclass(frozen=True)
class CalibrateDriveParams:
    """Stage ``calibrate-drive``: the realistic drive's time against its noise-free
    rollout, on development layouts with their boxes taken out (never the benchmark's:
    the family sets of ``namo benchmark`` are drawn with seed 0)."""

    families: tuple[str, ...] = _p(
        ["borderline", "doorways", "corridor_alcove", "stools"], "layout families"
    )
    scene_seed: int = _p(9, "seed of the family draws (0 is the benchmark's own)", ge=1)
    n: int = _p(30, "layouts per family", ge=1)
    seeds: int = _p(2, "start/goal draws (and noise seeds) per layout", ge=1)
    workers: int = _p(0, "worker processes; 0 = the CPU count", ge=0)


@dataclass(frozen=True)
class Params:
    """All parameters, one section per concern or stage."""

    seed: int = _p(0, "master seed; every stage derives its generators from it", ge=0)
    profile: Literal["paper", "quick"] = _p(
        "paper", "which budgets these are: 'paper' (the paper's scale) or 'quick' (small)"
    )
    grid: GridParams = field(default_factory=GridParams)
    robot: RobotParams = field(default_factory=RobotParams)
    sensing: SensingParams = field(default_factory=SensingParams)
    social: SocialParams = field(default_factory=SocialParams)
    maps: MapsParams = field(default_factory=MapsParams)
    sim: SimParams = field(default_factory=SimParams)
    stock: StockParams = field(default_factory=StockParams)
    train_stock: TrainStockParams = field(default_factory=TrainStockParams)
    eval_stock: EvalStockParams = field(default_factory=EvalStockParams)
    cost: CostParams = field(default_factory=CostParams)
    decision: DecisionParams = field(default_factory=DecisionParams)
    collect_costs: CollectCostsParams = field(default_factory=CollectCostsParams)
    train_cost: TrainCostParams = field(default_factory=TrainCostParams)
    benchmark: BenchmarkParams = field(default_factory=BenchmarkParams)
    realistic: RealisticParams = field(default_factory=RealisticParams)
    people: PeopleParams = field(default_factory=PeopleParams)
    people_bench: PeopleBenchParams = field(default_factory=PeopleBenchParams)
    calibrate_drive: CalibrateDriveParams = field(default_factory=CalibrateDriveParams)

    def section(self, name: str) -> Any:
        """A section by name, e.g. ``params.section("robot")``."""
        return getattr(self, name)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested data (tuples as lists), e.g. for ``meta.json``."""
        return _plain(dataclasses.asdict(self))


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


# --------------------------------------------------------------------------- loading


PROFILES: tuple[str, ...] = ("paper", "quick")


def _read_yaml_mapping(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ParamsError(f"parameter file {path} not found")
    try:
        loaded = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ParamsError(f"{path}: malformed YAML{where}") from exc
    except UnicodeDecodeError as exc:
        raise ParamsError(f"{path}: not a text file") from exc
    if loaded is None:
        return {}
    if not isinstance(loaded, dict):
        raise ParamsError(f"{path}: expected a mapping of sections at the top level")
    return loaded


def _merge(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def load_params(
    path: Path | None,
    overrides: list[str] | tuple[str, ...] = (),
    profile: str | None = None,
) -> Params:
    """Load ``params.yaml`` (or the defaults), a profile on top, then the ``--set``s.

    Args:
        path: The YAML file; ``None`` uses the built-in defaults (the paper's values).
        overrides: ``key=value`` strings with dotted keys, e.g. ``robot.speed_mps=0.4``;
            the value is parsed as YAML (``0.4``, ``true``, ``[1, 2]``).
        profile: ``paper`` (nothing changes) or ``quick``: the packaged
            ``namo_cli/profiles/quick.yaml`` overrides (small budgets, NOT the paper's
            scale; ``profile`` in the result says which).

    Returns:
        The validated, frozen parameters.

    Raises:
        ParamsError: One line naming the file or key at fault.
    """
    data: dict[str, Any] = {} if path is None else _read_yaml_mapping(path)
    if profile is not None and profile != "paper":
        if profile not in PROFILES:
            raise ParamsError(f"unknown profile '{profile}' (known: {', '.join(PROFILES)})")
        from importlib import resources

        text = (resources.files("namo_cli") / "profiles" / f"{profile}.yaml").read_text("utf-8")
        data = _merge(data, yaml.safe_load(text) or {})
    for item in overrides:
        _apply_override(data, item)
    return from_dict(Params, data)


def with_overrides(params: Params, overrides: list[str] | tuple[str, ...]) -> Params:
    """``params`` with ``key=value`` overrides applied, validated like ``--set``."""
    data = params.to_dict()
    for item in overrides:
        _apply_override(data, item)
    return from_dict(Params, data)


def _apply_override(data: dict[str, Any], item: str) -> None:
    key, sep, raw = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ParamsError(f"--set expects key=value, got {item!r}")
    _check_known_key(key)
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError as exc:
        raise ParamsError(f"--set {key}: value {raw!r} is not valid YAML") from exc
    node = data
    parts = key.split(".")
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = {}
            node[part] = child
        node = child
    node[parts[-1]] = value


def _check_known_key(dotted: str) -> None:
    cls: Any = Params
    for part in dotted.split("."):
        if not (
            dataclasses.is_dataclass(cls) and part in {f.name for f in dataclasses.fields(cls)}
        ):
            raise ParamsError(f"--set: unknown parameter '{dotted}'")
        cls = get_type_hints(cls)[part]


def from_dict(cls: type, data: Any, prefix: str = "") -> Any:
    """Build dataclass ``cls`` from nested plain data, validating every key.

    Raises:
        ParamsError: naming the dotted key that is unknown, mistyped or out of range.
    """
    where = prefix.rstrip(".") or "params"
    if not isinstance(data, dict):
        raise ParamsError(f"{where}: expected a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ParamsError(f"unknown parameter '{prefix}{unknown[0]}'")
    hints = get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        key = f"{prefix}{name}"
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            kwargs[name] = from_dict(hint, value, key + ".")
            continue
        kwargs[name] = _coerce(key, hint, value)
        _check_bounds(key, kwargs[name], fields[name].metadata)
    try:
        return cls(**kwargs)
    except ParamsError:
        raise
    except (TypeError, ValueError) as exc:
        raise ParamsError(f"{where}: {exc}") from exc


def _coerce(key: str, hint: Any, value: Any) -> Any:
    origin = get_origin(hint)
    if origin is Literal:
        choices = get_args(hint)
        if value not in choices:
            raise ParamsError(f"parameter '{key}' must be one of {list(choices)}, got {value!r}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(hint) if a is not type(None)]
        if value is None:
            return None
        return _coerce(key, args[0], value)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ParamsError(f"parameter '{key}' must be a list, got {value!r}")
        (item_type, _ellipsis) = get_args(hint)
        return tuple(_coerce(f"{key}[{i}]", item_type, v) for i, v in enumerate(value))
    if hint is bool:
        if not isinstance(value, bool):
            raise ParamsError(f"parameter '{key}' must be true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamsError(f"parameter '{key}' must be an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParamsError(f"parameter '{key}' must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ParamsError(f"parameter '{key}' must be finite, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ParamsError(f"parameter '{key}' must be a string, got {value!r}")
        return value
    raise ParamsError(f"parameter '{key}' has an unsupported type {hint}")  # pragma: no cover


def _check_bounds(key: str, value: Any, meta: Any) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return
    tests = {
        "gt": (lambda v, b: v > b, ">"),
        "ge": (lambda v, b: v >= b, ">="),
        "lt": (lambda v, b: v < b, "<"),
        "le": (lambda v, b: v <= b, "<="),
    }
    for name, (ok, sign) in tests.items():
        if name in meta and not ok(value, meta[name]):
            raise ParamsError(f"parameter '{key}' must be {sign} {meta[name]}, got {value!r}")


def describe(cls: type = Params, prefix: str = "") -> list[tuple[str, str, str]]:
    """Every parameter as ``(dotted key, default, doc)``, for ``namo params``."""
    rows: list[tuple[str, str, str]] = []
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            rows.extend(describe(hints[f.name], f"{prefix}{f.name}."))
        else:
            default = f.default if f.default is not dataclasses.MISSING else ""
            rows.append((f"{prefix}{f.name}", repr(_plain(default)), f.metadata.get("doc", "")))
    return rows

"""Training and judging a ``namo/Decision-v0`` policy: PPO, baselines, learning curve.

* :func:`train_decision_policy`: SB3's PPO (``MlpPolicy``, CPU, one process, one torch
  thread) on :class:`~namo_cli.experiments.decision_env.DecisionEnv` with the training
  seeds (even episode seeds), written as a policy file
  (:mod:`namo_cli.experiments.decision_policy`). It returns every training episode's
  return and, every ``curve_every`` steps, the greedy policy's mean return on a fixed set
  of held-out episodes (odd episode seeds) beside always-bypass and always-remove on the
  same episodes: the learning curve.
* :func:`evaluate_decision_policies`: mean episode return of several policies on the
  same held-out episodes, paired, so differences are measured on identical situations.
* :func:`save_learning_curve`: the curve as a PNG; :func:`run_decision_experiment`:
  train, evaluate and draw, into one folder.

PPO sees rewards divided by ``reward_scale_s`` (the value head then regresses O(1)
targets, and SB3's gradient-norm clip does not starve the policy); the curve and the
evaluation report them in seconds. ``gamma`` is 1: the objective is the episode's total
time, not a discounted one.
"""

from __future__ import annotations

import io
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from namo_cli.artifacts import atomic_path, write_json
from namo_cli.cost.training import torch_threads
from namo_cli.errors import ParamsError
from namo_cli.experiments.decision_env import (
    BYPASS,
    DEFAULT_SCENES,
    OBSERVATION_SCALARS,
    REMOVE,
    DecisionEnv,
    DecisionEnvConfig,
)
from namo_cli.experiments.decision_policy import (
    ACTIVATIONS,
    DecisionPolicyInfo,
    DecisionPolicyStrategy,
    add_policy_info,
)
from namo_cli.params import Params

if TYPE_CHECKING:
    from namo_cli.cost.estimator import CostEstimator

#: A policy for evaluation: observation -> action (0 bypass, 1 remove).
PolicyFn = Callable[[np.ndarray], int]
#: Held-out episodes are ``reset(seed=HELDOUT_SEED + k)`` unless told otherwise.
HELDOUT_SEED = 100_000


@dataclass(frozen=True)
class DecisionTrainingConfig:
    """PPO's settings for the decision (the ``decision_env.ppo`` params section).

    A few thousand decisions fit in the ~10-minute budget (an episode is 0.2-1.5 s of
    one core), so updates are small and frequent.

    Attributes:
        n_steps: Environment steps per rollout.
        batch_size: Minibatch size.
        n_epochs: Passes over each rollout.
        learning_rate: Adam's step size.
        gamma: Discount (1: the total time).
        gae_lambda: GAE's lambda.
        clip_range: PPO's clip.
        ent_coef: Entropy bonus.
        net_arch: Hidden layer widths of the actor and of the critic.
        activation: ``tanh`` or ``relu``.
        reward_scale_s: Rewards are divided by this [s] for PPO.
        torch_threads: Torch intra-op threads.
    """

    n_steps: int = 64
    batch_size: int = 32
    n_epochs: int = 10
    learning_rate: float = 1e-3
    gamma: float = 1.0
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.01
    net_arch: tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    reward_scale_s: float = 30.0
    torch_threads: int = 1

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATIONS:
            raise ParamsError(f"decision_env.ppo.activation must be one of {list(ACTIVATIONS)}")
        if self.n_steps < 2 or self.batch_size < 2 or self.reward_scale_s <= 0:
            raise ParamsError("decision_env.ppo: n_steps, batch_size >= 2, reward_scale_s > 0")


def always(action: int) -> PolicyFn:
    """The policy that always takes ``action`` (:data:`BYPASS` or :data:`REMOVE`)."""
    return lambda obs: action


def baseline_policies() -> dict[str, PolicyFn]:
    """``always_bypass`` and ``always_remove``."""
    return {"always_bypass": always(BYPASS), "always_remove": always(REMOVE)}


def play_episodes(env: DecisionEnv, policy: PolicyFn, episodes: int, seed: int) -> dict[str, Any]:
    """``policy`` on episodes ``reset(seed=seed + k)``, ``k < episodes``.

    Returns:
        ``mean``, ``std`` (population) and ``sem`` of the return [s], ``n``,
        ``success_rate``, ``mean_total_s`` (successful episodes), ``remove_share``
        (executed removals / decisions), and per episode ``returns`` and ``scenes``.
    """
    returns, scenes, success, totals = [], [], [], []
    removes = decisions = 0
    for k in range(episodes):
        obs, first = env.reset(seed=seed + k)
        ret, done = 0.0, False
        while not done:
            obs, reward, done, _, info = env.step(policy(obs))
            ret += reward
            removes += info["action"] == "remove"
            decisions += 1
        returns.append(ret)
        scenes.append(first["scene"])
        success.append(bool(info["success"]))
        if info["success"]:
            totals.append(info["total_s"])
    r = np.asarray(returns, dtype=float)
    return {
        "mean": float(r.mean()),
        "std": float(r.std()),
        "sem": float(r.std(ddof=1) / math.sqrt(len(r))) if len(r) > 1 else math.nan,
        "n": len(r),
        "success_rate": float(np.mean(success)),
        "mean_total_s": float(np.mean(totals)) if totals else math.nan,
        "remove_share": removes / max(decisions, 1),
        "returns": [float(x) for x in r],
        "scenes": scenes,
    }


def _paired(results: Mapping[str, dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Mean and standard error of the first policy's per-episode return minus each other's."""
    names = list(results)
    out = {}
    for other in names[1:]:
        d = np.asarray(results[names[0]]["returns"]) - np.asarray(results[other]["returns"])
        sem = float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else math.nan
        out[f"{names[0]} - {other}"] = {"mean": float(d.mean()), "sem": sem}
    return out


def evaluate_decision_policies(
    params: Params,
    policies: Mapping[str, PolicyFn],
    scenes: Sequence[str],
    episodes: int,
    seed: int = HELDOUT_SEED,
    env_config: DecisionEnvConfig | None = None,
    estimator: CostEstimator | None = None,
) -> dict[str, Any]:
    """Every policy on the same held-out episodes (odd episode seeds); ``estimator`` as
    in training.

    Returns:
        Per policy :func:`play_episodes`' result, and ``paired``: the first policy's
        per-episode return minus each other's, mean and standard error [s].
    """
    env_cfg = replace(env_config or DecisionEnvConfig(), scenes=tuple(scenes), heldout=True)
    env = DecisionEnv(params, env_cfg, estimator=estimator)
    try:
        out: dict[str, Any] = {
            name: play_episodes(env, policy, episodes, seed) for name, policy in policies.items()
        }
    finally:
        env.close()
    out["paired"] = _paired(out)
    return out


def train_decision_policy(
    params: Params,
    scenes: Sequence[str],
    steps: int,
    seed: int,
    out_path: Path,
    *,
    env_config: DecisionEnvConfig | None = None,
    config: DecisionTrainingConfig | None = None,
    curve_every: int = 0,
    curve_episodes: int = 0,
    estimator: CostEstimator | None = None,
    on_episode: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Train a decision policy with PPO and write it to ``out_path`` (atomically).

    Args:
        params: Parameters of the episodes.
        scenes: Training scenes (no evaluation scene: see ``check_training_scenes``).
        steps: Environment steps (decisions) to train for.
        seed: Seeds PPO, torch and the env's scene and episode draws.
        out_path: The policy file (``.zip``).
        env_config: The env's other settings (its ``scenes`` and ``heldout`` are replaced).
        config: PPO's settings.
        curve_every: Evaluate the greedy policy every this many steps (rounded up to
            whole rollouts) and at the start; 0: never.
        curve_episodes: Held-out episodes per evaluation (the same ones each time, and
            for the baselines).
        estimator: A removal-time estimator whose c_hat enters the observation (the
            policy then needs it at use); None leaves that entry 0.
        on_episode: Called with each finished training episode's row.

    Returns:
        ``steps``, ``episodes``, ``wall_s``, ``cpu_s``, ``policy`` (the path),
        ``training`` (one row per training episode: ``steps`` so far, ``return`` [s],
        ``total_s``, ``success``, ``scene``), ``heldout`` (one row per evaluation:
        ``steps``, ``mean``, ``sem``), ``heldout_baselines`` (always-bypass and
        always-remove on the same episodes), and the configurations.
    """
    from gymnasium.wrappers import TransformReward
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor

    cfg = config or DecisionTrainingConfig()
    env_cfg = replace(env_config or DecisionEnvConfig(), scenes=tuple(scenes), heldout=False)
    training: list[dict[str, Any]] = []
    heldout: list[dict[str, Any]] = []
    baselines: dict[str, Any] = {}
    check = (
        DecisionEnv(params, replace(env_cfg, heldout=True), estimator=estimator)
        if curve_every > 0
        else None
    )

    def greedy(model: PPO) -> PolicyFn:
        return lambda obs: int(model.predict(obs, deterministic=True)[0])

    class _Curve(BaseCallback):
        next_check = 0

        def _checkpoint(self) -> None:
            if check is None or self.num_timesteps < self.next_check:
                return
            result = play_episodes(check, greedy(self.model), curve_episodes, HELDOUT_SEED)
            heldout.append({"steps": int(self.num_timesteps), **_summary(result)})
            self.next_check = self.num_timesteps + curve_every

        def _on_training_start(self) -> None:
            self._checkpoint()

        def _on_rollout_start(self) -> None:
            self._checkpoint()

        def _on_step(self) -> bool:
            for info, done in zip(self.locals["infos"], self.locals["dones"], strict=True):
                if done and "episode" in info:
                    row = {
                        "steps": int(self.num_timesteps),
                        "return": float(info["episode"]["r"]),
                        "total_s": float(info.get("total_s", math.nan)),
                        "success": bool(info.get("success", False)),
                        "scene": str(info.get("scene", "")),
                    }
                    training.append(row)
                    if on_episode is not None:
                        on_episode(row)
            return True

    wall0, cpu0 = time.perf_counter(), time.process_time()
    with torch_threads(cfg.torch_threads):
        torch.manual_seed(seed)
        env = DecisionEnv(params, env_cfg, estimator=estimator)
        scaled = TransformReward(Monitor(env), lambda r: r / cfg.reward_scale_s)
        arch = list(cfg.net_arch)
        model = PPO(
            "MlpPolicy",
            scaled,
            learning_rate=cfg.learning_rate,
            n_steps=cfg.n_steps,
            batch_size=cfg.batch_size,
            n_epochs=cfg.n_epochs,
            gamma=cfg.gamma,
            gae_lambda=cfg.gae_lambda,
            clip_range=cfg.clip_range,
            ent_coef=cfg.ent_coef,
            policy_kwargs={
                "net_arch": {"pi": arch, "vf": arch},
                "activation_fn": ACTIVATIONS[cfg.activation],
            },
            seed=seed,
            device="cpu",
            verbose=0,
        )
        callback = _Curve()
        try:
            if check is not None:
                for name, policy in baseline_policies().items():
                    result = play_episodes(check, policy, curve_episodes, HELDOUT_SEED)
                    baselines[name] = _summary(result)
            model.learn(total_timesteps=steps, callback=callback)
            callback.next_check = 0
            callback._checkpoint()  # the final policy
        finally:
            scaled.close()
            if check is not None:
                check.close()
        buffer = io.BytesIO()
        model.save(buffer)
    info = DecisionPolicyInfo(
        net_arch=tuple(cfg.net_arch),
        activation=cfg.activation,
        mask_px=env_cfg.mask_px,
        mask_resolution_m=env_cfg.mask_resolution_m,
        scalars=tuple(name for name, _, _ in OBSERVATION_SCALARS),
        uses_estimator=estimator is not None,
        tier=env_cfg.tier,
        scenes=env_cfg.scenes,
        steps_trained=int(model.num_timesteps),
    )
    out_path = Path(out_path)
    with atomic_path(out_path) as tmp:
        tmp.write_bytes(buffer.getvalue())
        add_policy_info(tmp, info)
    return {
        "steps": int(model.num_timesteps),
        "episodes": len(training),
        "wall_s": time.perf_counter() - wall0,
        "cpu_s": time.process_time() - cpu0,
        "policy": str(out_path),
        "seed": seed,
        "training": training,
        "heldout": heldout,
        "heldout_baselines": baselines,
        "ppo": asdict(cfg),
        "env": asdict(env_cfg),
    }


def _summary(result: dict[str, Any]) -> dict[str, Any]:
    return {k: result[k] for k in ("mean", "sem", "n", "success_rate", "remove_share")}


def save_learning_curve(
    path: Path,
    training: dict[str, Any],
    evaluation: dict[str, Any] | None = None,
) -> None:
    """The learning curve as a PNG.

    Left: the greedy policy's mean return on the held-out checkpoint episodes against
    environment steps, with always-bypass and always-remove on the same episodes (the
    three share each episode's draw, so their gaps are paired even where a common
    failure offsets all three). Right: the final evaluation (``evaluation``): mean and
    standard error of each policy, and the paired differences.

    Args:
        path: The PNG.
        training: :func:`train_decision_policy`'s summary.
        evaluation: :func:`evaluate_decision_policies`' result.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"policy": "C0", "always_bypass": "C1", "always_remove": "C2"}
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9.5, 4.0), gridspec_kw={"width_ratios": [2.0, 1.0]})
    checks = training["heldout"]
    if checks:
        n = checks[0]["n"]
        ax.plot(
            [c["steps"] for c in checks],
            [c["mean"] for c in checks],
            "o-",
            color=colours["policy"],
            label=f"PPO (greedy), {n} held-out episodes",
        )
    for name, result in training["heldout_baselines"].items():
        ax.axhline(result["mean"], ls="--", color=colours[name], label=f"{name}, the same episodes")
    ax.set_xlabel("environment steps (decisions)")
    ax.set_ylabel("mean episode return [s]")
    ax.set_title("learning curve", fontsize=10)
    if checks or training["heldout_baselines"]:
        ax.legend(fontsize=7, loc="lower right")
    if evaluation:
        names = sorted((k for k in evaluation if k != "paired"), key=lambda k: (k != "policy", k))
        means = [evaluation[k]["mean"] for k in names]
        sems = [evaluation[k]["sem"] for k in names]
        xs = range(len(names))
        bx.bar(xs, means, yerr=sems, capsize=3, color=[colours.get(k, "C3") for k in names])
        bx.set_xticks(xs, [k.replace("_", "\n") for k in names], fontsize=8)
        for x, m in zip(xs, means, strict=True):
            bx.text(x, m / 2, f"{m:.1f}", ha="center", fontsize=8, color="white")
        lines = [
            f"{pair}: {d['mean']:+.1f} ± {d['sem']:.1f} s"
            for pair, d in evaluation["paired"].items()
        ]
        bx.set_title(f"final, {evaluation[names[0]]['n']} other held-out episodes", fontsize=10)
        bx.set_xlabel("\n".join(lines), fontsize=7)
        bx.set_ylabel("mean episode return [s]")
    fig.suptitle("namo/Decision-v0: PPO against always-bypass and always-remove", fontsize=11)
    fig.tight_layout()
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    plt.close(fig)


def run_decision_experiment(
    params: Params,
    out_dir: Path,
    *,
    scenes: Sequence[str] = DEFAULT_SCENES,
    steps: int = 1280,
    seed: int = 0,
    eval_episodes: int = 90,
    curve_every: int = 128,
    curve_episodes: int = 24,
    env_config: DecisionEnvConfig | None = None,
    config: DecisionTrainingConfig | None = None,
    on_episode: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Train, evaluate against the baselines, draw: ``policy.zip``, ``summary.json`` and
    ``curve.png`` in ``out_dir`` (what a ``train-decision`` stage would write).

    The final evaluation runs on ``eval_episodes`` held-out episodes from seed
    ``HELDOUT_SEED + 10_000`` (disjoint from the checkpoints' episodes).
    """
    out_dir = Path(out_dir)
    cpu0 = time.process_time()
    trained = train_decision_policy(
        params,
        scenes,
        steps,
        seed,
        out_dir / "policy.zip",
        env_config=env_config,
        config=config,
        curve_every=curve_every,
        curve_episodes=curve_episodes,
        on_episode=on_episode,
    )
    strategy = DecisionPolicyStrategy.load(out_dir / "policy.zip")
    cpu1 = time.process_time()
    evaluation = evaluate_decision_policies(
        params,
        {"policy": strategy.action, **baseline_policies()},
        scenes,
        eval_episodes,
        HELDOUT_SEED + 10_000,
        env_config,
    )
    summary = {
        "training": trained,
        "evaluation": evaluation,
        "eval_cpu_s": time.process_time() - cpu1,
        "cpu_s": time.process_time() - cpu0,
    }
    save_learning_curve(out_dir / "curve.png", trained, evaluation)
    write_json(out_dir / "summary.json", summary)
    return summary

"""Benchmark episodes: the task list, one episode as a flat row, and the workers.

Every strategy runs on the same seeded start/goal draws per environment (the draw is a
function of scene and seed only). An episode's row holds the scalar results as columns
and the nested parts of the record (decisions, removals, trajectory) as JSON text, so
the parquet stays portable and pickle-free. A tier's platform may measure more
(:attr:`~namo_cli.platforms.tiers.TierSpec.extra_columns`): those scalars become
columns too, and the whole extra record goes in as JSON.
"""

from __future__ import annotations

import json
import math
import re
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from namo_cli.artifacts import json_safe
from namo_cli.episode import run_episode, warm_up
from namo_cli.experiments.pool import worker_state
from namo_cli.factory import make_proposer, make_strategy
from namo_cli.geometry.social import social_cost_map
from namo_cli.params import Params
from namo_cli.people.pedestrians import PEOPLE_COLUMNS
from namo_cli.platforms.tiers import tier_spec
from namo_cli.scenes.raster import rasterize_scene
from namo_cli.scenes.registry import resolve_scene
from namo_cli.timing import PLANNING_COMPONENTS


@dataclass(frozen=True, order=True)
class EpisodeTask:
    """One benchmark episode: tier, environment, strategy, seed."""

    tier: str
    env: str
    strategy: str
    seed: int

    @property
    def key(self) -> str:
        """A file-name-safe unique key (a scene file path or a plug-in strategy's
        ``package.module:Class`` is folded into a safe name plus a checksum)."""
        return f"{self.tier}__{_safe(self.env)}__{_safe(self.strategy)}__{self.seed:05d}"


def _safe(text: str) -> str:
    if re.fullmatch(r"[A-Za-z0-9_-]+", text):
        return text
    return re.sub(r"[^A-Za-z0-9_-]+", "_", text)[-40:] + f"-{zlib.crc32(text.encode()):08x}"


def episode_tasks(
    tier: str, envs: list[str], strategies: list[str], n: int, first_seed: int = 0
) -> list[EpisodeTask]:
    """Every (env, strategy, seed) of a benchmark, seeds ``first_seed .. first_seed+n-1``."""
    return [
        EpisodeTask(tier, env, strategy, first_seed + k)
        for env in envs
        for strategy in strategies
        for k in range(n)
    ]


def flatten_record(record: dict[str, Any], tier: str) -> dict[str, Any]:
    """An episode record as one row: scalars as columns, nested parts as JSON text."""
    decisions = record["decisions"]
    row: dict[str, Any] = {
        "tier": tier,
        "scene": record["scene"],
        "strategy": record["strategy"],
        "seed": int(record["seed"]),
        "success": bool(record["success"]),
        "failure_reason": record["failure_reason"],
        "failure_detail": record.get("failure_detail", ""),
        "total_s": float(record["total_s"]),
        "planning_s": float(record["planning_s"]),
        "execution_s": float(record["execution_s"]),
        "n_decisions": len(decisions),
        "n_removals": sum(1 for d in decisions if d["action"] == "remove"),
        "actions": ",".join(f"{d['box']}:{d['action']}" for d in decisions),
        "initial_path_m": float(record["initial_path_m"]),
        "path_length_m": float(record["path_length_m"]),
        "start_x_m": float(record["start_xy_m"][0]),
        "start_y_m": float(record["start_xy_m"][1]),
        "goal_x_m": float(record["goal_xy_m"][0]),
        "goal_y_m": float(record["goal_xy_m"][1]),
        "wall_s": float(record["wall_s"]),
        "realtime_factor": float(record["execution_s"]) / max(float(record["wall_s"]), 1e-9),
    }
    for part in PLANNING_COMPONENTS:
        row[f"planning_{part}_s"] = float(record["planning_breakdown_s"].get(part, 0.0))
    for key in ("decisions", "removals", "trajectory_xy_m", "boxes_initial", "boxes_final"):
        row[f"{key.removesuffix('_xy_m')}_json"] = json.dumps(json_safe(record[key]))
    row["initial_path_json"] = json.dumps(record["initial_path_xy_m"])
    extra = record.get("extra") or {}
    extra_columns = tier_spec(tier).extra_columns
    if "people" in extra:  # a benchmark with pedestrians (people.level light or busy)
        extra_columns = (*extra_columns, *PEOPLE_COLUMNS)
    if extra_columns:
        for key in extra_columns:
            value = extra.get(key, math.nan)
            row[key] = float(value) if isinstance(value, (int, float)) else math.nan
        row["extra_json"] = json.dumps(json_safe(extra))
    return row


def record_from_row(row: dict[str, Any]) -> dict[str, Any]:
    """The parts of an episode record a picture needs, back from a row."""
    return {
        "scene": row["scene"],
        "strategy": row["strategy"],
        "seed": int(row["seed"]),
        "success": bool(row["success"]),
        "failure_reason": row["failure_reason"],
        "total_s": float(row["total_s"]),
        "start_xy_m": [row["start_x_m"], row["start_y_m"]],
        "goal_xy_m": [row["goal_x_m"], row["goal_y_m"]],
        "decisions": json.loads(row["decisions_json"]),
        "removals": json.loads(row["removals_json"]),
        "trajectory_xy_m": json.loads(row["trajectory_json"]),
        "boxes_initial": json.loads(row["boxes_initial_json"]),
        "boxes_final": json.loads(row["boxes_final_json"]),
        "initial_path_xy_m": json.loads(row["initial_path_json"]),
    }


class EpisodeWorker:
    """Runs benchmark episodes in one process, caching scenes, social maps, strategies."""

    def __init__(self, params: Params, root: Path) -> None:
        self.params = params
        self.root = root
        self._scenes: dict[str, Any] = {}
        self._social: dict[str, np.ndarray] = {}
        self._strategies: dict[tuple[str, str], Any] = {}
        self._proposer = make_proposer(params, root)
        warm_up(params)

    def run(self, task: EpisodeTask) -> dict[str, Any]:
        """Run one episode; return its row."""
        if task.env not in self._scenes:
            scene = resolve_scene(task.env)
            grid = rasterize_scene(scene, self.params.grid.resolution_m)
            self._scenes[task.env] = scene
            self._social[task.env] = social_cost_map(
                grid.static, self.params.grid.resolution_m, self.params.social
            )
        key = (task.strategy, task.tier)
        if key not in self._strategies:
            self._strategies[key] = make_strategy(task.strategy, self.params, self.root, task.tier)
        record = run_episode(
            self._scenes[task.env],
            self._strategies[key],
            task.seed,
            self.params,
            self._proposer,
            social_cost=self._social[task.env],
            tier=task.tier,
        ).to_dict()
        return flatten_record(record, task.tier)


def init_worker(params: Params, root: str) -> EpisodeWorker:
    """Pool initialiser: one :class:`EpisodeWorker` per process."""
    return EpisodeWorker(params, Path(root))


def run_in_worker(task: EpisodeTask) -> dict[str, Any]:
    """Pool task: run one episode in this process's worker."""
    worker = worker_state()
    assert isinstance(worker, EpisodeWorker), "init_worker was not called"
    return worker.run(task)

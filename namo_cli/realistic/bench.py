"""Benchmark rows of the realistic tier: the simple tier's row plus what only this tier measures.

:class:`RealisticEpisodeWorker` runs a task of either tier (the realistic one through
:func:`~namo_cli.realistic.episode.run_realistic_episode`) and adds, for realistic
episodes, :func:`realistic_columns`: collision and recovery counts as columns, and the
whole ``record.realistic`` (every contact event, every replan) as JSON text.
:func:`failure_notes` turns the rows into the explanation of every failure and the
recovery counts that ``table3.md`` carries under the table.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pandas as pd

from namo_cli.bench import EpisodeTask, EpisodeWorker, _json_safe, flatten_record
from namo_cli.episode import run_episode
from namo_cli.factory import make_strategy
from namo_cli.geometry.social import social_cost_map
from namo_cli.params import Params
from namo_cli.scenes.raster import rasterize_scene
from namo_cli.scenes.registry import resolve_scene

#: Columns :func:`realistic_columns` adds (NaN in simple-tier rows).
REALISTIC_COLUMNS: tuple[str, ...] = (
    "n_collisions",
    "n_carried_contacts",
    "contact_s",
    "load_attempts",
    "load_failures",
    "slips",
    "n_replans",
    "localisation_error_mean_m",
    "localisation_error_max_m",
    "goal_error_m",
)


def realistic_columns(record: dict[str, Any]) -> dict[str, Any]:
    """The realistic tier's scalar results and its JSON part, from an episode record."""
    real = record.get("realistic") or {}
    row: dict[str, Any] = {}
    for key in REALISTIC_COLUMNS:
        value = real.get(key, math.nan)
        row[key] = float(value) if isinstance(value, (int, float)) else math.nan
    row["realistic_json"] = json.dumps(_json_safe(real))
    return row


class RealisticEpisodeWorker(EpisodeWorker):
    """An :class:`EpisodeWorker` that runs realistic-tier tasks in their tier."""

    def run(self, task: EpisodeTask) -> dict[str, Any]:
        """Run one episode; return its row (with the realistic columns for that tier)."""
        if task.tier != "realistic":
            return super().run(task)
        # The base worker's caches, filled the same way.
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
            tier="realistic",
        ).to_dict()
        row = flatten_record(record, task.tier)
        row.update(realistic_columns(record))
        return row


_WORKER: RealisticEpisodeWorker | None = None


def init_realistic_worker(params: Params, root: str) -> None:
    """Process-pool initialiser: one :class:`RealisticEpisodeWorker` per process."""
    global _WORKER  # one worker object per pool process is the point of an initialiser
    _WORKER = RealisticEpisodeWorker(params, Path(root))


def run_in_realistic_worker(task: EpisodeTask) -> dict[str, Any]:
    """Process-pool task: run one episode in this process's worker."""
    assert _WORKER is not None, "init_realistic_worker was not called"
    return _WORKER.run(task)


def failure_notes(frame: pd.DataFrame) -> str:
    """Markdown under Table III: every failed episode with its reason, and recovery counts."""
    lines = ["", "## Failures", ""]
    failed = frame[~frame["success"].astype(bool)]
    if failed.empty:
        lines.append("None: every episode reached its goal.")
    else:
        lines.append("| env | strategy | seed | reason | decisions | sim time (s) |")
        lines.append("| --- | --- | ---: | --- | --- | ---: |")
        for _, r in failed.sort_values(["scene", "strategy", "seed"]).iterrows():
            lines.append(
                f"| {r['scene']} | {r['strategy']} | {int(r['seed'])} | {r['failure_reason']} "
                f"| {r['actions'] or '-'} | {float(r['execution_s']):.1f} |"
            )
    lines += [
        "",
        "## Recovery (beyond the paper)",
        "",
        "Per environment and strategy, summed over its episodes: robot contacts with walls "
        "or boxes (contact onsets), load attempts and failed loads (missed or failed, then "
        "retried), boxes that slipped in transit (re-detected and decided again), re-plans "
        "after getting stuck; and the mean and largest localisation error [m].",
        "",
        "| env | strategy | episodes | collisions | loads | failed loads | slips | re-plans "
        "| loc. error mean / max (m) |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for (scene, strategy), g in frame.groupby(["scene", "strategy"], sort=True):
        lines.append(
            f"| {scene} | {strategy} | {len(g)} | {int(g['n_collisions'].sum())} "
            f"| {int(g['load_attempts'].sum())} | {int(g['load_failures'].sum())} "
            f"| {int(g['slips'].sum())} | {int(g['n_replans'].sum())} "
            f"| {g['localisation_error_mean_m'].mean():.3f} / "
            f"{g['localisation_error_max_m'].max():.3f} |"
        )
    return "\n".join(lines) + "\n"

"""Table V's stock-pose delay study, in parallel and resumable.

Each successful episode that moved a box is one task: the delay crowd walks past every box
it moved (:func:`namo_cli.people.stock_delay.episode_stock_delays`, three worlds per seed).
At ``n = 100`` per cell that is some ten thousand boxes, about a second of CPU each, so the
study runs on the stages' process pool and keeps each task's rows as a part the moment it
finishes (``<part_dir>/<key>.json``, atomically, with the parameters' hash): a rerun asks
only for what is missing, as the benchmark's episodes do. Every task's crowd starts from
the same seed (0), so a box's rows do not depend on which worker ran it or in what order.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from namo_cli.artifacts import write_json
from namo_cli.experiments.pool import run_pool, worker_state
from namo_cli.people.stock_delay import StockDelayConfig, episode_stock_delays, with_count
from namo_cli.progress import progress_bar
from namo_cli.scenes.registry import resolve_scene


@dataclass(frozen=True)
class DelayTask:
    """One episode's moved boxes, to be walked past by the delay crowd.

    Attributes:
        level: The episode's people level.
        social: Whether the episode proposed with the social cost.
        scene: Scene name.
        strategy: Strategy name.
        seed: The episode's draw.
        boxes_initial_json: ``{name: [x, y, yaw]}`` at the start of the episode.
        boxes_final_json: ``{name: [x, y, yaw]}`` at its end.
        count: People in the delay crowd on this scene.
    """

    level: str
    social: bool
    scene: str
    strategy: str
    seed: int
    boxes_initial_json: str
    boxes_final_json: str
    count: int

    @property
    def key(self) -> str:
        """The part's file stem: setting, scene, strategy, seed."""
        setting = f"{self.level}_{'scost' if self.social else 'noscost'}"
        return f"{setting}__{self.scene}__{self.strategy}__{self.seed:05d}"


def delay_tasks(episodes: pd.DataFrame, count_of: Callable[[str], int]) -> list[DelayTask]:
    """The tasks of ``episodes`` (rows with ``level``, ``social``, ``scene``, ``strategy``,
    ``seed`` and the boxes' JSON), in their order; ``count_of(scene)`` sizes the crowd."""
    return [
        DelayTask(
            str(e["level"]),
            bool(e["social"]),
            str(e["scene"]),
            str(e["strategy"]),
            int(e["seed"]),
            str(e["boxes_initial_json"]),
            str(e["boxes_final_json"]),
            int(count_of(str(e["scene"]))),
        )
        for e in episodes.to_dict("records")
    ]


def delay_rows(task: DelayTask, config: StockDelayConfig) -> list[dict[str, Any]]:
    """The rows of one task: one per moved box, with its setting (``level``, ``social``)."""
    scene = resolve_scene(task.scene)
    episode = pd.DataFrame(
        [
            {
                "scene": task.scene,
                "strategy": task.strategy,
                "seed": task.seed,
                "boxes_initial_json": task.boxes_initial_json,
                "boxes_final_json": task.boxes_final_json,
            }
        ]
    )
    rows = episode_stock_delays(episode, lambda _n: scene, with_count(config, task.count), seed=0)
    return [{**row, "level": task.level, "social": task.social} for row in rows]


def _plain(value: Any) -> Any:
    """Python scalars for numpy ones (NaN and infinities kept), so that a row read back
    from its part equals the row as computed."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _init(config: StockDelayConfig) -> StockDelayConfig:
    return config


def _work(task: DelayTask) -> list[dict[str, Any]]:
    config = worker_state()
    assert isinstance(config, StockDelayConfig), "_init was not called"
    return delay_rows(task, config)


def _load(path: Path, digest: str) -> list[dict[str, Any]] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None  # a torn or foreign file: the task is rerun
    if data.get("params_hash") != digest:
        return None
    # JSON keeps keys sorted; the rows come back in the order they were computed in.
    order = data.get("columns", [])
    return [{k: row[k] for k in order if k in row} | row for row in data["rows"]]


def run_stock_delays(
    tasks: list[DelayTask],
    config: StockDelayConfig,
    part_dir: Path,
    digest: str,
    workers: int,
    label: str = "stock-pose delay",
) -> list[dict[str, Any]]:
    """Every task's rows, running only those not kept under ``part_dir`` with ``digest``.

    Args:
        tasks: From :func:`delay_tasks`.
        config: The walk (duration, warm-up, seeds, grid); each task sets its count.
        part_dir: Where each finished task is kept.
        digest: Hash of what the rows depend on (parameters and code); a part with another
            is rerun.
        workers: Processes (1: in this one).
        label: The progress bar's.

    Returns:
        The rows, in the order of ``tasks``.
    """
    done: dict[str, list[dict[str, Any]]] = {}
    for task in tasks:
        part = part_dir / f"{task.key}.json"
        if part.exists() and (rows := _load(part, digest)) is not None:
            done[task.key] = rows
    todo = [t for t in tasks if t.key not in done]

    with progress_bar(label, total=len(tasks)) as advance:
        advance(len(done))

        def keep(task: DelayTask, rows: list[dict[str, Any]]) -> None:
            rows = _plain(rows)
            done[task.key] = rows
            columns = list(rows[0]) if rows else []
            part = {"params_hash": digest, "columns": columns, "rows": rows}
            write_json(part_dir / f"{task.key}.json", part)
            advance()

        if workers <= 1 or len(todo) <= 1:
            for task in todo:
                keep(task, delay_rows(task, config))
        else:
            run_pool(
                todo, _work, keep, workers=workers, init=_init, initargs=(config,), name="people"
            )
    return [row for task in tasks for row in done[task.key]]

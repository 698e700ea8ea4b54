"""Stage ``people``: Table V (beyond the paper), the strategies among pedestrians, and the
delay each stock pose imposes on the people who walk past it afterwards.

For every people level (``people_bench.levels``) and social-cost setting
(``people_bench.social``) the strategies run on the scenes with the same seeded draws as
Table II (the people have their own seed stream: the start and goal are the same at every
level). Episodes are parts under ``artifacts/people/<level>_<scost|noscost>/parts/``
(resumable, like the benchmark's). Then each moved box's final pose is walked past by a
``people_bench.delay_level`` crowd (:mod:`namo_cli.people.stock_delay`), and the stage
writes ``episodes.parquet``, ``stock_delay.parquet``, ``table5.md`` and
``fig_stock_delay.png``.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import pandas as pd

from namo_cli.artifacts import ArtifactPaths, write_parquet, write_text
from namo_cli.experiments.benchmark import episode_tasks
from namo_cli.experiments.people_table import (
    delay_check_markdown,
    delay_pairs,
    fit_delay_k,
    plot_stock_delay,
    social_effect,
    table5_frame,
    table5_markdown,
)
from namo_cli.experiments.stock_delay_runs import delay_tasks, run_stock_delays
from namo_cli.params import Params
from namo_cli.people.stock_delay import StockDelayConfig
from namo_cli.pipeline import write_meta
from namo_cli.scenes.raster import rasterize_scene
from namo_cli.scenes.registry import expand_scene_sets, resolve_scene
from stages.benchmark import params_hash, parse_list, run_tasks

STAGE = "people"


def _setting(params: Params, level: str, social: bool) -> Params:
    people = dataclasses.replace(params.people, level=level)
    stock = dataclasses.replace(params.stock, social=social)
    return dataclasses.replace(params, people=people, stock=stock)


def run(
    params: Params,
    root: Path,
    envs: str | None = None,
    n: int | None = None,
    strategies: str | None = None,
    workers: int | None = None,
) -> dict[str, Any]:
    """Run the people benchmark (resuming), the stock-pose delay study, and Table V.

    Args:
        params: Parameters (``people``, ``people_bench``).
        root: Artifacts root.
        envs: Comma-separated scenes; ``people_bench.envs`` when None.
        n: Episodes per scene, level, social setting and strategy; ``people_bench.n``.
        strategies: Comma-separated strategies; ``people_bench.strategies``.
        workers: Worker processes; ``people_bench.workers`` (0: the CPU count).

    Returns:
        Summary: episodes, moved boxes walked past, the table's path, and per strategy
        the stock delay with the social cost minus without.
    """
    pb = params.people_bench
    env_list = expand_scene_sets(parse_list(envs or ",".join(pb.envs), "envs", "scene"))
    for env in env_list:
        resolve_scene(env)
    strategy_list = parse_list(strategies or ",".join(pb.strategies), "strategies", "strategy")
    n = pb.n if n is None else n
    workers = workers if workers is not None else (pb.workers or None)
    out = ArtifactPaths(root).stage_dir(STAGE)
    frames = []
    for level in pb.levels:
        for social in pb.social:
            setting = _setting(params, level, social)
            chosen = [s for s in strategy_list if social or s != "bypass"]
            if not chosen:
                continue
            tasks = episode_tasks(pb.tier, env_list, chosen, n)
            name = f"{level}_{'scost' if social else 'noscost'}"
            rows, _ = run_tasks(setting, root, tasks, out / name / "parts", f"people {name}",
                                workers)  # fmt: skip
            frame = pd.DataFrame([row for _task, row in sorted(rows.items())])
            frames.append(frame.assign(level=level, social=social))
    episodes = pd.concat(frames, ignore_index=True)
    write_parquet(out / "episodes.parquet", episodes)

    delays = _stock_delays(
        params, episodes[episodes["success"]], out / "stock_delay_parts", workers
    )
    write_parquet(out / "stock_delay.parquet", delays)
    table = table5_frame(episodes, delays)
    effect = social_effect(delays) if len(delays) else pd.DataFrame()
    text = table5_markdown(table, pb.delay_level)
    if len(effect):
        text += "\n## Does the social cost reduce the delay imposed on pedestrians?\n\n"
        text += (
            "Stock delay vs no box [s], paired by scene, level, seed and box where both "
            "settings moved it: w scost, w/o scost, and their difference (mean ± sd).\n\n"
            "| strategy | pairs | w scost (s) | w/o scost (s) | difference (s) |\n"
            "| --- | --- | --- | --- | --- |\n"
        )
        for r in effect.to_dict("records"):
            text += (
                f"| {r['strategy']} | {r['pairs']} | {r['w_scost_s']:.2f} | {r['wo_scost_s']:.2f} "
                f"| {r['difference_s']:+.2f} ± {r['difference_sd_s']:.2f} |\n"
            )
    pairs = delay_pairs(episodes)
    write_parquet(out / "delay_pairs.parquet", pairs)
    text += delay_check_markdown(pairs, params.people.delay_k_s_m)
    k_fit = fit_delay_k(pairs) if len(pairs) else float("nan")
    if len(pairs):
        text += f"\nLeast-squares k on these episodes: {k_fit:.2f} s m (not used: calibrate "
        text += "on a layout family, never on the evaluation scenes).\n"
    table_path = out / "table5.md"
    write_text(table_path, text)
    plot_stock_delay(delays, out / "fig_stock_delay.png")
    summary = {
        "episodes": len(episodes),
        "moved_boxes": len(delays),
        "table": str(table_path),
        "delay_k_fit_s_m": k_fit,
        "contacts": int(episodes.get("people_contacts", pd.Series(dtype=float)).fillna(0).sum()),
        "social_effect_s": {r["strategy"]: r["difference_s"] for r in effect.to_dict("records")},
    }
    write_meta(ArtifactPaths(root), STAGE, params, inputs=[], outputs=[table_path], summary=summary)
    return summary


def _stock_delays(
    params: Params, episodes: pd.DataFrame, part_dir: Path, workers: int | None
) -> pd.DataFrame:
    """Every moved box of every successful episode, walked past by the delay crowd (each
    episode's boxes a part under ``part_dir``: resumable)."""
    pb = params.people_bench
    people = dataclasses.replace(params.people, level=pb.delay_level)
    counts: dict[str, int] = {}

    def count_of(scene_name: str) -> int:
        if scene_name not in counts:
            grid = rasterize_scene(resolve_scene(scene_name), params.grid.resolution_m)
            res = grid.spec.resolution_m
            counts[scene_name] = people.count(float((~grid.static).sum()) * res * res)
        return counts[scene_name]

    # Setting by setting, scene by scene, as the episodes were grouped before parts.
    ordered = [
        eps
        for _, g in episodes.groupby(["level", "social"], sort=False)
        for _, eps in g.groupby("scene", sort=False)
    ]
    tasks = delay_tasks(pd.concat(ordered) if ordered else episodes, count_of)
    config = StockDelayConfig(
        duration_s=pb.delay_duration_s,
        warmup_s=pb.delay_warmup_s,
        seeds=pb.delay_seeds,
        resolution_m=params.grid.resolution_m,
    )
    rows = run_stock_delays(
        tasks, config, part_dir, params_hash(params), workers or os.cpu_count() or 1
    )
    return pd.DataFrame(rows)

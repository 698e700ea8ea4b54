"""Stage ``benchmark``: every strategy on the same seeded draws per environment (Tables II, III).

Each finished episode is written at once as its own small JSON part under
``artifacts/benchmark/parts/`` (atomically), so an interrupted benchmark loses at most
the episodes in flight and a rerun resumes; the parts are then gathered into
``episodes.parquet`` and the tables (``table2.md`` for the simple tier, ``table3.md``
for the realistic one). Parts made with other parameters are not reused: each part
carries the hash of the parameters that produced it.

Executors: ``local`` (a process pool, ``--workers`` processes) or ``ray`` (Ray tasks on
an existing cluster at ``--address``, or a local Ray instance), same rows, same resume.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd

from namo_cli.artifacts import (
    ArtifactPaths,
    params_digest,
    write_json,
    write_parquet,
    write_text,
)
from namo_cli.errors import NamoInputError
from namo_cli.experiments.benchmark import (
    EpisodeTask,
    EpisodeWorker,
    episode_tasks,
    init_worker,
    run_in_worker,
)
from namo_cli.experiments.pool import run_pool
from namo_cli.experiments.rest_paths import rest_path_markdown, rest_path_rows
from namo_cli.factory import make_proposer, make_strategy
from namo_cli.params import Params
from namo_cli.pipeline import code_version, write_meta
from namo_cli.platforms.tiers import tier_spec
from namo_cli.progress import progress_bar
from namo_cli.scenes.families import FAMILIES
from namo_cli.scenes.registry import expand_scene_sets, resolve_scene
from namo_cli.tables import failure_counts, failure_notes, summarise, table_markdown

STAGE = "benchmark"


def params_hash(params: Params) -> str:
    """Hash of what an episode depends on: the parameters (the master seed excluded) and
    the code version, so that a part made by other code is never reused."""
    data = params.to_dict()
    data.pop("seed")
    data.pop("maps", None)
    return params_digest(data, code_version())


def parse_list(
    text: str, option: str, noun: str, known: tuple[str, ...] | None = None
) -> list[str]:
    """``"a,b"`` -> ``["a", "b"]``, each checked against ``known`` when given."""
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise NamoInputError(f"--{option} is empty")
    for item in items:
        if known is not None and item not in known:
            raise NamoInputError(f"unknown {noun} '{item}' (known: {', '.join(known)})")
    return items


def artifact_inputs(params: Params, root: Path, tier: str) -> list[Path]:
    """Trained artifacts the strategies load: the cost network and, for ``rl``, the policy."""
    paths = ArtifactPaths(root)
    costs = paths.stage_dir("train-cost")
    found = sorted(costs.glob("cost_net*.pt")) if costs.exists() else []
    if params.stock.proposer == "rl":
        stock = paths.stage_dir("train-stock")
        found += sorted(stock.rglob("policy_*.zip")) if stock.exists() else []
    return found


def _out_dir(paths: ArtifactPaths, name: str | None) -> Path:
    """``artifacts/benchmark/`` (Tables II and III), or ``artifacts/benchmark/<name>/`` for
    a named benchmark set, which never mixes its episodes into the paper's tables."""
    return paths.stage_dir(STAGE) if name is None else paths.stage_dir(STAGE) / name


def _load_part(path: Path, phash: str) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None  # a torn or foreign file: the episode is rerun
    return data["row"] if data.get("params_hash") == phash else None


def draws_per_scene(envs: list[str], default_n: int) -> int:
    """Draws per scene when ``--n`` is not given: one for a layout-family set (its
    hundreds of seeded layouts are the sample), else the table's ``default_n``."""
    return 1 if any(name in FAMILIES for name in envs) else default_n


def run(
    params: Params,
    root: Path,
    strategies: str | None = None,
    envs: str | None = None,
    n: int | None = None,
    tier: str = "simple",
    workers: int | None = None,
    executor: str = "local",
    address: str | None = None,
    name: str | None = None,
) -> dict[str, Any]:
    """Run the benchmark (resuming), then write episodes.parquet and the table.

    Args:
        params: Parameters.
        root: Artifacts root.
        strategies: Comma-separated strategies; ``benchmark.strategies`` when None.
        envs: Comma-separated scenes; ``benchmark.envs`` (or ``envs_realistic``) when None.
        n: Episodes (seeded start/goal draws) per environment and strategy;
            ``benchmark.n`` (or ``n_realistic``) when None.
        tier: ``simple`` (Table II) or ``realistic`` (Table III).
        workers: Worker processes for the local executor; ``benchmark.workers`` when None
            (0 there: the CPU count).
        executor: ``local`` or ``ray``.
        address: Ray cluster address (``ray`` only; a local instance when None).
        name: A named benchmark (e.g. ``borderline`` with ``--envs borderline``): its
            episodes and one table over the whole set go under
            ``artifacts/benchmark/<name>/``, apart from Tables II and III.

    Returns:
        Summary: episodes run and reused, the table path, per-strategy success.
    """
    spec = tier_spec(tier)
    if executor not in ("local", "ray"):
        raise NamoInputError(f"unknown executor '{executor}' (known: local, ray)")
    bp = params.benchmark
    default_n, default_envs = spec.benchmark_defaults(bp)
    if envs is None:
        envs = ",".join(default_envs)
    n = draws_per_scene(parse_list(envs, "envs", "scene"), default_n) if n is None else n
    if n < 1:
        raise NamoInputError("--n must be at least 1")
    workers = workers if workers is not None else (bp.workers or None)
    # Names are checked by building each strategy below (plug-ins included).
    strategy_list = parse_list(strategies or ",".join(bp.strategies), "strategies", "strategy")
    env_list = expand_scene_sets(parse_list(envs, "envs", "scene"))
    for env in env_list:
        resolve_scene(env)
    # Fail fast on a missing artifact (a cost network, a policy) before any episode runs.
    make_proposer(params, root)
    for strategy_name in strategy_list:
        make_strategy(strategy_name, params, root, tier)

    tasks = episode_tasks(tier, env_list, strategy_list, n)
    part_dir = _out_dir(ArtifactPaths(root), name) / "parts"
    rows, reused = run_tasks(params, root, tasks, part_dir, f"benchmark ({tier})", workers,
                             executor, address)  # fmt: skip
    todo = len(tasks) - reused

    if name is not None:
        return write_set_outputs(params, root, tier, name, sorted(rows.items()), todo, reused)
    return write_outputs(params, root, tier, sorted(rows.items()), todo, reused)


def run_tasks(
    params: Params,
    root: Path,
    tasks: list[EpisodeTask],
    part_dir: Path,
    label: str,
    workers: int | None,
    executor: str = "local",
    address: str | None = None,
) -> tuple[dict[EpisodeTask, dict[str, Any]], int]:
    """Run every task not yet kept as a part under ``part_dir`` (each finished episode is
    written there at once, atomically, with the parameters' hash), resuming.

    Returns:
        The rows by task, and how many were reused from earlier parts.
    """
    phash = params_hash(params)
    rows: dict[EpisodeTask, dict[str, Any]] = {}
    for task in tasks:
        part = part_dir / f"{task.key}.json"
        if part.exists() and (row := _load_part(part, phash)) is not None:
            rows[task] = row
    todo = [t for t in tasks if t not in rows]
    reused = len(rows)

    def keep(task: EpisodeTask, row: dict[str, Any]) -> None:
        rows[task] = row
        write_json(part_dir / f"{task.key}.json", {"params_hash": phash, "row": row})

    with progress_bar(label, total=len(tasks)) as advance:
        advance(reused)
        if executor == "ray":
            from namo_cli.experiments.ray_executor import run_on_ray

            for task, row in run_on_ray(
                init_worker, (params, str(root)), run_in_worker, todo, address
            ):
                keep(task, row)
                advance(ok=sum(r["success"] for r in rows.values()))
        elif (workers or 0) == 1 or len(todo) <= 1:
            worker = EpisodeWorker(params, root)
            for task in todo:
                keep(task, worker.run(task))
                advance()
        else:

            def kept(task: EpisodeTask, row: dict[str, Any]) -> None:
                keep(task, row)
                advance()

            run_pool(
                todo,
                run_in_worker,
                kept,
                workers=workers or _cpu_count(),
                init=init_worker,
                initargs=(params, str(root)),
                name=STAGE,
            )
    return rows, reused


def write_outputs(
    params: Params,
    root: Path,
    tier: str,
    items: list[tuple[EpisodeTask, dict[str, Any]]],
    ran: int,
    reused: int,
) -> dict[str, Any]:
    """Gather the rows into episodes.parquet (all tiers) and write the tier's table."""
    paths = ArtifactPaths(root)
    out_dir = paths.stage_dir(STAGE)
    episodes_path = out_dir / "episodes.parquet"
    frame = pd.DataFrame([row for _task, row in items])
    if episodes_path.exists():
        # Keep the other tier's rows: one episodes.parquet holds both tables' episodes.
        old = pd.read_parquet(episodes_path)
        frame = pd.concat([old[old["tier"] != tier], frame], ignore_index=True)
    write_parquet(episodes_path, frame)
    summary = summarise(frame)
    spec = tier_spec(tier)
    table_path = out_dir / spec.table_file
    text = table_markdown(summary, tier, spec.table_title, spec.table_id)
    text += failure_counts(frame[frame["tier"] == tier])
    if spec.failure_notes:
        # Every failure with its reason, and the recovery counts, under the table.
        text += failure_notes(frame[frame["tier"] == tier])
    rest = rest_path_rows(frame[frame["tier"] == tier])
    text += rest_path_markdown(rest)
    write_text(table_path, text)
    write_parquet(out_dir / f"rest_paths_{tier}.parquet", rest)
    write_parquet(out_dir / "summary.parquet", summary)
    result = {
        "tier": tier,
        "episodes": len(items),
        "ran": ran,
        "reused": reused,
        "table": str(table_path),
        "success_rate": {
            s: float(g["success"].mean())
            for s, g in frame[frame["tier"] == tier].groupby("strategy")
        },
    }
    write_meta(
        paths,
        spec.stage_id(STAGE),
        params,
        inputs=[p for p in artifact_inputs(params, root, tier) if p.exists()],
        outputs=[episodes_path, table_path],
        summary=result,
    )
    return result


def write_set_outputs(
    params: Params,
    root: Path,
    tier: str,
    name: str,
    items: list[tuple[EpisodeTask, dict[str, Any]]],
    ran: int,
    reused: int,
) -> dict[str, Any]:
    """A named set's episodes and its one table: every strategy over the whole set (each
    scene's draws paired with the oracle's on the same scene and seed)."""
    out_dir = _out_dir(ArtifactPaths(root), name)
    frame = pd.DataFrame([row for _task, row in items])
    episodes_path = out_dir / "episodes.parquet"
    write_parquet(episodes_path, frame)
    # One row per strategy over the set: a draw is (scene, seed), so fold both into seed.
    codes = {s: k for k, s in enumerate(sorted(frame["scene"].unique()))}
    pooled = frame.assign(seed=frame["scene"].map(codes) * 100_000 + frame["seed"], scene=name)
    summary = summarise(pooled)
    title = f"Benchmark set {name}: {len(codes)} scenes, {tier} tier"
    text = table_markdown(summary, tier, title, "none")
    per_scene = summarise(frame)
    if frame.groupby(["scene", "strategy"]).size().max() > 1:
        # A set of a few scenes with many draws each (the buildings): per scene too.
        rows = table_markdown(per_scene, tier, "Per scene", "none")
        text += "\n## Per scene\n\n" + rows[rows.index("| env |") :]
    text += failure_counts(frame)
    rest = rest_path_rows(frame)
    text += rest_path_markdown(rest)
    write_parquet(out_dir / "rest_paths.parquet", rest)
    table_path = out_dir / f"{name}.md"
    write_text(table_path, text)
    write_parquet(out_dir / "summary.parquet", summary)
    write_parquet(out_dir / "summary_per_scene.parquet", per_scene)
    result = {
        "tier": tier,
        "set": name,
        "scenes": len(codes),
        "episodes": len(items),
        "ran": ran,
        "reused": reused,
        "table": str(table_path),
        "success_rate": {s: float(g["success"].mean()) for s, g in frame.groupby("strategy")},
    }
    write_json(
        out_dir / "meta.json",
        {"code_version": code_version(), "params": params.to_dict(), "summary": result},
    )
    return result


def _cpu_count() -> int:
    import os

    return os.cpu_count() or 1

"""Stage ``collect-costs``: real removals in pybullet -> ``artifacts/costs/dataset.parquet``.

Each sample is one removal (:mod:`namo_cli.experiments.removal_samples`), fully determined by
``(params.seed, sample index)``. Samples ``0 .. n-1`` make the dataset; a rerun with a
larger ``n`` runs only the missing indices, so ``--n 150`` after ``--n 100`` adds 50.

Faults: after every finished sample the whole table is rewritten to a temporary file
and renamed onto ``dataset.parquet`` (a few ms for hundreds of rows), so an interrupted
run loses only the samples in flight (one per worker). Rows are keyed by
``(tier, sample_index)``; a duplicate never enters. Workers run in the project's one
process pool (:mod:`namo_cli.experiments.pool`: spawned, restarted when one dies, gone
when the parent is); ``--executor ray`` runs them as Ray tasks instead, with the same
rows and the same resume. Rows made with other parameters (``params_hash``) are
refused, not mixed in.
"""

from __future__ import annotations

import collections
import time
from pathlib import Path
from typing import Any

import pandas as pd

from namo_cli.artifacts import ArtifactPaths, read_parquet, write_parquet
from namo_cli.cost.dataset import dataset_frame
from namo_cli.errors import NamoInputError, ParamsError
from namo_cli.experiments.pool import run_pool, worker_state
from namo_cli.experiments.removal_samples import SampleRunner, check_scenes, params_hash
from namo_cli.params import Params
from namo_cli.pipeline import stage_id, write_meta
from namo_cli.platforms.tiers import tier_spec
from namo_cli.progress import progress_bar

STAGE = "collect-costs"


def _init_worker(params: Params, root: str) -> SampleRunner:
    from namo_cli.factory import make_proposer

    runner = SampleRunner(params, make_proposer(params, Path(root)))
    runner.warm_up()
    return runner


def _work(index: int) -> dict[str, Any]:
    runner = worker_state()
    assert isinstance(runner, SampleRunner)
    return runner.run(index)


def _existing(path: Path, params: Params) -> pd.DataFrame | None:
    if not path.exists():
        return None
    frame = read_parquet(path, STAGE)
    tier = params.collect_costs.tier
    mine = frame[frame["tier"] == tier]
    stale = sorted(set(mine["params_hash"]) - {params_hash(params)})
    if stale:
        raise ParamsError(
            f"{path} holds {tier} samples made with other parameters (params_hash "
            f"{stale[0]}); rerun with those parameters, or move the file away to start anew"
        )
    return frame


def run(
    params: Params,
    root: Path,
    n: int | None = None,
    workers: int | None = None,
    executor: str = "local",
    address: str | None = None,
) -> dict[str, Any]:
    """Collect samples ``0 .. n-1`` that the dataset lacks; return a summary.

    Args:
        params: Parameters (``collect_costs``, ``cost``, ``stock``, ``sim``, ...).
        root: Artifacts root; writes only under ``<root>/costs/``.
        n: Samples wanted in the dataset; ``collect_costs.n`` when None.
        workers: Worker processes; ``collect_costs.workers`` when None.
        executor: ``local`` (the process pool) or ``ray``.
        address: Ray cluster address (``ray`` only; a local instance when None).

    Raises:
        ParamsError: ``n`` or ``workers`` below 1, or the dataset holds rows made with
            other parameters.
        SceneError: A sample scene is unknown or an evaluation environment.
    """
    from namo_cli.factory import make_proposer

    cc = params.collect_costs
    n = cc.n if n is None else n
    workers = cc.workers if workers is None else workers
    if n < 1 or workers < 1:
        raise ParamsError("collect-costs: --n and --workers must be at least 1")
    if executor not in ("local", "ray"):
        raise NamoInputError(f"unknown executor '{executor}' (known: local, ray)")
    check_scenes(params)
    make_proposer(params, root)  # fail now, not in a worker, when it cannot be built
    paths = ArtifactPaths(root)
    path = paths.cost_dataset(tier_spec(cc.tier).file_suffix)
    existing = _existing(path, params)
    rows: list[dict[str, Any]] = [] if existing is None else existing.to_dict("records")
    done = {int(r["sample_index"]) for r in rows if r["tier"] == cc.tier}
    todo = [i for i in range(n) if i not in done]
    wall0 = time.perf_counter()
    new: list[dict[str, Any]] = []
    failures = sum(1 for r in rows if r["tier"] == cc.tier and not r["success"])

    with progress_bar(f"collect-costs ({cc.tier})", len(todo)) as advance:

        def on_row(row: dict[str, Any]) -> None:
            nonlocal failures
            rows.append(row)
            new.append(row)
            failures += 0 if row["success"] else 1
            write_parquet(path, dataset_frame(rows))
            advance(1, samples=str(len(done) + len(new)), failures=str(failures))

        if todo and executor == "ray":
            from namo_cli.experiments.ray_executor import run_on_ray

            for _index, row in run_on_ray(_init_worker, (params, str(root)), _work, todo, address):
                on_row(row)
        elif todo and workers == 1:
            runner = _init_worker(params, str(root))
            for i in todo:
                on_row(runner.run(i))
        elif todo:
            run_pool(
                todo,
                _work,
                lambda _i, row: on_row(row),
                workers=workers,
                init=_init_worker,
                initargs=(params, str(root)),
                name=STAGE,
            )

    wall = time.perf_counter() - wall0
    frame = dataset_frame(rows) if rows else dataset_frame([])
    if not path.exists():
        write_parquet(path, frame)
    mine = frame[frame["tier"] == cc.tier]
    ok = mine[mine["success"]]
    summary = {
        "dataset": str(path),
        "tier": cc.tier,
        "n_requested": n,
        "n_rows": int(len(mine)),
        "n_new": len(new),
        "n_success": int(len(ok)),
        "n_failed": int(len(mine) - len(ok)),
        "failures": dict(collections.Counter(mine.loc[~mine["success"], "failure_reason"])),
        "mean_total_s": float(ok["total_s"].mean()) if len(ok) else None,
        "workers": workers,
        "wall_s": wall,
        "seconds_per_new_sample": wall / len(new) if new else None,
    }
    write_meta(paths, stage_id(STAGE, cc.tier), params, [], [path], summary)
    return summary

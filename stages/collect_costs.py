"""Stage ``collect-costs``: real removals in pybullet -> ``artifacts/costs/dataset.parquet``.

Each sample is one removal (:mod:`namo_cli.cost.dataset`), fully determined by
``(params.seed, sample index)``. Samples ``0 .. n-1`` make the dataset; a rerun with a
larger ``n`` runs only the missing indices, so ``--n 150`` after ``--n 100`` adds 50.

Faults: after every finished sample the whole table is rewritten to a temporary file
and renamed onto ``dataset.parquet`` (a few ms for hundreds of rows), so an interrupted
run loses only the samples in flight (one per worker). Rows are keyed by
``(tier, sample_index)``; a duplicate never enters. Workers are separate processes
(``spawn``: each starts clean and builds its own pybullet clients); a worker that dies
breaks the pool, which is restarted on the samples still missing (at most
:data:`MAX_POOL_RESTARTS` times); a worker whose parent died exits on its own.
Rows made with other parameters (``params_hash``) are refused, not mixed in.
"""

from __future__ import annotations

import collections
import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

import pandas as pd

from namo_cli.artifacts import ArtifactPaths, read_parquet, write_meta, write_parquet
from namo_cli.cost.dataset import (
    SampleRunner,
    check_scenes,
    dataset_frame,
    dataset_path,
    params_hash,
)
from namo_cli.errors import ParamsError
from namo_cli.params import Params
from namo_cli.pipeline import stage_id
from namo_cli.progress import progress_bar

STAGE = "collect-costs"
#: Times a broken worker pool is restarted before the run gives up.
MAX_POOL_RESTARTS = 3

# One runner per worker process, made by the pool's initializer (a process pool has no
# other way to keep a per-process object between tasks).
_RUNNER: SampleRunner | None = None


def _watch_parent(parent_pid: int) -> None:
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)  # the collecting process is gone: nobody will take our rows
        time.sleep(0.5)


def _init_worker(params: Params, root: str, parent_pid: int) -> None:
    global _RUNNER
    from namo_cli.factory import make_proposer

    # Ctrl-C is the collecting process's to handle: it keeps the rows and stops the pool.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    runner = SampleRunner(params, make_proposer(params, Path(root)))
    runner.warm_up()
    _RUNNER = runner


def _work(index: int) -> dict[str, Any]:
    assert _RUNNER is not None
    return _RUNNER.run(index)


def _run_pool(
    params: Params, root: Path, todo: list[int], workers: int, on_row: Callable[[dict], None]
) -> None:
    remaining = set(todo)
    restarts = 0
    ctx = mp.get_context("spawn")
    while remaining:
        pool = ProcessPoolExecutor(
            max_workers=min(workers, len(remaining)),
            mp_context=ctx,
            initializer=_init_worker,
            initargs=(params, str(root), os.getpid()),
        )
        made = 0
        try:
            pending = {pool.submit(_work, i) for i in sorted(remaining)}
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    row = fut.result()
                    remaining.discard(int(row["sample_index"]))
                    made += 1
                    on_row(row)
        except BrokenProcessPool:
            restarts += 1
            if made == 0:
                # Not one sample from this pool: the workers cannot start (a script
                # without an `if __name__ == "__main__":` guard, say); retrying won't help.
                raise RuntimeError(
                    "collect-costs: the worker processes died before finishing a sample; "
                    "run with --workers 1 to see why"
                ) from None
            if restarts > MAX_POOL_RESTARTS:
                raise RuntimeError(
                    f"collect-costs: worker processes died {restarts} times; the dataset "
                    "keeps every finished sample, rerun to continue"
                ) from None
        finally:
            pool.shutdown(wait=False, cancel_futures=True)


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
    params: Params, root: Path, n: int | None = None, workers: int | None = None
) -> dict[str, Any]:
    """Collect samples ``0 .. n-1`` that the dataset lacks; return a summary.

    Args:
        params: Parameters (``collect_costs``, ``cost``, ``stock``, ``sim``, ...).
        root: Artifacts root; writes only under ``<root>/costs/``.
        n: Samples wanted in the dataset; ``collect_costs.n`` when None.
        workers: Worker processes; ``collect_costs.workers`` when None.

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
    check_scenes(params)
    make_proposer(params, root)  # fail now, not in a worker, when it cannot be built
    paths = ArtifactPaths(root)
    path = dataset_path(root, cc.tier)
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

        if todo and workers == 1:
            runner = SampleRunner(params, make_proposer(params, root))
            runner.warm_up()
            for i in todo:
                on_row(runner.run(i))
        elif todo:
            _run_pool(params, root, todo, workers, on_row)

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

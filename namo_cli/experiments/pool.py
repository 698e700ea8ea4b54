"""The one process pool of every parallel stage (benchmark, collect-costs, train-stock).

Workers are spawned, not forked: a child forked after torch has started its thread pools
can deadlock in torch. Each worker process runs the stage's initialiser once (to build
what it keeps between tasks: scenes, strategies, a pybullet client), ignores Ctrl-C (the
parent handles it: it keeps every finished result and stops the pool) and exits on its
own when its parent dies. Results come back in completion order to a callback that
persists each at once, which makes every stage resumable: a rerun asks only for what
is missing. A pool that breaks (a worker killed) is restarted on the tasks still to do,
at most ``max_restarts`` times; one that breaks before finishing anything is not (its
workers cannot start, and retrying will not help).

Long tasks report progress through :func:`report_progress`; the parent passes the
running total to ``on_progress`` about once a second.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

T = TypeVar("T")

#: The calling process's progress counter in a worker (set by the pool's initialiser).
_PROGRESS: Any = None
#: The stage's per-process state in a worker (what its initialiser returned).
_STATE: Any = None


class PoolError(RuntimeError):
    """The worker processes died, or a task raised."""


def report_progress(n: int = 1) -> None:
    """In a worker: add ``n`` units of progress (no-op outside a pool)."""
    if _PROGRESS is not None:
        with _PROGRESS.get_lock():
            _PROGRESS.value += n


def worker_state() -> Any:
    """In a worker: what the stage's initialiser returned."""
    return _STATE


def _watch_parent(parent_pid: int) -> None:
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)  # the parent is gone: nobody will take our results
        time.sleep(0.5)


def _init(parent_pid: int, progress: Any, init: Callable[..., Any] | None, initargs: tuple) -> None:
    global _PROGRESS, _STATE  # per-process state is what a pool initialiser is for
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    _PROGRESS = progress
    _STATE = init(*initargs) if init is not None else None


def run_pool(
    tasks: Sequence[T],
    work: Callable[[T], Any],
    on_result: Callable[[T, Any], None],
    *,
    workers: int,
    init: Callable[..., Any] | None = None,
    initargs: tuple = (),
    on_progress: Callable[[int], None] | None = None,
    max_restarts: int = 3,
    name: str = "pool",
) -> None:
    """Run ``work(task)`` for every task in ``workers`` spawned processes.

    Args:
        tasks: The tasks (picklable).
        work: A module-level function; in the worker, :func:`worker_state` gives what
            ``init`` returned.
        on_result: Called in this process with each ``(task, result)`` as it finishes.
        workers: Processes (at most one per task).
        init: Run once in each worker with ``initargs``; its return value is the
            worker's state.
        initargs: Arguments of ``init`` (picklable).
        on_progress: Called about once a second with the total progress that tasks
            reported through :func:`report_progress`.
        max_restarts: Restarts of a broken pool before giving up.
        name: The stage's name, for error messages.

    Raises:
        PoolError: The workers died before finishing a task, or more than
            ``max_restarts`` times.
    """
    remaining = dict(enumerate(tasks))
    restarts = 0
    ctx = mp.get_context("spawn")
    progress = ctx.Value("q", 0)
    while remaining:
        pool = ProcessPoolExecutor(
            max_workers=max(1, min(workers, len(remaining))),
            mp_context=ctx,
            initializer=_init,
            initargs=(os.getpid(), progress, init, initargs),
        )
        made = 0
        try:
            pending: dict[Future, int] = {
                pool.submit(work, task): k for k, task in sorted(remaining.items())
            }
            while pending:
                done, _ = wait(list(pending), timeout=1.0, return_when=FIRST_COMPLETED)
                if on_progress is not None:
                    on_progress(int(progress.value))
                for fut in done:
                    k = pending.pop(fut)
                    result = fut.result()
                    made += 1
                    on_result(remaining.pop(k), result)
        except BrokenProcessPool:
            restarts += 1
            if made == 0:
                raise PoolError(
                    f"{name}: the worker processes died before finishing a task; "
                    "run with --workers 1 to see why"
                ) from None
            if restarts > max_restarts:
                raise PoolError(
                    f"{name}: worker processes died {restarts} times; every finished "
                    "result is kept, rerun to continue"
                ) from None
        finally:
            pool.shutdown(wait=False, cancel_futures=True)

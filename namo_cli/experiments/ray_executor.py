"""Tasks of a parallel stage as Ray tasks, for users who outgrow one machine
(``--executor ray`` of ``benchmark`` and ``collect-costs``).

The same contract as the local pool (:func:`namo_cli.experiments.pool.run_pool`): an
initialiser builds each Ray worker process's state once (scenes, strategies, a sample
runner) and ``work(task)`` reads it through :func:`~namo_cli.experiments.pool.worker_state`.
Results come back as plain data; the stage persists them exactly as for the local pool,
so resume and outputs are the same. Ray is an optional extra: ``pip install 'namo[ray]'``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from namo_cli.errors import NamoInputError
from namo_cli.experiments import pool

T = TypeVar("T")

_STATES: dict[tuple[str, int], Any] = {}


def _run_task(
    init: Callable[..., Any], initargs: tuple, work: Callable[[Any], Any], task: Any
) -> Any:
    # Ray deserialises the arguments for every task: key the cached state on their content.
    key = (f"{init.__module__}.{init.__qualname__}", hash(repr(initargs)))
    if key not in _STATES:
        _STATES[key] = init(*initargs)
    pool._STATE = _STATES[key]  # what worker_state() returns in this process
    return work(task)


def run_on_ray(
    init: Callable[..., Any],
    initargs: tuple,
    work: Callable[[T], Any],
    tasks: Sequence[T],
    address: str | None,
) -> Iterator[tuple[T, Any]]:
    """Run ``work`` on every task as Ray tasks; yield ``(task, result)`` as each finishes.

    Args:
        init: Builds a worker process's state, once per process.
        initargs: Its arguments (shipped once, through the object store). An artifacts
            root among them must, on a cluster, be visible to every node (a shared file
            system), since workers load checkpoints from it.
        work: A module-level function of one task.
        tasks: The tasks.
        address: An existing cluster (``ray://host:10001`` or ``host:6379``); ``None``
            starts a local instance, which is shut down at the end.
    """
    try:
        import ray
    except ImportError as exc:
        raise NamoInputError("--executor ray needs Ray: pip install 'namo[ray]'") from exc
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(_run_task)
        args_ref = ray.put(initargs)
        pending = {remote.remote(init, args_ref, work, t): t for t in tasks}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                task = pending.pop(ref)
                yield task, ray.get(ref)
    finally:
        if started:
            ray.shutdown()

"""Benchmark episodes as Ray tasks, for users who outgrow one machine (``--executor ray``).

Each Ray worker process keeps one :class:`~namo_cli.bench.EpisodeWorker` (scenes,
social maps and strategies are built once per process, as in the local pool). Rows come
back as plain dicts; the benchmark stage writes them exactly as for the local executor,
so resume and tables are the same. Ray is an optional extra: ``pip install 'namo[ray]'``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from namo_cli.bench import EpisodeTask, EpisodeWorker
from namo_cli.errors import NamoInputError
from namo_cli.params import Params

_WORKERS: dict[tuple[int, str], EpisodeWorker] = {}


def _run_task(params: Params, root: str, task: EpisodeTask) -> dict[str, Any]:
    # Ray deserialises params for every task: key the cache on its content.
    key = (hash(repr(params)), root)
    if key not in _WORKERS:
        _WORKERS[key] = EpisodeWorker(params, Path(root))
    return _WORKERS[key].run(task)


def run_on_ray(
    params: Params, root: Path, tasks: list[EpisodeTask], address: str | None
) -> Iterator[tuple[EpisodeTask, dict[str, Any]]]:
    """Run ``tasks`` on Ray; yield ``(task, row)`` as each finishes.

    Args:
        params: Parameters (shipped to the workers once, through the object store).
        root: Artifacts root; on a cluster it must be visible to every node (a shared
            file system), since strategies load checkpoints from it.
        tasks: Episodes to run.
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
        params_ref = ray.put(params)
        pending = {remote.remote(params_ref, str(root), t): t for t in tasks}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                task = pending.pop(ref)
                yield task, ray.get(ref)
    finally:
        if started:
            ray.shutdown()

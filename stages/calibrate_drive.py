"""Stage ``calibrate-drive``: the realistic drive against its noise-free rollout.

Drives start/goal draws on development layouts (``calibrate_drive``: family draws with a
seed other than the benchmark's, boxes taken out) with the realistic platform and writes
``artifacts/calibration/drives.parquet`` (one row per drive: realised and rollout time)
and ``calibration.md`` (the measured slowdown, the value ``realistic.traverse_slowdown``
should take). Resumable: after every drive the table is rewritten atomically; a rerun
drives only what is missing, and refuses rows made with other parameters.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import Any

import pandas as pd

from namo_cli.artifacts import ArtifactPaths, read_parquet, write_parquet, write_text
from namo_cli.errors import NamoInputError, ParamsError
from namo_cli.experiments.drive_calibration import (
    DRIVE_COLUMNS,
    DriveRunner,
    calibration_markdown,
    calibration_summary,
    calibration_tasks,
    drive_params_hash,
)
from namo_cli.experiments.pool import run_pool, worker_state
from namo_cli.params import Params
from namo_cli.pipeline import write_meta
from namo_cli.progress import progress_bar

STAGE = "calibrate-drive"


def _init_worker(params: Params, root: str) -> DriveRunner:
    from namo_cli.episode import warm_up
    from namo_cli.factory import make_proposer

    warm_up(params, removal=False)
    return DriveRunner(params, make_proposer(params, Path(root)))


def _work(task: tuple[str, str, int]) -> dict[str, Any]:
    runner = worker_state()
    assert isinstance(runner, DriveRunner)
    return runner.run(task)


def run(
    params: Params, root: Path, n: int | None = None, workers: int | None = None
) -> dict[str, Any]:
    """Drive every calibration task the table lacks; return the summary.

    Args:
        params: Parameters (``calibrate_drive``, ``realistic``, ``sim``, ``robot``).
        root: Artifacts root; writes only under ``<root>/calibration/``.
        n: Layouts per family; ``calibrate_drive.n`` when None.
        workers: Worker processes; ``calibrate_drive.workers`` (0: the CPU count) when None.

    Raises:
        ParamsError: ``n`` or ``workers`` below 1, or the table holds rows made with other
            parameters.
        NamoInputError: An unknown layout family.
    """
    from namo_cli.factory import make_proposer
    from namo_cli.scenes.families import FAMILIES

    cfg = params.calibrate_drive
    n = cfg.n if n is None else n
    workers = (cfg.workers or os.cpu_count() or 1) if workers is None else workers
    if n < 1 or workers < 1:
        raise ParamsError("calibrate-drive: --n and --workers must be at least 1")
    unknown = sorted(set(cfg.families) - set(FAMILIES))
    if unknown:
        raise NamoInputError(
            f"calibrate-drive: unknown layout family {unknown[0]!r} (known: {', '.join(FAMILIES)})"
        )
    params = dataclasses.replace(params, calibrate_drive=dataclasses.replace(cfg, n=n))
    make_proposer(params, root)  # fail now, not in a worker
    paths = ArtifactPaths(root)
    out_dir = paths.stage_dir(STAGE)
    table = out_dir / "drives.parquet"
    rows: list[dict[str, Any]] = []
    if table.exists():
        old = read_parquet(table, STAGE)
        stale = sorted(set(old["params_hash"]) - {drive_params_hash(params)})
        if stale:
            raise ParamsError(
                f"{table} holds drives made with other parameters (params_hash {stale[0]}); "
                "move it away to start anew"
            )
        rows = old.to_dict("records")
    done = {(r["scene"], int(r["seed"])) for r in rows}
    todo = [t for t in calibration_tasks(params) if (t[0], t[2]) not in done]
    wall0 = time.perf_counter()

    def frame() -> pd.DataFrame:
        return pd.DataFrame(rows, columns=list(DRIVE_COLUMNS)).sort_values(["scene", "seed"])

    with progress_bar(STAGE, len(todo)) as advance:

        def on_row(row: dict[str, Any]) -> None:
            rows.append(row)
            write_parquet(table, frame())
            advance(1)

        if todo and workers == 1:
            runner = _init_worker(params, str(root))
            for task in todo:
                on_row(runner.run(task))
        elif todo:
            run_pool(
                todo,
                _work,
                lambda _t, row: on_row(row),
                workers=workers,
                init=_init_worker,
                initargs=(params, str(root)),
                name=STAGE,
            )
    drives = frame()
    if not table.exists():
        write_parquet(table, drives)
    wanted = {(t[0], t[2]) for t in calibration_tasks(params)}
    keys = zip(drives["scene"], drives["seed"], strict=True)
    mine = drives[[(s, int(k)) in wanted for s, k in keys]]
    summary = calibration_summary(mine)
    report = out_dir / "calibration.md"
    write_text(report, calibration_markdown(summary, params.realistic.traverse_slowdown))
    summary.update(table=str(table), report=str(report), new=len(todo))
    summary["wall_s"] = time.perf_counter() - wall0
    write_meta(paths, STAGE, params, [], [table, report], summary)
    return summary

"""Stage ``repro``: every stage in order, skipping the up-to-date ones.

A stage is skipped when its inputs, the code version and its parameters are unchanged
since its last successful run (its ``meta.<stage>.json`` records them; see
:mod:`namo_cli.pipeline`). ``force`` reruns the named stages and what depends on them.
A stage that is not built yet (a later milestone) is reported and passed over, with the
stages that need it.
"""

from __future__ import annotations

import importlib
import time
from pathlib import Path
from typing import Any

from namo_cli.errors import NamoInputError, NotBuiltYetError
from namo_cli.params import Params
from namo_cli.pipeline import PIPELINE, STAGES, dependents, stage_status


def status(params: Params, root: Path) -> list[dict[str, str]]:
    """Each stage: ``{"stage", "status", "why"}`` (up to date, stale, missing)."""
    out = []
    for stage in PIPELINE:
        state, why = stage_status(params, root, stage)
        out.append({"stage": stage.id, "command": stage.command, "status": state, "why": why})
    return out


def run(params: Params, root: Path, force: list[str] | None = None) -> dict[str, Any]:
    """Run the pipeline; return what each stage did (ran, skipped, not built) and its time.

    Raises:
        NamoInputError: ``force`` names an unknown stage.
    """
    unknown = sorted(set(force or ()) - set(STAGES))
    if unknown:
        raise NamoInputError(f"--force: unknown stage '{unknown[0]}' (known: {', '.join(STAGES)})")
    forced = dependents(set(force or ()))
    done: dict[str, Any] = {}
    unavailable: set[str] = set()
    for stage in PIPELINE:
        missing = [d for d in stage.after if d in unavailable]
        if missing:
            done[stage.id] = {"status": "skipped", "why": f"needs {', '.join(missing)}"}
            unavailable.add(stage.id)
            continue
        state, why = stage_status(params, root, stage)
        if state == "up to date" and stage.id not in forced:
            done[stage.id] = {"status": "up to date"}
            continue
        t0 = time.perf_counter()
        try:
            module = importlib.import_module(f"stages.{stage.module}")
        except ModuleNotFoundError as exc:
            if exc.name != f"stages.{stage.module}":
                raise
            done[stage.id] = {"status": "not built", "why": f"stages/{stage.module}.py is missing"}
            unavailable.add(stage.id)
            continue
        try:
            summary = module.run(stage.params_for(params), root, **stage.options)
        except NotBuiltYetError as exc:
            done[stage.id] = {"status": "not built", "why": str(exc)}
            unavailable.add(stage.id)
            continue
        done[stage.id] = {
            "status": "ran",
            "why": "forced" if stage.id in forced else why,
            "seconds": round(time.perf_counter() - t0, 1),
            "summary": summary,
        }
    return {"profile": params.profile, "stages": done}

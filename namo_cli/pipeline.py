"""The pipeline: its stages in order, what each depends on, and when one is up to date.

A stage is up to date when its ``meta.<stage>.json`` exists and records the same code
version (a hash of namo's source), the same parameters (the sections the stage reads),
input files whose hashes still match, and outputs that all still exist. ``namo repro``
skips up-to-date stages; ``namo status`` says, per stage, up to date, stale (and why)
or missing. ``dvc.yaml`` declares the same stages for DVC users (a test keeps the two in
step).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from namo_cli import __version__
from namo_cli.artifacts import STAGE_DIRS, ArtifactPaths, file_sha256, write_json
from namo_cli.params import Params, with_overrides
from namo_cli.platforms.tiers import tier_spec


@dataclass(frozen=True)
class Stage:
    """One pipeline stage.

    Attributes:
        id: Name in ``namo status`` and of its ``meta.<id>.json``.
        command: The ``namo`` command that runs it (with ``options``).
        module: ``stages.<module>`` holds its ``run(params, root, **options)``.
        sections: Parameter sections it reads (its cache key).
        after: Stages whose outputs it uses (``--force`` reruns these dependents too).
        options: Keyword arguments of its ``run``.
        overrides: ``key=value`` parameter overrides it runs with (its tier).
    """

    id: str
    command: str
    module: str
    sections: tuple[str, ...]
    after: tuple[str, ...] = ()
    options: dict[str, Any] = field(default_factory=dict)
    overrides: tuple[str, ...] = ()

    def params_for(self, params: Params) -> Params:
        """``params`` with this stage's overrides applied."""
        return with_overrides(params, self.overrides) if self.overrides else params

    @property
    def directory(self) -> str:
        return STAGE_DIRS[self.command]


_SIM = ("grid", "robot", "sensing", "social", "sim", "stock")

#: The pipeline, in the order ``namo repro`` runs it.
PIPELINE: tuple[Stage, ...] = (
    Stage("generate-maps", "generate-maps", "generate_maps", ("seed", "grid", "robot", "maps")),
    Stage(
        "train-stock",
        "train-stock",
        "train_stock",
        ("seed", "grid", "robot", "sensing", "social", "stock", "train_stock", "maps"),
    ),
    Stage(
        "eval-stock",
        "eval-stock",
        "eval_stock",
        (
            "seed",
            "grid",
            "robot",
            "sensing",
            "social",
            "stock",
            "train_stock",
            "eval_stock",
            "maps",
        ),
        after=("train-stock",),
    ),
    Stage(
        "collect-costs",
        "collect-costs",
        "collect_costs",
        ("seed", *_SIM, "cost", "collect_costs"),
        after=("train-stock",),
    ),
    Stage(
        "train-cost",
        "train-cost",
        "train_cost",
        ("seed", "cost", "collect_costs", "train_cost"),
        after=("collect-costs",),
    ),
    Stage(
        "benchmark",
        "benchmark",
        "benchmark",
        (*_SIM, "cost", "benchmark"),
        after=("train-stock", "train-cost"),
        options={"tier": "simple"},
    ),
    Stage(
        "collect-costs-realistic",
        "collect-costs",
        "collect_costs",
        ("seed", *_SIM, "cost", "collect_costs", "realistic"),
        after=("train-stock",),
        overrides=("collect_costs.tier=realistic",),
    ),
    Stage(
        "train-cost-realistic",
        "train-cost",
        "train_cost",
        ("seed", "cost", "collect_costs", "train_cost"),
        after=("collect-costs-realistic",),
        overrides=("collect_costs.tier=realistic",),
    ),
    Stage(
        "benchmark-realistic",
        "benchmark",
        "benchmark",
        (*_SIM, "cost", "benchmark", "realistic"),
        after=("train-stock", "train-cost-realistic"),
        options={"tier": "realistic"},
    ),
    Stage(
        "report",
        "report",
        "report",
        (),
        # Only the benchmark is needed; the report says which other stage has not run.
        after=("benchmark",),
    ),
)

STAGES: dict[str, Stage] = {s.id: s for s in PIPELINE}


def stage_id(command: str, tier: str = "simple") -> str:
    """The pipeline id of a command run at a tier (``benchmark`` + realistic ->
    ``benchmark-realistic``)."""
    return tier_spec(tier).stage_id(command)


def stage_params(params: Params, stage: str) -> dict[str, Any]:
    """The parameter sections stage ``stage`` reads, as plain data (its cache key)."""
    data = STAGES[stage].params_for(params).to_dict()
    return {k: data[k] for k in STAGES[stage].sections if k in data}


@lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of namo's source and shipped data (any change makes every stage stale)."""
    digest = hashlib.sha256()
    for package in ("namo_cli", "stages"):
        base = Path(str(resources.files(package)))
        for path in sorted(base.rglob("*")):
            if (
                path.suffix in {".py", ".yaml", ".pddl", ".pgm", ".png"}
                and "__pycache__" not in path.parts
            ):
                digest.update(str(path.relative_to(base.parent)).encode())
                digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def meta_path(root: Path, stage: Stage) -> Path:
    """Where a stage's record lives."""
    return ArtifactPaths(root).root / stage.directory / f"meta.{stage.id}.json"


def stage_status(params: Params, root: Path, stage: Stage) -> tuple[str, str]:
    """``("up to date" | "stale" | "missing", why)`` for one stage."""
    path = meta_path(root, stage)
    if not path.exists():
        return "missing", "never run"
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return "stale", f"{path.name} is unreadable"
    if meta.get("code_version") != code_version():
        return "stale", "code changed"
    if meta.get("params") != json.loads(json.dumps(stage_params(params, stage.id))):
        old, new = meta.get("params") or {}, stage_params(params, stage.id)
        changed = sorted(
            k for k in set(old) | set(new) if old.get(k) != json.loads(json.dumps(new.get(k)))
        )
        return "stale", f"parameters changed: {', '.join(changed) or 'sections'}"
    root_path = Path(root)
    for rel, digest in (meta.get("inputs") or {}).items():
        source = root_path / rel
        if not source.exists():
            return "stale", f"input {rel} is gone"
        if file_sha256(source) != digest:
            return "stale", f"input {rel} changed"
    for rel in meta.get("outputs") or []:
        if not (root_path / rel).exists():
            return "stale", f"output {rel} is missing"
    return "up to date", ""


def dependents(stage_ids: set[str]) -> set[str]:
    """``stage_ids`` and every stage that depends on them, transitively."""
    out = set(stage_ids)
    changed = True
    while changed:
        changed = False
        for stage in PIPELINE:
            if stage.id not in out and any(dep in out for dep in stage.after):
                out.add(stage.id)
                changed = True
    return out


def write_meta(
    paths: ArtifactPaths,
    stage: str,
    params: Any,
    inputs: list[Path],
    outputs: list[Path],
    summary: dict[str, Any],
) -> Path:
    """Record what a stage ran with: its parameters, input hashes, code version, time.

    ``namo repro`` skips a stage whose record still matches (see :mod:`namo_cli.pipeline`).

    Args:
        paths: Artifact paths.
        stage: Pipeline stage id (the command, ``-realistic`` for that tier).
        params: The :class:`~namo_cli.params.Params` it ran with (the sections the stage
            reads are recorded), or plain data for a stage outside the pipeline.
        inputs: Input artifact files; each is hashed.
        outputs: Output files the stage wrote.
        summary: The stage's summary (counts, timings).

    Returns:
        The path of the written ``meta.json``.
    """
    if isinstance(params, Params):
        params = stage_params(params, stage) if stage in STAGES else params.to_dict()
    meta = {
        "stage": stage,
        "namo_version": __version__,
        "versions": library_versions(),
        "code_version": code_version(),
        "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "params": params,
        "inputs": {str(p.relative_to(paths.root)): file_sha256(p) for p in inputs},
        "outputs": sorted(str(p.relative_to(paths.root)) for p in outputs),
        "summary": summary,
    }
    target = paths.meta(stage)
    write_json(target, meta)
    return target


def library_versions() -> dict[str, str]:
    """Versions of the libraries whose numbers a stage's results depend on (for the record:
    the same seed on another torch, numpy or pybullet may give other numbers)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in ("numpy", "scipy", "torch", "pybullet", "numba", "scikit-learn", "pandas"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out

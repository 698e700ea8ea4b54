"""Every artifact path, from one artifacts root; atomic writes; JSON-safe records.

A stage writes only under its own ``<root>/<stage_dir>/``. Writes go to a temporary
file in the same directory and are renamed into place (``os.replace`` is atomic on
POSIX), so an interrupted stage leaves the previous good artifact.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from namo_cli.errors import MissingArtifactError

if TYPE_CHECKING:
    # pandas (and pyarrow under it) costs most of a second to import: it is imported to
    # read parquet only (a frame to write comes with it), so a command that touches no
    # table never pays for it.
    import pandas as pd


@dataclass(frozen=True)
class ArtifactPaths:
    """Paths of every artifact under one root (``artifacts/`` by default)."""

    root: Path

    def stage_dir(self, stage: str) -> Path:
        """Directory a stage writes to, e.g. ``<root>/maps``."""
        return self.root / STAGE_DIRS[stage]

    # generate-maps
    @property
    def maps_parquet(self) -> Path:
        return self.stage_dir("generate-maps") / "maps.parquet"

    def map_preview(self, name: str) -> Path:
        return self.stage_dir("generate-maps") / f"{name}.png"

    # run (single episodes)
    def run_picture(self, scene: str, strategy: str, seed: int) -> Path:
        return self.stage_dir("run") / f"{scene}_{strategy}_seed{seed}.png"

    def run_record(self, scene: str, strategy: str, seed: int) -> Path:
        return self.stage_dir("run") / f"{scene}_{strategy}_seed{seed}.json"

    # collect-costs, train-cost: one set of files per tier (``suffix``: the tier's
    # ``file_suffix``, empty for the paper's first tier)
    def cost_dataset(self, suffix: str = "") -> Path:
        """The removal-time dataset of a tier: one file per tier, so that collecting one
        tier never makes the other's estimator stale."""
        return self.stage_dir("collect-costs") / f"dataset{suffix}.parquet"

    def cost_model(self, family: str, suffix: str = "") -> Path:
        """A feature family's removal-time estimator (``cost.model``), JSON."""
        return self.stage_dir("train-cost") / f"removal_model_{family}{suffix}.json"

    def cost_estimators(self, suffix: str = "") -> Path:
        """The comparison of estimator families (parquet; ``.md`` and ``.png`` beside it)."""
        return self.stage_dir("train-cost") / f"estimators{suffix}.parquet"

    def cost_net(self, suffix: str = "") -> Path:
        return self.stage_dir("train-cost") / f"cost_net{suffix}.pt"

    def cost_metrics(self, suffix: str = "") -> Path:
        return self.stage_dir("train-cost") / f"metrics{suffix}.json"

    def cost_scatter(self, suffix: str = "") -> Path:
        return self.stage_dir("train-cost") / f"cost_scatter{suffix}.png"

    def meta(self, stage: str) -> Path:
        """``meta.<stage>.json``: stages that share a directory keep separate records."""
        return self.stage_dir(stage) / f"meta.{stage}.json"


#: Stage name (as on the command line) -> directory under the artifacts root.
STAGE_DIRS: dict[str, str] = {
    "generate-maps": "maps",
    "train-stock": "stock",
    "eval-stock": "stock",
    "collect-costs": "costs",
    "train-cost": "costs",
    "benchmark": "benchmark",
    "report": "report",
    "people": "people",
    "run": "runs",
    "train-decision": "decision",
    "collect-costs-realistic": "costs",
    "train-cost-realistic": "costs",
    "benchmark-realistic": "benchmark",
    "calibrate-drive": "calibration",
}


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    On an exception (or Ctrl-C) the temporary file is removed and ``path`` is untouched.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp makes 0600 files; artifacts get the usual permissions (umask applies).
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
        # A killed process (SIGKILL) cannot clean up: a later good write does.
        for stale in path.parent.glob(f".{path.name}.*.tmp"):
            stale.unlink(missing_ok=True)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_json(path: Path, obj: Any) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically."""
    write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n")


def write_parquet(path: Path, frame: pd.DataFrame) -> None:
    """Write ``frame`` to ``path`` atomically (pyarrow, no index)."""
    with atomic_path(path) as tmp:
        frame.to_parquet(tmp, index=False, engine="pyarrow")


def read_parquet(path: Path, stage: str) -> pd.DataFrame:
    """Read a parquet artifact, or raise an error that names the stage that makes it."""
    if not path.exists():
        raise MissingArtifactError(str(path), stage)
    import pandas as pd

    try:
        return pd.read_parquet(path, engine="pyarrow")
    except Exception as exc:  # pyarrow raises several types for a corrupt file
        raise MissingArtifactError(str(path), stage, f"unreadable ({type(exc).__name__})") from exc


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def json_safe(obj: Any) -> Any:
    """``obj`` as standard JSON data: NaN as null, infinities as ``"inf"`` / ``"-inf"``,
    tuples as lists, numpy scalars and arrays as Python numbers and lists."""
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float):
        if math.isnan(obj):
            return None
        if math.isinf(obj):
            return "inf" if obj > 0 else "-inf"
        return obj
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def params_digest(data: dict[str, Any], salt: str = "") -> str:
    """A short stable hash of parameter data (and ``salt``, e.g. the code version): the
    key under which resumable results are reused, so that results made with other
    parameters are never mixed in."""
    text = json.dumps(data, sort_keys=True) + salt
    return hashlib.sha256(text.encode()).hexdigest()[:16]

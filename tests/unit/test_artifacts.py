"""Artifacts: atomic writes leave the previous good file on failure; meta.json records."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from namo_cli.artifacts import ArtifactPaths, atomic_path, read_parquet, write_parquet
from namo_cli.errors import MissingArtifactError
from namo_cli.pipeline import write_meta


def test_atomic_write_keeps_previous_on_error(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    target.write_text("good")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert target.read_text() == "good"
    assert list(tmp_path.iterdir()) == [target]  # no temporary left behind


def test_parquet_round_trip_and_missing(tmp_path: Path) -> None:
    frame = pd.DataFrame({"total_s": [1.0, 2.5], "scene": ["a", "b"]})
    path = tmp_path / "x" / "t.parquet"
    write_parquet(path, frame)
    pd.testing.assert_frame_equal(read_parquet(path, "benchmark"), frame)
    with pytest.raises(MissingArtifactError, match="run `namo benchmark`"):
        read_parquet(tmp_path / "none.parquet", "benchmark")


def test_corrupt_parquet_names_the_stage(tmp_path: Path) -> None:
    path = tmp_path / "bad.parquet"
    path.write_bytes(b"PAR1 not really")
    with pytest.raises(MissingArtifactError, match=r"unreadable .*namo generate-maps"):
        read_parquet(path, "generate-maps")


def test_meta_records_inputs_and_params(artifacts_root: Path) -> None:
    paths = ArtifactPaths(artifacts_root)
    src = paths.maps_parquet
    write_parquet(src, pd.DataFrame({"a": [1]}))
    meta_path = write_meta(paths, "generate-maps", {"seed": 3}, [src], [src], {"maps": 1})
    meta = json.loads(meta_path.read_text())
    assert meta["params"] == {"seed": 3}
    assert list(meta["inputs"]) == ["maps/maps.parquet"]
    assert len(meta["inputs"]["maps/maps.parquet"]) == 64
    assert meta_path.parent == artifacts_root / "maps"
    # The libraries the numbers depend on are on record.
    assert meta["versions"]["numpy"] == np.__version__
    assert {"torch", "pybullet", "scipy"} <= set(meta["versions"])

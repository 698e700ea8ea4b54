"""Same seed and parameters, same results (up to the wall-clock columns)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from namo_cli.params import Params
from stages import benchmark, generate_maps

WALL_CLOCK = {"total_s", "planning_s", "wall_s", "realtime_factor"}


def test_benchmark_is_deterministic(tmp_path: Path) -> None:
    for name in ("one", "two"):
        benchmark.run(
            Params(), tmp_path / name, strategies="bypass,removal", envs="f", n=2, workers=2
        )
    a, b = (
        pd.read_parquet(tmp_path / n / "benchmark" / "episodes.parquet") for n in ("one", "two")
    )
    keep = [c for c in a.columns if c not in WALL_CLOCK and not c.startswith("planning_")]
    # Decisions hold wall-clock estimates only for `ours`; these strategies record none.
    pd.testing.assert_frame_equal(a[keep], b[keep])


def test_generate_maps_is_deterministic(tmp_path: Path) -> None:
    for name in ("one", "two"):
        generate_maps.run(Params(), tmp_path / name, random_count=2)
    a, b = (pd.read_parquet(tmp_path / n / "maps" / "maps.parquet") for n in ("one", "two"))
    pd.testing.assert_frame_equal(a, b)
    other = generate_maps.run(Params(seed=1), tmp_path / "three", random_count=2)
    c = pd.read_parquet(Path(other["parquet"]))
    assert (
        c.loc[c["kind"] == "procedural", "scene_yaml"].tolist()
        != a.loc[a["kind"] == "procedural", "scene_yaml"].tolist()
    )

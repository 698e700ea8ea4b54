"""The realistic tier end to end: `namo benchmark --tier realistic` on environment C, and
`run --tier realistic` through the stage."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from namo_cli.params import Params
from stages import benchmark
from stages import run_episode as run_stage

PARAMS = Params()


@pytest.fixture(scope="module")
def bench_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("art")
    benchmark.run(
        PARAMS,
        root,
        strategies="bypass,removal,oracle",
        envs="C",
        n=1,
        tier="realistic",
        workers=1,
    )
    return root


def test_table3_has_the_papers_values_and_explains_every_failure(bench_root: Path) -> None:
    table = (bench_root / "benchmark" / "table3.md").read_text()
    assert table.startswith("# Table III")
    assert "| C | Priority bypass | 1 | 0% |" in table  # no detour round box1 in C
    assert "105.1 ± 8.6" in table  # the paper's priority removal on C
    failures = table.split("## Failures\n")[1].split("## Recovery")[0]
    assert "| C | bypass | 0 | no_detour | priority bypass; no detour exists |" in failures
    assert "## Recovery (beyond the paper)" in table


def test_realistic_rows_carry_the_recovery_columns(bench_root: Path) -> None:
    ep = pd.read_parquet(bench_root / "benchmark" / "episodes.parquet").set_index("strategy")
    assert set(ep["tier"]) == {"realistic"}
    removal = ep.loc["removal"]
    assert removal["success"], removal["failure_reason"]
    assert removal["load_attempts"] >= 1 and removal["localisation_error_max_m"] > 0
    real = json.loads(removal["extra_json"])
    assert real["n_collisions"] == removal["n_collisions"]
    assert all("t_s" in c and "kind" in c for c in real["collisions"])
    attempts = [a for r in json.loads(removal["removals_json"]) for a in r["attempts"]]
    assert len(attempts) == removal["load_attempts"]
    # The oracle ran both options in copies of the noisy world and kept the faster.
    oracle = ep.loc["oracle"]
    assert oracle["success"] and oracle["total_s"] <= removal["total_s"] + 1.0


def test_rerun_reuses_the_realistic_parts(bench_root: Path) -> None:
    again = benchmark.run(
        PARAMS, bench_root, strategies="bypass,removal,oracle", envs="C", n=1, tier="realistic"
    )
    assert again["ran"] == 0 and again["reused"] == 3


def test_run_stage_realistic_writes_its_own_record_and_picture(tmp_path: Path) -> None:
    rec = run_stage.run(PARAMS, tmp_path, scene="C", strategy="bypass", seed=0, tier="realistic")
    assert rec["tier"] == "realistic" and not rec["success"]
    assert rec["failure_reason"] == "no_detour"
    assert (tmp_path / "runs" / "C_bypass-realistic_seed0.png").is_file()
    saved = json.loads((tmp_path / "runs" / "C_bypass-realistic_seed0.json").read_text())
    assert saved["extra"]["goal_error_m"] > 1.0
    assert "realistic" in run_stage.summary_line(rec)

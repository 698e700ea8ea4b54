"""Stage ``people`` (Table V) end to end with tiny budgets, and its bad input."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from typer.testing import CliRunner

from namo_cli.cli import app
from namo_cli.params import Params, with_overrides
from stages import people

TINY = with_overrides(
    Params(),
    [
        "people_bench.levels=[none,busy]",
        "people_bench.delay_seeds=1",
        "people_bench.delay_duration_s=20",
        "people_bench.delay_warmup_s=0",
    ],
)


def test_table5_has_a_row_per_level_and_setting_and_no_contacts(tmp_path: Path) -> None:
    summary = people.run(TINY, tmp_path, envs="f", n=1, strategies="bypass,removal", workers=1)
    out = tmp_path / "people"
    episodes = pd.read_parquet(out / "episodes.parquet")
    # bypass only w scost (it never places a box), removal w and w/o, at each level
    assert len(episodes) == 2 * (1 + 2)
    assert set(episodes["level"]) == {"none", "busy"}
    busy = episodes[episodes["level"] == "busy"]
    assert (busy["people"] >= 1).all() and (busy["people_contacts"] == 0).all()
    assert summary["contacts"] == 0
    delays = pd.read_parquet(out / "stock_delay.parquet")
    assert set(delays["strategy"]) == {"removal"} and len(delays) >= 2
    table = (out / "table5.md").read_text()
    assert table.startswith("# Table V")
    assert "| f | busy | removal | w/o | 1 |" in table
    assert (out / "fig_stock_delay.png").stat().st_size > 1000
    # a rerun reuses every episode
    again = people.run(TINY, tmp_path, envs="f", n=1, strategies="bypass,removal", workers=1)
    assert again["episodes"] == summary["episodes"]


def test_an_unknown_people_level_is_one_line_and_exit_2(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        app, ["--artifacts", str(tmp_path), "--set", "people.level=crowded", "people", "--n", "1"]
    )
    assert result.exit_code == 2
    assert "people.level" in result.output


def test_a_run_without_removals_still_writes_table5(tmp_path: Path) -> None:
    one_level = with_overrides(TINY, ["people_bench.levels=[busy]", "people_bench.social=[true]"])
    summary = people.run(one_level, tmp_path, envs="b", n=1, strategies="bypass", workers=1)
    assert summary["moved_boxes"] == 0
    assert "| b | busy | bypass | w | 1 |" in (tmp_path / "people" / "table5.md").read_text()


def test_the_stock_pose_delays_run_in_parallel_and_resume_from_their_parts(
    tmp_path: Path,
) -> None:
    run = dict(envs="f", n=1, strategies="removal")
    people.run(TINY, tmp_path, workers=2, **run)
    out = tmp_path / "people"
    first = pd.read_parquet(out / "stock_delay.parquet")
    episodes = pd.read_parquet(out / "episodes.parquet")
    parts = sorted((out / "stock_delay_parts").glob("*.json"))
    assert len(parts) == int(episodes["success"].sum()) == 4  # removal, w and w/o, 2 levels
    # A torn part is walked again, the others are read back: the same rows, in one process.
    parts[0].write_text("{", encoding="utf-8")
    people.run(TINY, tmp_path, workers=1, **run)
    again = pd.read_parquet(out / "stock_delay.parquet")
    pd.testing.assert_frame_equal(first, again)
    assert parts[0].read_text(encoding="utf-8").startswith("{\n")

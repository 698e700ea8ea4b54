"""The docs' worked example: a strategy written outside the package, benchmarked beside
the paper's, in the table and the report (docs/custom_strategy.md)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from namo_cli.errors import NamoInputError
from namo_cli.factory import make_strategy
from namo_cli.params import Params
from stages import benchmark, report

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"
REFERENCE = "detour_threshold:DetourThreshold"


@pytest.fixture()
def examples_on_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(EXAMPLES))


def test_the_docs_strategy_runs_in_the_benchmark_and_its_table(
    tmp_path: Path, examples_on_path: None
) -> None:
    summary = benchmark.run(
        Params(), tmp_path, strategies=f"bypass,{REFERENCE}", envs="e,b", n=2, workers=1
    )
    assert set(summary["success_rate"]) == {"bypass", "detour_threshold"}
    episodes = pd.read_parquet(tmp_path / "benchmark" / "episodes.parquet")
    mine = episodes[episodes["strategy"] == "detour_threshold"]
    assert len(mine) == 4 and mine["success"].all()
    # b's detour is 2.8x the shortest path: the threshold removes; e's is short: it bypasses.
    assert set(mine[mine["scene"] == "b"]["actions"]) == {"box1:remove"}
    assert set(mine[mine["scene"] == "e"]["actions"]) == {"box1:bypass"}
    table = (tmp_path / "benchmark" / "table2.md").read_text()
    assert "| detour_threshold |" in table
    report.run(Params(), tmp_path)
    assert "detour_threshold" in (tmp_path / "report" / "report.md").read_text()


def test_a_bad_reference_is_one_input_error() -> None:
    with pytest.raises(NamoInputError, match="cannot be imported"):
        make_strategy("no_such_module_xyz:Thing", Params(), Path("."))
    with pytest.raises(NamoInputError, match="no name or no decide"):
        make_strategy("pathlib:Path", Params(), Path("."))

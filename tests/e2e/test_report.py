"""`namo report`: the tables beside the paper's, with the figures next to report.md."""

from __future__ import annotations

from pathlib import Path

import pytest

from namo_cli.errors import MissingArtifactError
from namo_cli.params import Params
from stages import benchmark, report


def test_report_needs_the_benchmark(tmp_path: Path) -> None:
    with pytest.raises(MissingArtifactError, match="run `namo benchmark`"):
        report.run(Params(), tmp_path)


def test_report_after_a_tiny_benchmark(tmp_path: Path) -> None:
    benchmark.run(Params(), tmp_path, strategies="bypass,removal", envs="e,f", n=1, workers=2)
    summary = report.run(Params(), tmp_path)
    text = Path(summary["report"]).read_text()
    assert "## Table II" in text
    assert "| f | Priority removal |" in text and "21.0 ± 2.3" in text  # paper beside
    assert "Not run yet: `namo train-stock`" in text  # a missing stage says what makes it
    assert "Not run yet: `namo benchmark --tier realistic`" in text
    for name in summary["figures"]:
        assert (tmp_path / "report" / name).stat().st_size > 5_000
        assert f"]({name})" in text
    assert "Not run yet: `namo benchmark --envs buildings" in text
    # removal removes in e and f: the rest of the way after each removal is summarised
    assert "## Tables II-III: the rest of the way after each removal" in text
    assert "| simple | removal | 3 | 0 | 0 | 0 (0) |" in text


def test_report_carries_table_4_when_the_buildings_ran(tmp_path: Path) -> None:
    benchmark.run(Params(), tmp_path, strategies="bypass", envs="e", n=1, workers=1)
    benchmark.run(
        Params(), tmp_path, strategies="bypass", envs="citi_ing", n=1, workers=1, name="buildings"
    )
    text = Path(report.run(Params(), tmp_path)["report"]).read_text()
    table4 = text.split("## Table IV", 1)[1].split("\n## ", 1)[0]
    assert "| buildings | Priority bypass | 1 |" in table4
    assert "### Failures by reason" in table4 and "no_detour" in table4

"""The rest-of-the-way measure after removals: rows from episode records, and its
summary's counts (no path, grown against the stock pose and against the estimate)."""

from __future__ import annotations

import json
import math

import pandas as pd

from namo_cli.experiments.rest_paths import (
    growth,
    rest_path_markdown,
    rest_path_rows,
    rest_path_summary,
)


def _removal(
    rest: float | None,
    at_stock: float | None,
    predicted: float | None = None,
    slipped: bool = False,
    success: bool = True,
) -> dict:
    return {
        "box": "box1",
        "success": success,
        "slipped": slipped,
        "stock_error_m": 0.3 if rest is None else 0.01,
        "rest_path_m": rest,
        "rest_path_at_stock_m": at_stock,
        "rest_predicted_m": predicted,
        "rest_redecided": rest is None,
    }


def _episodes() -> pd.DataFrame:
    removals = [
        [_removal(5.0, 5.0, 5.2)],  # as planned
        [_removal(None, 4.0), _removal(4.1, 4.0)],  # re-blocked, then removed again
        [_removal(6.0, 5.0, slipped=True)],  # a slip: 20 % longer
        [_removal(3.0, 3.0, 2.0)],  # the estimate was 50 % short
        [_removal(3.0, 3.0, 4.0)],  # the estimate planned a longer way
        [_removal(9.0, 1.0, success=False)],  # failed removals are not counted
        [{"box": "box1", "success": True}],  # an older record without the measure
    ]
    return pd.DataFrame(
        {
            "tier": "simple",
            "scene": [f"s{k}" for k in range(len(removals))],
            "strategy": "ours",
            "seed": 0,
            "removals_json": [json.dumps(r) for r in removals],
        }
    )


def test_rows_keep_successful_measured_removals_only() -> None:
    rows = rest_path_rows(_episodes())
    assert len(rows) == 6
    assert math.isinf(rows["rest_path_m"].iloc[1])
    assert rows["rest_predicted_m"].isna().sum() == 3


def test_growth_marks_no_path_and_missing_reference() -> None:
    grown = growth(pd.Series([6.0, math.inf, 2.0, 0.0]), pd.Series([5.0, 4.0, math.inf, 0.0]))
    assert abs(grown.iloc[0] - 0.2) < 1e-12
    assert math.isinf(grown.iloc[1])
    assert math.isnan(grown.iloc[2])
    assert grown.iloc[3] == 0.0


def test_summary_counts() -> None:
    (summary,) = rest_path_summary(rest_path_rows(_episodes())).to_dict("records")
    assert summary["removals"] == 6
    assert summary["no_path"] == 1
    assert summary["off_stock"] == 1
    assert summary["grown_vs_stock"] == 2  # the re-blocked one and the slip
    assert summary["grown_vs_stock_slipped"] == 1
    assert math.isinf(summary["max_growth_vs_stock"])
    assert summary["estimated"] == 3
    assert summary["grown_vs_predicted"] == 1
    assert summary["shorter_than_predicted"] == 1
    assert abs(summary["max_growth_vs_predicted"] - 0.5) < 1e-12
    assert summary["redecided"] == 1


def test_markdown_is_empty_without_measured_removals() -> None:
    assert rest_path_markdown(rest_path_rows(_episodes().iloc[6:])) == ""
    assert (
        "| simple | ours | 6 | 1 | 1 | 2 (1) | no path | 3 | 1 | +50.0 % | 1 | 1 |"
        in rest_path_markdown(rest_path_rows(_episodes()))
    )

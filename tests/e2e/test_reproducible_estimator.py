"""Two runs of a small collect + train give the same dataset (but the wall-clock columns)
and the same estimator figures, fold by fold (issue: figures must reproduce)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from namo_cli.cost.dataset import WALL_CLOCK_COLUMNS
from namo_cli.params import Params, with_overrides
from stages import collect_costs, train_cost

PARAMS = with_overrides(Params(), ("collect_costs.procedural_maps=2", "train_cost.cv_folds=3"))


def _run(root: Path) -> tuple[pd.DataFrame, dict]:
    collect_costs.run(PARAMS, root, n=12, workers=1)
    train_cost.run(PARAMS, root, epochs=3)
    frame = pd.read_parquet(root / "costs" / "dataset.parquet")
    metrics = json.loads((root / "costs" / "metrics.json").read_text())
    return frame, metrics


def test_two_runs_give_the_same_data_and_figures(tmp_path: Path) -> None:
    a_frame, a = _run(tmp_path / "a")
    b_frame, b = _run(tmp_path / "b")
    keep = [c for c in a_frame.columns if c not in WALL_CLOCK_COLUMNS]
    pd.testing.assert_frame_equal(a_frame[keep], b_frame[keep])
    assert a["model"] == "linear" and a["target"] == "execution_s"
    for key in ("d_abs", "d_avg", "ratio_d_abs_d_avg"):
        assert a[key] == b[key], key
    for family in ("gbt", "linear", "linear_lengths", "linear_baseline", "mean"):
        name = f"removal_model_{family}.json"
        model_a = json.loads((tmp_path / "a" / "costs" / name).read_text())
        model_b = json.loads((tmp_path / "b" / "costs" / name).read_text())
        assert model_a["state"] == model_b["state"], family
    assert a["cross_validation"]["folds"] == b["cross_validation"]["folds"]
    table_a = pd.read_parquet(tmp_path / "a" / "costs" / "estimators.parquet")
    table_b = pd.read_parquet(tmp_path / "b" / "costs" / "estimators.parquet")
    cols = [c for c in table_a.columns if c != "fit_wall_s"]
    pd.testing.assert_frame_equal(table_a[cols], table_b[cols])

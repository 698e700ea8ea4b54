"""Estimator families compared on the same folds (namo_cli.cost.comparison)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from namo_cli.cost.comparison import (
    TABLE_COLUMNS,
    ComparisonConfig,
    best_family,
    compare,
    curve_sizes,
    fold_of,
    learning_curve_markdown,
    markdown_table,
    noise_floor,
    plot_learning_curves,
    subsample,
)
from namo_cli.cost.families import FamilyConfig
from namo_cli.cost.features import FEATURE_NAMES
from namo_cli.params import TrainCostParams

FAST = ("mean", "linear", "gbt")
#: Small trees and one CNN epoch: these tests check the bookkeeping, not the models.
QUICK = FamilyConfig(gbt_max_iter=50, cnn=TrainCostParams(epochs=1))


def _data(n: int, seed: int = 0) -> tuple[pd.DataFrame, np.ndarray, np.ndarray]:
    """Rows in a shuffled order with gappy sample indices; y linear in two features."""
    rng = np.random.default_rng(seed)
    index = rng.permutation(np.arange(0, 3 * n, 3))
    x = rng.uniform(0.0, 2.0, size=(n, len(FEATURE_NAMES)))
    a, b = FEATURE_NAMES.index("nav_length_m"), FEATURE_NAMES.index("pull_length_m")
    y = 4.0 + 2.0 * x[:, a] + 1.5 * x[:, b] + 0.1 * rng.standard_normal(n)
    frame = pd.DataFrame({"sample_index": index, "total_s": y, "execution_s": y - 0.1})
    masks = rng.random((n, 3, 16, 16)) < 0.2
    return frame, masks, x


def test_folds_depend_on_the_sample_alone():
    index = np.arange(1000)
    folds = fold_of(index, 5, seed=3)
    assert set(folds.tolist()) == set(range(5))
    assert np.all(np.abs(np.bincount(folds) - 200) < 50)
    perm = np.random.default_rng(0).permutation(1000)
    np.testing.assert_array_equal(fold_of(index[perm], 5, 3), folds[perm])  # row order
    np.testing.assert_array_equal(fold_of(index[:100], 5, 3), folds[:100])  # other samples
    assert not np.array_equal(fold_of(index, 5, 4), folds)  # the seed matters
    with pytest.raises(ValueError):
        fold_of(index, 1, 3)


def test_subsamples_are_nested_and_order_free():
    index = np.arange(0, 600, 2)
    small, large = subsample(index, 50, 1), subsample(index, 100, 1)
    assert len(small) == 50 and len(large) == 100
    assert set(index[small]) <= set(index[large])
    perm = np.random.default_rng(1).permutation(len(index))
    assert set(index[perm][subsample(index[perm], 50, 1)]) == set(index[small])
    assert curve_sizes(300, (50, 100, 200, 500)) == [50, 100, 200, 300]
    assert curve_sizes(100, (50, 100)) == [50, 100]


def test_every_family_sees_the_same_folds():
    frame, masks, x = _data(120)
    cfg = ComparisonConfig(folds=4, seed=2, sizes=(60,))
    res = compare(frame, masks, x, families=(*FAST, "cnn"), cfg=cfg, family_cfg=QUICK)
    expected = dict(
        zip(frame["sample_index"], fold_of(frame["sample_index"].to_numpy(), 4, 2), strict=True)
    )
    for (_family, _n), part in res.predictions.groupby(["family", "n"]):
        got = dict(zip(part["sample_index"], part["fold"], strict=True))
        assert got == {i: expected[i] for i in got}
    by_family = {
        f: sorted(p["sample_index"].tolist())
        for f, p in res.predictions[res.predictions["n"] == 60].groupby("family")
    }
    assert len({tuple(v) for v in by_family.values()}) == 1 and len(by_family) == 4
    assert sorted(set(res.table["n"])) == [60, 120]


def test_metrics_and_ranking_on_linear_data():
    frame, masks, x = _data(100)
    res = compare(
        frame, masks, x, families=FAST, cfg=ComparisonConfig(folds=5, sizes=()), family_cfg=QUICK
    )
    assert list(res.table.columns) == list(TABLE_COLUMNS)
    pooled = res.pooled().set_index("family")
    assert pooled.loc["mean", "ratio"] == pytest.approx(1.0)
    assert pooled.loc["linear", "ratio"] < 0.2 < pooled.loc["gbt", "ratio"] < 1.0
    assert best_family(res.table) == "linear"
    # pooled D_abs is the mean absolute error of every out-of-fold prediction
    lin = res.predictions[res.predictions["family"] == "linear"]
    assert len(lin) == 100
    assert pooled.loc["linear", "d_abs_s"] == pytest.approx(
        np.mean(np.abs(lin["predicted_s"] - lin["y_s"]))
    )
    assert pooled.loc["linear", "d_avg_s"] == pytest.approx(
        np.mean(np.abs(lin["mean_s"] - lin["y_s"]))
    )
    folds = res.table[(res.table["family"] == "linear") & (res.table["fold"] >= 0)]
    assert folds["n_test"].sum() == 100 and len(folds) == 5


def test_comparison_is_deterministic_and_uses_the_target():
    frame, masks, x = _data(60, seed=4)
    cfg = ComparisonConfig(folds=3, sizes=(30,))
    a = compare(frame, masks, x, families=FAST, cfg=cfg, family_cfg=QUICK).table.drop(
        columns="fit_wall_s"
    )
    b = compare(frame, masks, x, families=FAST, cfg=cfg, family_cfg=QUICK).table.drop(
        columns="fit_wall_s"
    )
    pd.testing.assert_frame_equal(a, b)
    other = ComparisonConfig(folds=3, sizes=(30,), target="execution_s")
    c = compare(frame, masks, x, families=("mean",), cfg=other).table
    assert set(c["target"]) == {"execution_s"}


def test_unknown_family_and_duplicates_are_refused():
    frame, masks, x = _data(20)
    with pytest.raises(ValueError, match="unknown"):
        compare(frame, masks, x, families=("forest",))
    dup = frame.assign(sample_index=0)
    with pytest.raises(ValueError, match="duplicate"):
        compare(dup, masks, x, families=("mean",))


def test_noise_floor_of_repeated_situations():
    rng = np.random.default_rng(7)
    groups, k, sigma = 400, 5, 2.0
    means = rng.uniform(10.0, 30.0, groups)
    y = np.repeat(means, k) + sigma * rng.standard_normal(groups * k)
    frame = pd.DataFrame({"situation": np.repeat(np.arange(groups), k), "total_s": y})
    single = pd.DataFrame({"situation": [-1, -2], "total_s": [100.0, -100.0]})  # ignored
    floor = noise_floor(pd.concat([frame, single]), "situation")
    expected = sigma * math.sqrt(2.0 / math.pi)  # E|N(0, sigma)|
    assert floor.n_groups == groups and floor.n_runs == groups * k
    assert floor.d_abs_unbiased_s == pytest.approx(expected, rel=0.05)
    assert floor.d_abs_s == pytest.approx(expected * math.sqrt((k - 1) / k), rel=0.05)
    assert floor.d_avg_s > 3 * floor.d_abs_s and floor.ratio < 0.35
    none = noise_floor(single, "situation")
    assert none.n_runs == 0 and math.isnan(none.d_abs_s)


def test_markdown_tables_shape(tmp_path):
    frame, masks, x = _data(60)
    res = compare(
        frame, masks, x, families=FAST, cfg=ComparisonConfig(folds=3, sizes=(30,)), family_cfg=QUICK
    )
    lines = markdown_table(res.table).strip().splitlines()
    assert len(lines) == 2 + len(FAST)
    assert all(line.count("|") == 7 for line in lines)
    assert lines[2].startswith("| mean | 60 |")
    floor = noise_floor(pd.DataFrame({"g": [0, 0, 1, 1], "total_s": [1.0, 2.0, 3.0, 5.0]}), "g")
    with_floor = markdown_table(res.table, floor).strip().splitlines()
    assert all(line.count("|") == 9 for line in with_floor)
    curve = learning_curve_markdown(res.table).strip().splitlines()
    assert curve[0] == "| family | n=30 | n=60 |" and len(curve) == 2 + len(FAST)
    png = tmp_path / "curves.png"
    plot_learning_curves(res.table, png, "test", floor)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

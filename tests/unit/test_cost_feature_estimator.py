"""The feature-model estimator ``ours`` uses (namo_cli.cost.feature_estimator)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from namo_cli.cost.families import SAVABLE_FAMILIES, FamilyConfig, make_model
from namo_cli.cost.feature_estimator import (
    FeatureRemovalTime,
    load_feature_estimator,
    plan_lengths,
    plan_rotation_rad,
    situation_row,
)
from namo_cli.cost.features import FEATURE_NAMES, feature_matrix
from namo_cli.cost.masks import removal_masks
from namo_cli.errors import MissingArtifactError
from namo_cli.geometry.grid import GridSpec

SPEC = GridSpec((240, 240), 0.025, 0.0, 0.0)
STATIC = np.zeros(SPEC.shape, dtype=bool)
STATIC[:, :8] = STATIC[:, -8:] = STATIC[:8, :] = STATIC[-8:, :] = True
STATIC[100:140, 150:160] = True
PLAN = SimpleNamespace(
    nav_xy=np.array([[2.0, 3.0], [2.6, 3.0]]),
    # the box turns a quarter turn one way and back a little
    pull=SimpleNamespace(
        length_m=0.8,
        box_poses=np.array([[3.0, 3.0, 3.0], [3.0, 3.4, 3.0 + math.pi / 2], [3.0, 3.8, 4.5]]),
    ),
)
QUICK = FamilyConfig(gbt_max_iter=20)


def _training_set(n: int = 80) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, 3.0, size=(n, len(FEATURE_NAMES)))
    return x, 2.0 + 1.5 * x[:, 0] + 3.0 * x[:, 1] + rng.normal(0.0, 0.1, n)


def _situation() -> dict:
    return dict(
        static=STATIC,
        spec=SPEC,
        robot_xy_m=(2.0, 3.0),
        box_pose=(3.0, 3.0, 0.0),
        box_size_m=(0.4, 0.4),
        stock_xy_m=(3.0, 4.0),
        plan=PLAN,
        robot_yaw_rad=0.3,
    )


def test_plan_lengths() -> None:
    assert plan_lengths(PLAN) == pytest.approx((0.6, 0.8))


def test_plan_rotation_sums_the_turns_across_the_wrap() -> None:
    turned = 3.0 + math.pi / 2
    # 3.0 -> 3.0 + pi/2 wraps past pi: a quarter turn, not three quarters
    assert plan_rotation_rad(PLAN) == pytest.approx(math.pi / 2 + abs(4.5 - turned))
    still = SimpleNamespace(pull=SimpleNamespace(box_poses=np.zeros((1, 3))))
    assert plan_rotation_rad(still) == 0.0


@pytest.mark.parametrize("family", SAVABLE_FAMILIES)
def test_every_savable_family_round_trips_to_the_same_prediction(
    tmp_path: Path, family: str
) -> None:
    x, y = _training_set()
    est = FeatureRemovalTime(family, make_model(family, QUICK).fit(x, None, y))
    path = tmp_path / "m.json"
    est.save(path, {"n_train": len(y)})
    again = load_feature_estimator(path)
    assert again.name == family and again.needs_plan == est.needs_plan
    assert again.predict_s(**_situation()) == est.predict_s(**_situation())
    assert json.loads(path.read_text())["format"] == "namo-removal-time-model-1"


def test_the_decision_sees_the_features_the_dataset_would_record() -> None:
    """predict_s = the model on feature_matrix of the dataset-shaped row and its masks."""
    x, y = _training_set()
    model = make_model("gbt", QUICK).fit(x, None, y)
    est = FeatureRemovalTime("gbt", model)
    sit = _situation()
    row = situation_row(
        SPEC, (2.0, 3.0, 0.3), sit["box_pose"], sit["box_size_m"], sit["stock_xy_m"],
        (0.6, 0.8), 40, 0.225, plan_rotation_rad(PLAN),
    )  # fmt: skip
    masks = removal_masks(STATIC, SPEC, (2.0, 3.0), (3.0, 3.0, 0.0), (0.4, 0.4), (3.0, 4.0))
    feats = feature_matrix(row, masks[None])
    assert feats[0, FEATURE_NAMES.index("stock_move_m")] == pytest.approx(1.0)
    assert feats[0, FEATURE_NAMES.index("nav_length_m")] == pytest.approx(0.6)
    assert feats[0, FEATURE_NAMES.index("start_turn_rad")] == pytest.approx(0.3)
    assert feats[0, FEATURE_NAMES.index("pull_rotation_rad")] == pytest.approx(
        plan_rotation_rad(PLAN)
    )
    assert est.predict_s(**sit) == pytest.approx(float(model.predict(feats, None)[0]))


def test_a_planned_family_needs_the_plan_and_a_geometry_one_does_not() -> None:
    x, y = _training_set()
    sit = _situation() | {"plan": None}
    planned = FeatureRemovalTime("linear", make_model("linear").fit(x, None, y))
    with pytest.raises(ValueError, match="needs the planned removal"):
        planned.predict_s(**sit)
    geom = FeatureRemovalTime("linear_geom", make_model("linear_geom").fit(x, None, y))
    assert not geom.needs_plan and math.isfinite(geom.predict_s(**sit))


@pytest.mark.parametrize(
    "text",
    [
        "{",
        '{"format": "other"}',
        '{"format": "namo-removal-time-model-1", "family": "cnn"}',
        '{"format": "namo-removal-time-model-1", "family": "linear", "state": {"coef": [1]},'
        ' "mask_px": 40, "mask_resolution_m": 0.225, "openness_radius_m": 1,'
        ' "max_clearance_m": 3}',
        '{"format": "namo-removal-time-model-1", "family": "gbt", "state": {"lightgbm_model":'
        ' "tree"}, "mask_px": 40, "mask_resolution_m": 0.225, "openness_radius_m": 1,'
        ' "max_clearance_m": 3}',
    ],
)
def test_a_bad_model_file_names_train_cost(tmp_path: Path, text: str) -> None:
    path = tmp_path / "m.json"
    path.write_text(text)
    with pytest.raises(MissingArtifactError, match="namo train-cost"):
        load_feature_estimator(path)

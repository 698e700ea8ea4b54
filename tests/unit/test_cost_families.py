"""Removal-time features and model families (namo_cli.cost.features, namo_cli.cost.families)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
import torch

from namo_cli.cost.families import (
    FAMILIES,
    CostNetWithFeatures,
    FamilyConfig,
    deterministic,
    make_model,
)
from namo_cli.cost.features import (
    FEATURE_NAMES,
    GEOMETRY_FEATURES,
    PLANNED_FEATURES,
    feature_frame,
)
from namo_cli.errors import ParamsError
from namo_cli.params import TrainCostParams

PX = 16
RES = 0.225
TINY_CNN = FamilyConfig(cnn=TrainCostParams(epochs=2, batch_size=8))


def _row(**over: float) -> dict[str, float]:
    row = dict(
        robot_x_m=0.0, robot_y_m=0.0, robot_yaw_rad=0.0,
        box_x_m=1.0, box_y_m=0.0, box_yaw_rad=0.0, box_size_x_m=0.4, box_size_y_m=0.3,
        stock_x_m=1.0, stock_y_m=0.6, stock_move_m=0.6, nav_length_m=0.9, pull_length_m=0.7,
        pull_rotation_rad=0.0,
        mask_resolution_m=RES, mask_origin_x_m=-PX * RES / 2, mask_origin_y_m=-PX * RES / 2,
    )  # fmt: skip
    row.update(over)
    return row


def test_geometry_features_of_a_known_situation():
    masks = np.zeros((1, 3, PX, PX), dtype=bool)
    f = feature_frame(pd.DataFrame([_row()]), masks).iloc[0]
    assert f["robot_box_m"] == pytest.approx(1.0)
    assert f["robot_stock_m"] == pytest.approx(math.hypot(1.0, 0.6))
    assert f["approach_pull_angle_rad"] == pytest.approx(math.pi / 2)
    assert f["start_turn_rad"] == pytest.approx(0.0)
    assert f["pull_axis_angle_rad"] == pytest.approx(0.0)
    # grasped face: the -x one, so the robot ends facing +x (no turn) and backs out along
    # -x while the stock lies along +y
    assert f["grasp_turn_rad"] == pytest.approx(0.0)
    assert f["pull_turn_rad"] == pytest.approx(math.pi / 2)
    assert f["box_long_m"] == pytest.approx(0.4) and f["box_short_m"] == pytest.approx(0.3)
    assert f["box_area_m2"] == pytest.approx(0.12)
    assert f["nav_excess_m"] == pytest.approx(-0.1)
    assert f["pull_excess_m"] == pytest.approx(0.1)
    # no obstacle in the window: clearances at the cap, everything open
    assert f["box_gap_m"] == pytest.approx(3.0) and f["box_openness"] == pytest.approx(1.0)


def test_turn_and_diagonal_pull():
    row = _row(robot_yaw_rad=math.pi, stock_x_m=1.5, stock_y_m=0.5)
    f = feature_frame(pd.DataFrame([row]), np.zeros((1, 3, PX, PX), bool)).iloc[0]
    assert f["start_turn_rad"] == pytest.approx(math.pi)  # the box is behind the robot
    assert f["pull_axis_angle_rad"] == pytest.approx(math.pi / 4)
    assert f["approach_pull_angle_rad"] == pytest.approx(math.pi / 4)
    assert f["grasp_turn_rad"] == pytest.approx(math.pi)


def test_grasped_face_follows_the_size_normalised_rule():
    # robot below-left: |dx|/0.4 = 1.0 < |dy|/0.3 = 1.33 -> the -y face is grasped
    row = _row(
        robot_x_m=0.6, robot_y_m=-0.4, robot_yaw_rad=math.pi / 2, stock_x_m=1.0, stock_y_m=-0.6
    )
    f = feature_frame(pd.DataFrame([row]), np.zeros((1, 3, PX, PX), bool)).iloc[0]
    assert f["grasp_turn_rad"] == pytest.approx(0.0)  # already facing +y
    assert f["pull_turn_rad"] == pytest.approx(0.0)  # the stock is straight behind


def test_clearance_to_a_wall_in_the_static_mask():
    masks = np.zeros((1, 3, PX, PX), dtype=bool)
    # a wall column whose left face lies at x = origin + 12 * RES = 0.9 m
    masks[0, 0, :, 12] = True
    f = feature_frame(pd.DataFrame([_row()]), masks).iloc[0]
    # box spans x in [0.8, 1.2]: the wall face at 0.9 overlaps it -> gap 0
    assert f["box_wall_m"] == pytest.approx(0.0)
    assert f["box_gap_m"] == pytest.approx(0.0)
    moved = feature_frame(pd.DataFrame([_row(box_x_m=0.3, stock_x_m=0.3)]), masks).iloc[0]
    # box right face at 0.5, wall face at 0.9
    assert moved["box_gap_m"] == pytest.approx(0.4, abs=1e-9)
    assert moved["box_wall_m"] == pytest.approx(0.6, abs=1e-9)
    assert moved["robot_clearance_m"] == pytest.approx(0.9, abs=1e-9)
    assert moved["box_openness"] < 1.0


def test_missing_column_is_named():
    frame = pd.DataFrame([_row()]).drop(columns=["pull_length_m"])
    with pytest.raises(ValueError, match="pull_length_m"):
        feature_frame(frame, np.zeros((1, 3, PX, PX), bool))


def test_feature_groups_partition_the_names():
    assert set(GEOMETRY_FEATURES) | set(PLANNED_FEATURES) == set(FEATURE_NAMES)
    assert not set(GEOMETRY_FEATURES) & set(PLANNED_FEATURES)


def _synthetic(n: int, seed: int, step: bool = False) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 2.0, size=(n, len(FEATURE_NAMES)))
    a, b = FEATURE_NAMES.index("nav_length_m"), FEATURE_NAMES.index("stock_move_m")
    if step:
        y = 5.0 + 8.0 * (x[:, b] > 1.0) + 0.05 * rng.standard_normal(n)
    else:
        y = 3.0 + 2.0 * x[:, a] + 3.0 * x[:, b] + 0.05 * rng.standard_normal(n)
    return x, y


def _mae(model_name: str, x: np.ndarray, y: np.ndarray, n_train: int) -> float:
    model = make_model(model_name).fit(x[:n_train], None, y[:n_train])
    return float(np.mean(np.abs(model.predict(x[n_train:], None) - y[n_train:])))


def test_linear_beats_mean_on_linear_data():
    x, y = _synthetic(80, 1)
    assert _mae("linear", x, y, 60) < 0.2 * _mae("mean", x, y, 60)


def test_gbt_beats_linear_on_a_step():
    x, y = _synthetic(200, 2, step=True)
    assert _mae("gbt", x, y, 150) < 0.5 * _mae("linear", x, y, 150)


def test_geometry_families_ignore_planned_features():
    x, y = _synthetic(60, 3)
    scrambled = x.copy()
    for name in PLANNED_FEATURES:
        scrambled[:, FEATURE_NAMES.index(name)] = 99.0
    for family in ("linear_geom", "gbt_geom"):
        a = make_model(family).fit(x, None, y).predict(x, None)
        b = make_model(family).fit(scrambled, None, y).predict(scrambled, None)
        np.testing.assert_array_equal(a, b)
    full = make_model("linear").fit(x, None, y).predict(x, None)
    assert not np.array_equal(full, make_model("linear").fit(scrambled, None, y).predict(x, None))


def test_mean_predicts_training_mean():
    x, y = _synthetic(10, 4)
    np.testing.assert_allclose(make_model("mean").fit(x, None, y).predict(x[:3], None), y.mean())


@pytest.mark.parametrize("family", list(FAMILIES))
def test_two_fits_give_identical_predictions(family):
    rng = np.random.default_rng(5)
    n = 24
    x, y = _synthetic(n, 5)
    masks = rng.random((n, 3, PX, PX)) < 0.3
    a = make_model(family, TINY_CNN).fit(x, masks, y).predict(x, masks)
    b = make_model(family, TINY_CNN).fit(x, masks, y).predict(x, masks)
    assert a.shape == (n,) and np.isfinite(a).all()
    np.testing.assert_array_equal(a, b)
    other = make_model(family, dataclasses.replace(TINY_CNN, seed=7)).fit(x, masks, y)
    if family in ("cnn", "cnn_features"):  # another seed, another network
        assert not np.array_equal(a, other.predict(x, masks))


def test_cnn_features_learns_from_the_features():
    # Masks of noise: only the joined features can explain y, so the plain CNN cannot.
    x, y = _synthetic(64, 6)
    masks = np.random.default_rng(6).random((64, 3, PX, PX)) < 0.3
    cfg = FamilyConfig(cnn=TrainCostParams(epochs=20, batch_size=8, augment=False))
    errors = {}
    for family in ("cnn", "cnn_features"):
        model = make_model(family, cfg).fit(x[:48], masks[:48], y[:48])
        errors[family] = np.mean(np.abs(model.predict(x[48:], masks[48:]) - y[48:]))
    assert errors["cnn_features"] < 0.7 * errors["cnn"]


def test_net_with_features_uses_them():
    torch.manual_seed(0)
    net = CostNetWithFeatures(3, mask_px=PX).eval()
    masks = torch.zeros(2, 3, PX, PX)
    out = net(masks, torch.zeros(2, 3))
    assert out.shape == (2,)
    assert not torch.equal(out, net(masks, torch.ones(2, 3)))


def test_deterministic_restores_torch_settings():
    before = (torch.are_deterministic_algorithms_enabled(), torch.get_num_threads())
    with deterministic(1):
        assert torch.are_deterministic_algorithms_enabled()
        assert torch.get_num_threads() == 1
    assert (torch.are_deterministic_algorithms_enabled(), torch.get_num_threads()) == before


def test_unknown_family_is_a_params_error():
    with pytest.raises(ParamsError, match="known: mean"):
        make_model("forest")


def test_feature_models_refuse_missing_features():
    with pytest.raises(ValueError, match="features"):
        make_model("linear").fit(None, np.zeros((4, 3, PX, PX), bool), np.arange(4.0))

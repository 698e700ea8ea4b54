"""The default removal-time estimator: a line through the planned lengths."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from namo_cli.cost.comparison import fold_of
from namo_cli.cost.linear import (
    LinearRemovalTime,
    cross_validate_linear,
    fit_linear,
    load_linear,
    plan_lengths,
)
from namo_cli.errors import MissingArtifactError
from namo_cli.params import Params
from namo_cli.platforms.realistic import traverse_time_s
from namo_cli.platforms.tiers import realistic_params


def test_the_fit_recovers_a_known_line_and_beats_the_mean_out_of_fold() -> None:
    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, 3.0, size=(200, 2))
    y = 2.0 + 1.5 * x[:, 0] + 3.0 * x[:, 1] + rng.normal(0.0, 0.1, 200)
    assert np.allclose(fit_linear(x, y), [2.0, 1.5, 3.0], atol=0.05)
    pred, cv = cross_validate_linear(x, y, fold_of(np.arange(200), 5, 0))
    assert cv["ratio"] < 0.1 and len(cv["folds"]) == 5
    assert np.abs(pred - y).mean() == pytest.approx(cv["d_abs"])


def test_a_model_round_trips_and_predicts_from_the_plan(tmp_path: Path) -> None:
    model = LinearRemovalTime((1.0, 2.0, 4.0))
    path = tmp_path / "m.json"
    model.save(path, {"n_train": 3})
    again = load_linear(path)
    plan = SimpleNamespace(
        nav_xy=np.array([[0.0, 0.0], [3.0, 4.0]]), pull=SimpleNamespace(length_m=0.5)
    )
    assert plan_lengths(plan) == (5.0, 0.5)
    assert again.predict_s(None, None, (0, 0), (0, 0, 0), (0.4, 0.4), (1, 1), plan=plan) == 13.0
    with pytest.raises(ValueError, match="needs the planned removal"):
        again.predict_s(None, None, (0, 0), (0, 0, 0), (0.4, 0.4), (1, 1))


@pytest.mark.parametrize("text", ["{", '{"format": "other"}', '{"format": 1, "coef": []}'])
def test_a_bad_model_file_names_train_cost(tmp_path: Path, text: str) -> None:
    path = tmp_path / "m.json"
    path.write_text(text)
    with pytest.raises(MissingArtifactError, match="namo train-cost"):
        load_linear(path)


def test_the_differential_drive_pays_for_its_turns() -> None:
    params = realistic_params(Params())
    r = params.realistic
    straight = np.array([[0.0, 0.0], [2.0, 0.0]])
    assert traverse_time_s(2.0, straight, 0.0, params) == pytest.approx(2.0 / r.speed_mps)
    corner = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    turn = (math.pi / 2) / (r.yaw_rate_radps * r.turn_efficiency)
    assert traverse_time_s(4.0, corner, 0.0, params) == pytest.approx(4.0 / r.speed_mps + turn)
    # Facing away from the path: a half turn first.
    behind = traverse_time_s(2.0, straight, math.pi, params)
    assert behind == pytest.approx(
        2.0 / r.speed_mps + math.pi / (r.yaw_rate_radps * r.turn_efficiency)
    )

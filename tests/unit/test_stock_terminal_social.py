"""The success step's social charge (issue 15): ``improved`` w scost only, eq. (1) else."""

from __future__ import annotations

import numpy as np
import pytest

from namo_cli.geometry.grid import GridSpec
from namo_cli.params import load_params
from namo_cli.stock.env import StockRegionEnv
from namo_cli.stock.situation import StockSituation
from namo_cli.stock.situations import bank_from_situations
from namo_cli.stock.training import _make_env, resolve_config

UP, LEFT, DOWN = 0, 1, 3


def graded_situation() -> StockSituation:
    """A 0.4 m box on a horizontal dilated path (rows 70..90); social cost = row / 200.

    Up and down clear the path in the same number of moves but end on different social
    costs, so the final pose's cost is not a constant of the episode.
    """
    spec = GridSpec((160, 160), 0.025)
    visible = np.ones(spec.shape, dtype=bool)
    path = np.zeros(spec.shape, dtype=bool)
    path[70:91, :] = True
    social = np.repeat((np.arange(160) / 200.0)[:, None], 160, axis=1)
    x, y = spec.cell_to_world(80, 80)
    return StockSituation(
        spec=spec,
        visible=visible,
        path_dilated=path,
        box_pose=(x, y, 0.0),
        box_size_m=(0.4, 0.4),
        social_cost=social,
        robot_xy_m=spec.cell_to_world(80, 20),
    )


@pytest.fixture(scope="module")
def bank():
    return bank_from_situations([graded_situation()])


def run_to_success(env: StockRegionEnv, action: int) -> tuple[list[float], tuple[int, int]]:
    """Rewards of one episode moving ``action`` until the pose is valid; the final cell."""
    env.reset(seed=0, options={"index": 0})
    rewards = []
    for _ in range(env.max_steps):
        _, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        assert not info["refused"]
        if terminated:
            assert info["valid"]
            return rewards, env.local.cell(*env.offset)
        assert not truncated
    raise AssertionError("no valid pose reached")


@pytest.mark.parametrize("action", [UP, DOWN])
def test_success_step_pays_weight_times_final_social_cost(bank, action: int) -> None:
    situation = graded_situation()
    env = StockRegionEnv(bank, social=True, terminal_social_weight=7.5)
    rewards, (row, col) = run_to_success(env, action)
    expected = -7.5 * float(situation.social_cost[row, col])
    assert expected < -1.0  # the charge is large here: a missing term would show
    assert rewards[-1] == pytest.approx(expected, abs=1e-3)
    # The steps before the last are eq. (1) unchanged: -1 - social at the new pose.
    paper = StockRegionEnv(bank, social=True)
    paper_rewards, _ = run_to_success(paper, action)
    assert rewards[:-1] == pytest.approx(paper_rewards[:-1])
    assert paper_rewards[-1] == 0.0


def test_final_pose_cost_ranks_the_two_ways_out(bank) -> None:
    # Up ends on a higher row (higher social cost) than down: the return must say so.
    env = StockRegionEnv(bank, social=True, terminal_social_weight=10.0)
    up, _ = run_to_success(env, UP)
    down, _ = run_to_success(env, DOWN)
    assert len(up) == len(down)
    assert up[-1] < down[-1] < 0.0


@pytest.mark.parametrize("action", [UP, DOWN])
def test_without_social_cost_the_weight_is_ignored(bank, action: int) -> None:
    env = StockRegionEnv(bank, social=False, terminal_social_weight=10.0)
    rewards, _ = run_to_success(env, action)
    assert rewards[-1] == 0.0
    assert all(r == -1.0 for r in rewards[:-1])


def test_refused_move_is_unchanged_by_the_weight() -> None:
    situation = graded_situation()
    visible = situation.visible.copy()
    visible[:, :60] = False
    blocked = StockSituation(
        situation.spec,
        visible,
        situation.path_dilated,
        situation.box_pose,
        situation.box_size_m,
        situation.social_cost,
        situation.robot_xy_m,
    )
    env = StockRegionEnv(bank_from_situations([blocked]), social=True, terminal_social_weight=10.0)
    env.reset(seed=0, options={"index": 0})
    rewards = [env.step(LEFT)[1] for _ in range(12)]
    assert rewards[-1] == -5.0 and min(rewards) == -5.0


def test_negative_weight_is_refused(bank) -> None:
    with pytest.raises(ValueError, match="terminal_social_weight"):
        StockRegionEnv(bank, terminal_social_weight=-1.0)


def test_paper_config_is_literal_and_improved_charges_w_scost_only(bank) -> None:
    params = load_params(None)
    paper = resolve_config(params, "paper")
    improved = resolve_config(params, "improved")
    w_improved = params.train_stock.improved.terminal_social_weight
    assert params.train_stock.paper.terminal_social_weight == 0.0
    assert w_improved > 0.0
    assert paper.terminal_social_weight(True) == 0.0
    assert improved.terminal_social_weight(False) == 0.0
    assert improved.terminal_social_weight(True) == w_improved
    indices = np.arange(len(bank))
    for config, social, weight in (
        (paper, True, 0.0),
        (improved, False, 0.0),
        (improved, True, w_improved),
    ):
        env = _make_env(bank, config, social, indices)()
        assert env.unwrapped.terminal_social_weight == weight
        assert config.info(social, 0).terminal_social_weight == weight
        env.close()

"""The stock-region environment: checkers, eq. (1) reward cases, determinism, speed."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import namo_cli.stock  # noqa: F401  (registers the environment)
from namo_cli.geometry.grid import GridSpec
from namo_cli.params import Params
from namo_cli.scenes.scene import Rect, Scene
from namo_cli.stock import ENV_ID
from namo_cli.stock.env import MOVES, LocalSituation, StockRegionEnv
from namo_cli.stock.situation import StockSituation
from namo_cli.stock.situations import bank_from_situations, build_bank, scene_context

UP, LEFT, RIGHT, DOWN = 0, 1, 2, 3


def corridor_situation(social: float = 0.5) -> StockSituation:
    """A 4 x 4 m visible square, a horizontal path through the middle, a 0.4 m box on it.

    Unseen space: columns < 60. The dilated path covers rows 70..90.
    """
    spec = GridSpec((160, 160), 0.025)
    visible = np.ones(spec.shape, dtype=bool)
    visible[:, :60] = False
    path = np.zeros(spec.shape, dtype=bool)
    path[70:91, :] = True
    x, y = spec.cell_to_world(80, 80)
    return StockSituation(
        spec=spec,
        visible=visible,
        path_dilated=path,
        box_pose=(x, y, 0.0),
        box_size_m=(0.4, 0.4),
        social_cost=np.full(spec.shape, social),
        robot_xy_m=spec.cell_to_world(80, 20),
    )


def first_valid_up(situation: StockSituation, step_px: int) -> int:
    """Moves straight up until the envelope clears the path (brute force, is_valid)."""
    r, c = situation.box_cell
    k = 0
    while not situation.is_valid((r + k * step_px, c)):
        k += 1
    return k


@pytest.fixture(scope="module")
def bank():
    return bank_from_situations([corridor_situation(), corridor_situation(0.2)])


def hand_scene() -> Scene:
    """6 x 4 m: a 1.4 m corridor with a room above it (door at x 2.5..3.4)."""
    return Scene(
        name="hand",
        kind="custom",
        width_m=6.0,
        height_m=4.0,
        start_region=Rect(0.2, 1.2, 0.8, 2.0),
        goal_region=Rect(5.2, 1.2, 5.8, 2.0),
        static=(
            Rect(0.0, 0.0, 6.0, 0.9),
            Rect(0.0, 2.3, 2.5, 2.4),
            Rect(3.4, 2.3, 6.0, 2.4),
            Rect(1.0, 3.2, 1.6, 3.8),
        ),
    )


@pytest.fixture(scope="module")
def scene_bank():
    params = Params()
    contexts = [
        scene_context(hand_scene(), params),
        scene_context(hand_scene(), params, anywhere=True),
    ]
    return build_bank(contexts, 8, np.random.default_rng(3), params)


def test_environment_is_registered_with_n_steps() -> None:
    spec = gym.registry[ENV_ID]
    assert spec.max_episode_steps == 30


def test_passes_gymnasium_and_sb3_checkers(bank) -> None:
    env = gym.make(ENV_ID, bank=bank)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(StockRegionEnv(bank), warn=True)


def test_spaces_and_observation_channels(bank) -> None:
    env = StockRegionEnv(bank)
    obs, _info = env.reset(seed=0, options={"index": 0})
    assert env.observation_space == gym.spaces.Box(0, 255, (3, 80, 80), np.uint8)
    assert env.action_space == gym.spaces.Discrete(4)
    assert obs.shape == (3, 80, 80) and obs.dtype == np.uint8
    m_path, m_enve, m_visi = obs
    # The candidate sits on the path: M_path is 0 at the centre, 255 far above it.
    assert m_path[40, 40] == 0 and m_path[79, 40] == 255
    # M_enve: the box footprint (0.4 m: 17 cell centres a side, edges included), centred.
    assert m_enve[40, 40] == 255 and m_enve[0, 0] == 0 and (m_enve == 255).sum() == 17 * 17
    assert (m_enve[32:49, 32:49] == 255).all()
    # M_visi: unseen columns < 60 of the map are 40 - 20 = 20 columns of the window.
    assert (m_visi[:, :20] == 0).all() and (m_visi[:, 20:] == 255).all()


def test_ordinary_step_costs_step_plus_social_cost(bank) -> None:
    env = StockRegionEnv(bank, social=True)
    env.reset(seed=0, options={"index": 0})
    _, reward, terminated, truncated, info = env.step(UP)
    assert reward == pytest.approx(-1.0 - 0.5, abs=1e-3)
    assert not terminated and not truncated and not info["refused"]
    env = StockRegionEnv(bank, social=False)
    env.reset(seed=0, options={"index": 0})
    assert env.step(UP)[1] == -1.0


def test_refused_move_costs_five_and_stays(bank) -> None:
    env = StockRegionEnv(bank)
    obs, _ = env.reset(seed=0, options={"index": 0})
    # The envelope (cols 72..88) reaches the unseen columns < 60 after 7 left moves.
    for _ in range(6):
        obs, reward, *_ = env.step(LEFT)
        assert reward != -5.0
    before = env.offset
    obs2, reward, terminated, _, info = env.step(LEFT)
    assert reward == -5.0 and info["refused"] and not terminated
    assert env.offset == before
    np.testing.assert_array_equal(obs2, obs)
    assert not env.action_masks()[LEFT] and env.action_masks()[UP]


def test_success_gives_zero_and_terminates(bank) -> None:
    situation = corridor_situation()
    k = first_valid_up(situation, 2)
    env = StockRegionEnv(bank)
    env.reset(seed=0, options={"index": 0})
    for _ in range(k - 1):
        _, reward, terminated, _, _ = env.step(UP)
        assert not terminated and reward < 0
    _, reward, terminated, _, info = env.step(UP)
    assert terminated and reward == 0.0 and info["valid"]


def test_breadth_first_search_matches_the_straight_move(bank) -> None:
    situation = corridor_situation()
    local = LocalSituation.from_situation(situation, 2, 30, 80)
    k = first_valid_up(situation, 2)
    # Up and down are symmetric here, left/right do not help: k moves is optimal.
    assert local.steps_to_valid() == k
    assert LocalSituation.from_situation(situation, 2, k - 1, 80).steps_to_valid() is None
    assert LocalSituation.from_situation(situation, 4, 30, 80).steps_to_valid() == -(-k // 2)


def test_time_limit_truncates_at_n(bank) -> None:
    env = gym.make(ENV_ID, bank=bank)
    env.reset(seed=1)
    for t in range(30):
        _, _, terminated, truncated, _ = env.step(RIGHT)  # right never leaves the path band
        assert not terminated
        assert truncated == (t == 29)


def test_same_seed_same_rollout(scene_bank) -> None:
    def rollout(seed: int) -> tuple[list, list]:
        env = StockRegionEnv(scene_bank)
        _obs, info = env.reset(seed=seed)
        rewards, indices = [], [info["index"]]
        actions = np.random.default_rng(seed).integers(0, 4, size=60)
        for a in actions:
            _obs, r, term, _trunc, info = env.step(int(a))
            rewards.append(r)
            if term:
                _obs, info = env.reset()
                indices.append(info["index"])
        return rewards, indices

    assert rollout(5) == rollout(5)
    assert rollout(5) != rollout(6)


def test_local_constraints_match_the_situation(scene_bank) -> None:
    rng = np.random.default_rng(0)
    for k in range(len(scene_bank)):
        situation = scene_bank.situation(k)
        local = LocalSituation.from_situation(situation, 3, 20, 80)
        br, bc = situation.box_cell
        for a, b in rng.integers(-20, 21, size=(40, 2)):
            cell = (br + 3 * a, bc + 3 * b)
            assert local.is_valid(int(a), int(b)) == situation.is_valid(cell)
            envelope = situation.envelope_at(cell)
            clear = not (envelope & ~situation.visible).any()
            assert local.is_clear(int(a), int(b)) == clear


def test_situations_are_sound(scene_bank) -> None:
    for k in range(len(scene_bank)):
        s = scene_bank.situation(k)
        box = s.envelope_at(s.box_cell)
        assert not (box & ~s.visible).any()  # the box's own footprint counts as clear
        assert (box & s.path_dilated).any()  # it blocks the path
        distance = np.hypot(s.box_pose[0] - s.robot_xy_m[0], s.box_pose[1] - s.robot_xy_m[1])
        assert distance <= Params().sensing.detection_range_m + 0.5


def test_bank_is_reproducible_from_the_seed() -> None:
    params = Params()
    contexts = [scene_context(hand_scene(), params, anywhere=True)]
    a = build_bank(contexts, 3, np.random.default_rng(11), params)
    b = build_bank(contexts, 3, np.random.default_rng(11), params)
    c = build_bank(contexts, 3, np.random.default_rng(12), params)
    np.testing.assert_array_equal(a.box_pose, b.box_pose)
    assert all((x == y).all() for x, y in zip(a.visible_bits, b.visible_bits, strict=True))
    assert not np.array_equal(a.box_pose, c.box_pose)


def test_moves_are_up_left_right_down() -> None:
    assert MOVES.tolist() == [[1, 0], [0, -1], [0, 1], [-1, 0]]  # rows ~ +y

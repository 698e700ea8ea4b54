"""Stock-region proposers: search, sampling and RL behind one interface, and the factory."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from sb3_contrib import MaskablePPO

from namo_cli.errors import MissingArtifactError
from namo_cli.geometry.grid import GridSpec
from namo_cli.params import load_params
from namo_cli.stock import make_proposer
from namo_cli.stock.env import LocalSituation, StockRegionEnv
from namo_cli.stock.policy import MaskableTwoRatePolicy, actor_network, policy_kwargs
from namo_cli.stock.proposers import SamplingProposer, SearchProposer
from namo_cli.stock.rl import PolicyInfo, RLProposer, load_rl_proposer, policy_path, rollout
from namo_cli.stock.situation import StockSituation
from namo_cli.stock.situations import bank_from_situations
from namo_cli.stock.training import save_policy

UP, LEFT, RIGHT, DOWN = 0, 1, 2, 3


def corridor_situation(
    social: np.ndarray | None = None, visible_all: bool = False
) -> StockSituation:
    """4 x 4 m, unseen columns < 60, the dilated path on rows 70..90, a 0.4 m box at (80, 80)."""
    spec = GridSpec((160, 160), 0.025)
    visible = np.ones(spec.shape, dtype=bool)
    if not visible_all:
        visible[:, :60] = False
    path = np.zeros(spec.shape, dtype=bool)
    path[70:91, :] = True
    return StockSituation(
        spec=spec,
        visible=visible,
        path_dilated=path,
        box_pose=(*spec.cell_to_world(80, 80), 0.0),
        box_size_m=(0.4, 0.4),
        social_cost=np.zeros(spec.shape) if social is None else social,
        robot_xy_m=spec.cell_to_world(80, 20),
    )


def brute_force_nearest(situation: StockSituation, half: int) -> float:
    """Distance [m] to the closest valid centre in a window, one is_valid at a time."""
    br, bc = situation.box_cell
    best = np.inf
    for r in range(br - half, br + half):
        for c in range(bc - half, bc + half):
            if situation.is_valid((r, c)):
                best = min(best, np.hypot(r - br, c - bc) * situation.spec.resolution_m)
    return best


def test_search_finds_the_closest_valid_pose() -> None:
    situation = corridor_situation()
    proposal = SearchProposer(window_px=80).propose(situation)
    assert proposal is not None
    cell = situation.spec.world_to_cell(proposal.x_m, proposal.y_m)
    assert situation.is_valid(cell)
    assert proposal.move_m == pytest.approx(brute_force_nearest(situation, 30), abs=1e-9)


def test_search_with_social_cost_prefers_the_cheap_side() -> None:
    spec_shape = (160, 160)
    social = np.zeros(spec_shape)
    social[91:, :] = 0.9  # above the path is a corridor middle; below, against a wall
    situation = corridor_situation(social)
    without = SearchProposer(80, 0.0).propose(situation)
    with_scost = SearchProposer(80, 1.0).propose(situation)
    assert without is not None and with_scost is not None
    assert with_scost.social_cost == 0.0 and with_scost.y_m < situation.box_pose[1]
    assert with_scost.move_m >= without.move_m
    assert SearchProposer(80, 1.0).name == "search_scost"
    assert SearchProposer(80, 0.0).name == "search_noscost"


def test_nothing_valid_gives_none() -> None:
    situation = corridor_situation()
    blind = StockSituation(
        spec=situation.spec,
        visible=np.zeros(situation.spec.shape, dtype=bool)
        | situation.envelope_at(situation.box_cell),
        path_dilated=situation.path_dilated,
        box_pose=situation.box_pose,
        box_size_m=situation.box_size_m,
        social_cost=situation.social_cost,
        robot_xy_m=situation.robot_xy_m,
    )
    assert SearchProposer().propose(blind) is None
    assert SamplingProposer(n_samples=30).propose(blind) is None


def test_sampling_is_valid_and_seeded() -> None:
    situation = corridor_situation()
    a = [SamplingProposer(n_samples=40, seed=3).propose(situation) for _ in range(2)]
    assert a[0] == a[1]
    proposal = a[0]
    assert proposal is not None
    assert situation.is_valid(situation.spec.world_to_cell(proposal.x_m, proposal.y_m))
    # Fewer candidates than the search's exhaustive window: never closer than it.
    assert proposal.move_m >= SearchProposer(120).propose(situation).move_m - 1e-9


def biased_actor(bias: list[float]) -> torch.nn.Module:
    """An actor whose logits are a constant: it always prefers the same moves."""
    import gymnasium as gym

    space = gym.spaces.Box(0, 255, (3, 80, 80), np.uint8)
    actor = actor_network(space, "paper", 64)
    with torch.no_grad():
        for p in actor.parameters():
            p.zero_()
        actor.action_net.bias.copy_(torch.tensor(bias))
    return actor.eval()


def info(masked: bool, revisits: bool = False) -> PolicyInfo:
    return PolicyInfo("improved", True, "paper", 64, masked, 2, 30, 80, 0, revisits)


def test_rl_rollout_stops_at_the_first_valid_pose() -> None:
    situation = corridor_situation()
    local = LocalSituation.from_situation(situation, 2, 30, 80)
    offset, steps = rollout(biased_actor([1.0, 0.0, 0.0, 0.0]), local, masked=False)
    assert offset == (steps, 0) and steps == local.steps_to_valid()
    proposal = RLProposer(biased_actor([1.0, 0.0, 0.0, 0.0]), info(False)).propose(situation)
    assert proposal is not None and proposal.steps == steps
    assert situation.is_valid(situation.spec.world_to_cell(proposal.x_m, proposal.y_m))


def test_unmasked_policy_repeats_a_refused_move_masked_one_does_not() -> None:
    situation = corridor_situation()
    left_first = [0.5, 1.0, -1.0, -2.0]  # left, then up
    assert RLProposer(biased_actor(left_first), info(False)).propose(situation) is None
    proposal = RLProposer(biased_actor(left_first), info(True)).propose(situation)
    assert proposal is not None
    # 6 moves left to the unseen border, then straight up.
    local = LocalSituation.from_situation(situation, 2, 30, 80)
    assert proposal.steps == 6 + local.steps_to_valid()


def test_revisit_masking_breaks_cycles() -> None:
    # A 21 px wide seen strip: one move right or left, then refused. A policy preferring
    # right, then left, then down bounces between two poses when only refused moves are
    # masked; with revisits masked too it zigzags down to the valid poses below the path.
    situation = corridor_situation()
    visible = np.zeros(situation.spec.shape, dtype=bool)
    visible[:, 70:91] = True
    strip = StockSituation(
        spec=situation.spec,
        visible=visible,
        path_dilated=situation.path_dilated,
        box_pose=situation.box_pose,
        box_size_m=situation.box_size_m,
        social_cost=situation.social_cost,
        robot_xy_m=situation.robot_xy_m,
    )
    local = LocalSituation.from_situation(strip, 2, 60, 80)
    bounce = biased_actor([-2.0, 0.9, 1.0, 0.5])  # right > left > down > up
    assert rollout(bounce, local, masked=True, mask_revisits=False) == (None, 60)
    offset, steps = rollout(bounce, local, masked=True, mask_revisits=True)
    assert offset is not None and offset[0] < 0 and local.is_valid(*offset)
    assert steps > local.steps_to_valid()


class _Untouchable(torch.nn.Module):
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        raise AssertionError("the policy was called on an unreachable situation")


def test_rl_skips_the_rollout_when_no_valid_pose_is_reachable() -> None:
    situation = corridor_situation()
    # 12 moves up are needed (2 px); with N = 8 no valid pose is reachable.
    short = PolicyInfo("improved", True, "paper", 64, True, 2, 8, 80, 0, True)
    assert RLProposer(_Untouchable(), short).propose(situation) is None
    with pytest.raises(AssertionError, match="unreachable"):
        RLProposer(_Untouchable(), short, skip_unreachable=False).propose(situation)


def test_environment_masks_revisits_on_request() -> None:
    bank = bank_from_situations([corridor_situation(visible_all=True)])
    for revisits in (False, True):
        env = StockRegionEnv(bank, mask_revisits=revisits)
        env.reset(seed=0)
        env.step(RIGHT)
        assert env.action_masks()[LEFT] == (not revisits)
        assert env.action_masks()[RIGHT] and env.action_masks()[UP]


def write_tiny_policy(path: Path) -> MaskablePPO:
    env = StockRegionEnv(bank_from_situations([corridor_situation()]))
    model = MaskablePPO(
        MaskableTwoRatePolicy,
        env,
        n_steps=8,
        batch_size=8,
        policy_kwargs=policy_kwargs("improved", 32, True, 1e-3 / 3e-4),
        device="cpu",
        seed=0,
    )
    save_policy(model, path, PolicyInfo("improved", True, "improved", 32, True, 2, 30, 80, 0, True))
    return model


def test_policy_file_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "policy.zip"
    model = write_tiny_policy(path)
    proposer = load_rl_proposer(path)
    assert proposer.name == "rl_scost" and proposer.info.mask_revisits
    obs = torch.from_numpy(
        StockRegionEnv(bank_from_situations([corridor_situation()])).reset(seed=0)[0]
    )
    with torch.no_grad():
        expected = model.policy.get_distribution(obs.unsqueeze(0).float()).distribution.logits
        got = torch.log_softmax(proposer.actor(obs.unsqueeze(0)), dim=-1)
    assert torch.allclose(got, expected, atol=1e-5)


def test_missing_or_bad_policy_names_train_stock(tmp_path: Path) -> None:
    with pytest.raises(MissingArtifactError, match="train-stock"):
        load_rl_proposer(tmp_path / "nope.zip")
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip")
    with pytest.raises(MissingArtifactError, match="unreadable"):
        load_rl_proposer(bad)


def test_factory_picks_the_configured_proposer(tmp_path: Path) -> None:
    search = make_proposer(load_params(None, ["stock.proposer=search"]), tmp_path)
    assert isinstance(search, SearchProposer) and search.social_weight_m == 1.0
    plain = make_proposer(load_params(None, ["stock.social=false"]), tmp_path)
    assert plain.name == "search_noscost"
    sampling = make_proposer(load_params(None, ["stock.proposer=sampling"]), tmp_path)
    assert isinstance(sampling, SamplingProposer) and sampling.n_samples == 50
    rl_params = load_params(None, ["stock.proposer=rl"])
    with pytest.raises(MissingArtifactError, match="namo train-stock"):
        make_proposer(rl_params, tmp_path)
    write_tiny_policy(policy_path(tmp_path, "improved", True))
    rl = make_proposer(rl_params, tmp_path)
    assert isinstance(rl, RLProposer) and rl.name == "rl_scost"
    situation = corridor_situation()
    proposal = rl.propose(situation)
    if proposal is not None:
        assert situation.is_valid(situation.spec.world_to_cell(proposal.x_m, proposal.y_m))

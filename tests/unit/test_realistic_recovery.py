"""Realistic-tier episodes on a small corridor: retried loads, recovered slips, failure
with its reason inside the budget, reproducibility, and the noise's effect on a whole run."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from namo_cli.belief import Belief, KnownBox, distance_to_box_m
from namo_cli.episode import EpisodeRecord, run_episode
from namo_cli.params import Params, RealisticParams
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.sim.noise import silenced
from namo_cli.stock.proposers import SearchProposer
from namo_cli.strategies import BypassStrategy, RemovalStrategy

QUIET = silenced(RealisticParams())

PROPOSER = SearchProposer(120, 1.0)
SEED = 1


def corridor() -> Scene:
    """A 1.2 m corridor fully blocked by a box; an alcove above it holds the stock space.

    No detour exists: bypassing fails, and a removal that cannot be done ends the episode.
    """
    return Scene(
        name="corridor",
        kind="custom",
        width_m=6.0,
        height_m=3.2,
        static=(Rect(0, 0, 6, 0.9), Rect(0, 2.1, 2.9, 3.2), Rect(4.1, 2.1, 6.0, 3.2)),
        boxes=(MovableBox("box1", 3.5, 1.5, 0.4, 0.4),),
        start_region=Rect(0.4, 1.3, 0.9, 1.7),
        goal_region=Rect(5.1, 1.3, 5.6, 1.7),
    )


def episode(noise: RealisticParams, strategy=None, budget_s: float = 300.0) -> EpisodeRecord:
    params = dataclasses.replace(
        Params(),
        realistic=noise,
        sim=dataclasses.replace(Params().sim, episode_budget_s=budget_s),
    )
    return run_episode(
        corridor(), strategy or RemovalStrategy(), SEED, params, PROPOSER, tier="realistic"
    )


def test_quiet_removal_reaches_the_goal_with_the_box_in_the_alcove() -> None:
    rec = episode(QUIET)
    assert rec.success, rec.failure_reason
    assert rec.tier == "realistic"
    (removal,) = rec.removals
    assert removal["success"] and [a["result"] for a in removal["attempts"]] == ["ok"]
    final = KnownBox("box1", tuple(rec.boxes_final["box1"]), (0.4, 0.4))
    # Put down clear of the path that the robot's disc sweeps past it.
    assert distance_to_box_m(np.asarray(rec.trajectory_xy_m[-40:]), final).min() > 0.2
    assert math.dist(final.pose[:2], (3.5, 1.5)) > 0.2
    assert rec.extra["localisation_error_max_m"] == 0.0
    assert rec.extra["goal_error_m"] <= Params().sim.goal_tolerance_m + 0.01


def test_one_failed_load_is_retried() -> None:
    rec = episode(dataclasses.replace(QUIET, forced_load_failures=1))
    assert rec.success, rec.failure_reason
    (removal,) = rec.removals
    assert [a["result"] for a in removal["attempts"]] == ["failed", "ok"]
    assert [a["action"] for a in removal["actions"]][:4] == ["nav", "load", "back_off", "nav"]
    assert rec.extra["load_attempts"] == 2 and rec.extra["load_failures"] == 1
    quiet = episode(QUIET)
    assert rec.execution_s > quiet.execution_s + 1.0  # the retry costs time


def test_a_forced_slip_is_re_detected_and_decided_again() -> None:
    rec = episode(dataclasses.replace(QUIET, forced_slips=1))
    assert rec.success, rec.failure_reason
    first, second = rec.removals
    assert first["reason"] == "slip" and first["slipped"] and not first["success"]
    assert second["success"]
    # Both removals were decided by the strategy, on box1, the second after the slip.
    assert [(d["box"], d["action"]) for d in rec.decisions] == [("box1", "remove")] * 2
    assert "re-detected" in rec.decisions[0]["outcome"]
    assert rec.decisions[1]["t_s"] > rec.decisions[0]["t_s"]
    assert rec.extra["slips"] == 1


def test_slip_probability_one_still_ends_with_the_box_handled() -> None:
    rec = episode(dataclasses.replace(QUIET, slip_prob=1.0))
    # Every pull slips; each time the box is re-detected where it fell and the strategy
    # asked again, until it no longer blocks the corridor.
    assert rec.success, rec.failure_reason
    assert rec.extra["slips"] == len(rec.removals) >= 1
    assert all(r["slipped"] for r in rec.removals)
    assert len(rec.decisions) == len(rec.removals)
    x, y, _ = rec.boxes_final["box1"]
    assert math.hypot(x - 3.5, y - 1.5) > 0.2  # it did move


@pytest.mark.parametrize(
    "failing", [{"load_failure_prob": 1.0}, {"forced_load_failures": 99}], ids=str
)
def test_a_permanent_load_failure_ends_the_episode_with_its_reason_in_budget(
    failing: dict[str, float],
) -> None:
    budget = 120.0
    rec = episode(dataclasses.replace(QUIET, **failing), budget_s=budget)
    assert not rec.success and math.isnan(rec.total_s)
    assert rec.failure_reason == "removal_unplanned_no_detour"
    assert rec.failure_detail == "load_failed"
    (removal,) = rec.removals
    assert [a["result"] for a in removal["attempts"]] == ["failed"] * QUIET.max_load_attempts
    assert rec.execution_s < budget


def test_the_budget_ends_an_episode_that_cannot_finish() -> None:
    rec = episode(QUIET, budget_s=8.0)
    assert not rec.success and rec.failure_reason == "budget"
    assert rec.execution_s <= 8.0 + 4.0  # braking and an arm motion may run over


def test_bypass_fails_where_no_detour_exists() -> None:
    rec = episode(QUIET, BypassStrategy())
    assert not rec.success and rec.failure_reason == "no_detour"


def test_same_seed_same_noisy_episode_and_noise_changes_it() -> None:
    noisy = RealisticParams()  # every source on, at its default
    a, b = episode(noisy), episode(noisy)
    assert a.trajectory_xy_m == b.trajectory_xy_m and a.execution_s == b.execution_s
    assert a.extra["localisation_error_max_m"] > 0.005
    assert a.trajectory_xy_m != episode(QUIET).trajectory_xy_m


def test_one_removal_from_scratch_for_the_cost_dataset() -> None:
    from namo_cli.platforms.tiers import realistic_params, tier_spec
    from namo_cli.removal.diffdrive_plan import plan_realistic_removal
    from namo_cli.scenes.raster import rasterize_scene
    from namo_cli.timing import PlanningClock

    scene = corridor()
    grid = rasterize_scene(scene, 0.025)
    belief = Belief(grid.spec, grid.static, 0.25)
    belief.boxes["box1"] = KnownBox("box1", (3.5, 1.5, 0.0), (0.4, 0.4))
    params = realistic_params(dataclasses.replace(Params(), realistic=QUIET))
    clock = PlanningClock()
    plan, outcome = tier_spec("realistic").removal_in_fresh_world(
        scene, belief, "box1", (2.0, 1.5, 0.0), (3.5, 2.55), params, clock, seed=0, budget_s=60
    )
    assert outcome is not None and outcome.success, outcome
    assert math.dist(outcome.box_final[:2], (3.5, 2.55)) < 0.1
    assert clock.components["motion_plan"] > 0 and outcome.execution_s > 5
    assert belief.boxes["box1"].pose == (3.5, 1.5, 0.0)  # the caller's belief is untouched
    # Without noise, the estimate is the truth: planning on the caller's belief agrees.
    again = plan_realistic_removal(
        belief, belief.boxes["box1"], (2.0, 1.5), (3.5, 2.55), params, PlanningClock()
    )
    assert not isinstance(again, str) and np.allclose(again.grasp, plan.grasp)  # type: ignore[union-attr]

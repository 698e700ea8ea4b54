"""Speed of what runs at every decision: the removal-time estimators and the stock env.

Run with ``pytest tests/benchmarks/test_bench_decision_speed.py --benchmark-enable``. In
normal runs pyproject's ``--benchmark-disable`` makes each a single call (a smoke test).
Measured on the shared 2-core machine: the CNN estimator ~0.2-0.3 ms per call, the
feature estimators ~2 ms (features from a one-row frame), the stock env > 2000 steps/s.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from namo_cli.cost.estimator import load_cost_estimator
from namo_cli.cost.families import FamilyConfig, make_model
from namo_cli.cost.feature_estimator import FeatureRemovalTime
from namo_cli.cost.features import FEATURE_NAMES
from namo_cli.cost.training import checkpoint, save_checkpoint, train_cost_net
from namo_cli.geometry.grid import GridSpec
from namo_cli.params import Params
from tests.unit.test_stock_env import hand_scene

pytestmark = pytest.mark.benchmark(group="decision")

SPEC = GridSpec((240, 320), 0.025)
STATIC = np.zeros(SPEC.shape, dtype=bool)
STATIC[100:110, :] = True
ARGS = (STATIC, SPEC, (3.0, 1.5), (4.0, 1.6, 0.0), (0.4, 0.3), (4.3, 0.9))
PLAN = SimpleNamespace(
    nav_xy=np.array([[3.0, 1.5], [3.6, 1.6]]),
    pull=SimpleNamespace(length_m=0.8, box_poses=np.array([[4.0, 1.5, 0.0], [4.0, 2.3, 0.0]])),
)


def test_cnn_estimator_call(benchmark, tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    masks = rng.random((12, 3, 40, 40)) < 0.2
    cfg = dataclasses.replace(Params().train_cost, epochs=1, batch_size=4)
    path = tmp_path / "cost_net.pt"
    trained = train_cost_net(masks, rng.uniform(5, 10, 12), cfg, 0)
    save_checkpoint(path, checkpoint(trained, 0.225, "simple", 12))
    est = load_cost_estimator(path, tta=False)
    assert np.isfinite(benchmark(est.predict_s, *ARGS))


@pytest.mark.parametrize("family", ["linear", "gbt"])
def test_feature_estimator_call(benchmark, family: str) -> None:
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 3, (80, len(FEATURE_NAMES)))
    est = FeatureRemovalTime(family, make_model(family, FamilyConfig()).fit(x, None, x[:, 0]))
    assert np.isfinite(benchmark(est.predict_s, *ARGS, plan=PLAN))


def test_stock_env_steps(benchmark) -> None:
    from namo_cli.stock.env import StockRegionEnv
    from namo_cli.stock.situations import build_bank, scene_context

    params = Params()
    contexts = [scene_context(hand_scene(), params)]
    env = StockRegionEnv(build_bank(contexts, 4, np.random.default_rng(3), params), step_px=2)
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 4, size=300)

    def run() -> None:
        for t, a in enumerate(actions):
            _, _, term, _, _ = env.step(int(a))
            if term or t % 30 == 29:
                env.reset()

    benchmark(run)


@pytest.mark.parametrize("planner", ["lapkt-brfs", "bfs"])
def test_task_plan_one_box(benchmark, planner: str) -> None:
    """A removal's symbolic plan: write the PDDL, read it, ground, search (~3 ms with
    LAPKT, ~2 ms with the search here; tarski's parser alone took ~20 ms)."""
    from namo_cli.planning.task import _lapkt_available, plan_removal

    if planner == "lapkt-brfs" and not _lapkt_available():
        pytest.skip("LAPKT is not installed")
    plan = benchmark(plan_removal, ["box_0"], resume=True, planner=planner)
    assert plan.names == ("nav", "load", "nav", "unload", "nav")

"""`namo benchmark`: same draws for every strategy, resume, the oracle, the Ray executor."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from namo_cli.errors import NamoInputError
from namo_cli.params import Params
from stages import benchmark

PARAMS = Params()


def test_resume_reuses_finished_episodes_and_tables_are_written(tmp_path: Path) -> None:
    first = benchmark.run(PARAMS, tmp_path, strategies="bypass,removal", envs="e", n=2, workers=1)
    assert first["ran"] == 4 and first["reused"] == 0
    parts = sorted((tmp_path / "benchmark" / "parts").glob("*.json"))
    assert len(parts) == 4
    # An interrupted run: one episode's part is lost, another torn mid-write.
    parts[0].unlink()
    parts[1].write_text('{"params_hash": "')
    second = benchmark.run(PARAMS, tmp_path, strategies="bypass,removal", envs="e", n=3, workers=1)
    assert second["reused"] == 2 and second["ran"] == 4
    episodes = pd.read_parquet(tmp_path / "benchmark" / "episodes.parquet")
    assert len(episodes) == 6
    assert not episodes.duplicated(["tier", "scene", "strategy", "seed"]).any()
    # Every strategy ran on the same start/goal draws.
    draws = episodes.groupby("seed")[["start_x_m", "start_y_m", "goal_x_m", "goal_y_m"]].nunique()
    assert (draws == 1).all().all()
    table = (tmp_path / "benchmark" / "table2.md").read_text()
    assert "| e | Priority bypass | 3 |" in table and "15.3 ± 2.3" in table  # the paper's value


def test_parts_from_other_parameters_are_not_reused(tmp_path: Path) -> None:
    benchmark.run(PARAMS, tmp_path, strategies="bypass", envs="e", n=1, workers=1)
    from namo_cli.params import load_params

    slower = load_params(None, ["robot.speed_mps=0.4"])
    again = benchmark.run(slower, tmp_path, strategies="bypass", envs="e", n=1, workers=1)
    assert again["ran"] == 1 and again["reused"] == 0


def test_oracle_keeps_the_faster_option(tmp_path: Path) -> None:
    benchmark.run(PARAMS, tmp_path, strategies="bypass,removal,oracle", envs="b,e", n=1, workers=2)
    ep = pd.read_parquet(tmp_path / "benchmark" / "episodes.parquet").set_index(
        ["scene", "strategy"]
    )
    for scene, expected in (("b", "remove"), ("e", "bypass")):
        oracle = ep.loc[(scene, "oracle")]
        assert oracle["success"]
        assert oracle["actions"] == f"box1:{expected}"
        assert (
            oracle["total_s"]
            <= min(ep.loc[(scene, "bypass"), "total_s"], ep.loc[(scene, "removal"), "total_s"])
            + 0.5
        )
        (decision,) = json.loads(oracle["decisions_json"])
        totals = decision["oracle_totals_s"]
        assert set(totals) == {"bypass", "remove"}


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"strategies": "bypass,teleport"}, "unknown strategy 'teleport'"),
        ({"envs": "a,zz"}, "unknown scene 'zz'"),
        ({"tier": "gazebo"}, "unknown tier 'gazebo'"),
        ({"executor": "slurm"}, "unknown executor 'slurm'"),
    ],
)
def test_bad_input_writes_nothing(tmp_path: Path, kwargs: dict, needle: str) -> None:
    with pytest.raises(NamoInputError, match=needle):
        benchmark.run(PARAMS, tmp_path, n=1, **kwargs)
    assert not (tmp_path / "benchmark").exists()


def test_ray_executor_gives_the_same_rows(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    local = benchmark.run(PARAMS, tmp_path / "local", strategies="bypass", envs="e", n=2, workers=1)
    ray_run = benchmark.run(
        PARAMS, tmp_path / "ray", strategies="bypass", envs="e", n=2, executor="ray"
    )
    assert local["ran"] == ray_run["ran"] == 2
    cols = ["scene", "strategy", "seed", "success", "execution_s", "actions", "trajectory_json"]
    a = pd.read_parquet(tmp_path / "local" / "benchmark" / "episodes.parquet")[cols]
    b = pd.read_parquet(tmp_path / "ray" / "benchmark" / "episodes.parquet")[cols]
    pd.testing.assert_frame_equal(
        a.sort_values("seed").reset_index(drop=True), b.sort_values("seed").reset_index(drop=True)
    )
    resumed = benchmark.run(
        PARAMS, tmp_path / "ray", strategies="bypass", envs="e", n=2, executor="ray"
    )
    assert resumed["reused"] == 2 and resumed["ran"] == 0


def test_a_scene_written_by_scene_new_runs_through_run_and_benchmark(tmp_path: Path) -> None:
    from namo_cli.failures import Failure
    from stages import benchmark as bench_stage
    from stages import run_episode, scene_new

    scene_file = tmp_path / "mine.yaml"
    scene_new.run(Params(), tmp_path / "art", seed=3, out_path=scene_file)
    rec = run_episode.run(Params(), tmp_path / "art", scene=str(scene_file), strategy="bypass")
    assert rec["scene"] == "mine"
    summary = bench_stage.run(
        Params(),
        tmp_path / "art",
        strategies="bypass,removal",
        envs=str(scene_file),
        n=2,
        workers=1,
    )
    assert summary["episodes"] == 4
    episodes = pd.read_parquet(tmp_path / "art" / "benchmark" / "episodes.parquet")
    assert set(episodes["scene"]) == {"mine"}
    # Every failure reason comes from the closed vocabulary.
    reasons = set(episodes.loc[~episodes["success"], "failure_reason"])
    assert reasons <= {f.value for f in Failure}

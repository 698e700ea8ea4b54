"""`namo run`: one short episode per classical strategy, its record and its picture."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from namo_cli.belief import KnownBox, distance_to_box_m
from namo_cli.cli import app
from stages import run_episode as stage

runner = CliRunner()


@pytest.fixture(scope="module")
def removal_record(tmp_path_factory: pytest.TempPathFactory, request) -> dict:
    from namo_cli.params import Params

    root = tmp_path_factory.mktemp("art")
    return stage.run(Params(), root, scene="e", strategy="removal", seed=1)


def test_removal_moves_the_box_to_a_stock_pose_off_the_initial_path(removal_record) -> None:
    rec = removal_record
    assert rec["success"], rec["failure_reason"]
    assert [d["action"] for d in rec["decisions"]] == ["remove"]
    (removal,) = rec["removals"]
    assert [a["action"] for a in removal["actions"]] == ["nav", "load", "nav", "unload"]
    load = removal["actions"][1]["duration_s"]
    assert load == pytest.approx(1.0, abs=0.02)  # the arm motion, simulated
    final = rec["boxes_final"]["box1"]
    assert np.hypot(final[0] - removal["stock_xy_m"][0], final[1] - removal["stock_xy_m"][1]) < 0.08
    moved = KnownBox("box1", tuple(final), (0.4, 0.4))
    initial_path = np.asarray(rec["initial_path_xy_m"])
    # The box now rests clear of the robot's initial path (dilated by the robot radius).
    assert distance_to_box_m(initial_path, moved).min() > 0.25
    start = rec["boxes_initial"]["box1"]
    assert np.hypot(final[0] - start[0], final[1] - start[1]) > 0.2
    from PIL import Image

    with Image.open(rec["picture"]) as picture:  # a real picture of the episode
        assert picture.format == "PNG" and picture.width == 640
        assert len(picture.convert("RGB").getcolors(maxcolors=4096) or []) >= 5


def test_timings_add_up(removal_record) -> None:
    rec = removal_record
    assert rec["total_s"] == pytest.approx(rec["execution_s"] + rec["planning_s"])
    assert rec["planning_s"] == pytest.approx(sum(rec["planning_breakdown_s"].values()))
    for part in ("global_path", "stock_proposal", "task_plan", "motion_plan"):
        assert rec["planning_breakdown_s"][part] > 0, part
    assert rec["planning_breakdown_s"]["detour"] == 0  # priority removal never detoured


def test_cli_run_bypass_json_and_same_seed_same_episode(tmp_path: Path) -> None:
    args = ["--artifacts", str(tmp_path), "run", "--scene", "e", "--strategy", "bypass"]
    first = runner.invoke(app, [*args, "--seed", "2", "--json"])
    assert first.exit_code == 0, first.output
    rec = json.loads(first.stdout.strip().splitlines()[-1])
    assert rec["success"] and [d["action"] for d in rec["decisions"]] == ["bypass"]
    assert rec["boxes_final"]["box1"] == pytest.approx(rec["boxes_initial"]["box1"], abs=0.01)
    again = json.loads(runner.invoke(app, [*args, "--seed", "2", "--json"]).stdout.splitlines()[-1])
    assert again["trajectory_xy_m"] == rec["trajectory_xy_m"]
    assert again["execution_s"] == rec["execution_s"]
    assert (tmp_path / "runs" / "e_bypass_seed2.png").is_file()
    assert (tmp_path / "runs" / "e_bypass_seed2.json").is_file()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--scene", "zz"], "unknown scene 'zz'"),
        (["--scene", "e", "--strategy", "teleport"], "unknown strategy 'teleport'"),
    ],
)
def test_cli_run_bad_input_exits_2(tmp_path: Path, args: list[str], needle: str) -> None:
    result = runner.invoke(app, ["--artifacts", str(tmp_path), "run", *args])
    assert result.exit_code == 2
    assert needle in result.output
    assert not (tmp_path / "runs").exists()


def test_run_animate_writes_the_episode_as_frames(tmp_path: Path) -> None:
    import imageio.v3 as iio

    from namo_cli.animation import AnimationConfig, frame_count
    from namo_cli.params import Params

    rec = stage.run(Params(), tmp_path, scene="e", strategy="bypass", seed=0, animate=True)
    gif = tmp_path / "runs" / "e_bypass_seed0.gif"
    assert str(gif) in rec["animation"]
    frames = iio.imread(gif, index=None)
    assert len(frames) == frame_count(rec, 10, AnimationConfig()) > 10
    assert frames.shape[2] <= 640 and frames.shape[3] == 3
    # The robot moves: the first and last frames differ on the map.
    assert (frames[0] != frames[-1]).any(axis=2).sum() > 200
    # The record carries what the animation is drawn from.
    assert len(rec["trajectory_t_s"]) == len(rec["trajectory_xy_m"])
    assert set(rec["box_trajectories"]) == {"box1"} and rec["paths"]

"""The CLI contract: every stage listed with help; mistakes are one line and exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from namo_cli.cli import app
from namo_cli.errors import NamoInputError
from namo_cli.params import Params

STAGES = [
    "generate-maps",
    "train-stock",
    "eval-stock",
    "collect-costs",
    "train-cost",
    "benchmark",
    "report",
    "repro",
    "run",
    "calibrate-drive",
]
runner = CliRunner()


def test_help_lists_every_stage() -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for stage in STAGES:
        assert stage in result.output
    for option in ("--params", "--set", "--artifacts", "--seed"):
        assert option in result.output


@pytest.mark.parametrize("stage", STAGES)
def test_each_stage_has_help(stage: str) -> None:
    result = runner.invoke(app, [stage, "--help"])
    assert result.exit_code == 0
    assert "Usage" in result.output


def test_unknown_set_key_exits_2_and_writes_nothing(tmp_path: Path) -> None:
    root = tmp_path / "art"
    result = runner.invoke(
        app, ["--artifacts", str(root), "--set", "robot.nope=1", "generate-maps"]
    )
    assert result.exit_code == 2
    assert "unknown parameter 'robot.nope'" in result.output
    assert not root.exists()


def test_malformed_params_file_exits_2(tmp_path: Path) -> None:
    bad = tmp_path / "p.yaml"
    bad.write_text("robot: {radius_m: 0.3\n")
    result = runner.invoke(app, ["--params", str(bad), "params"])
    assert result.exit_code == 2
    assert "malformed YAML" in result.output


def test_explicit_missing_params_file_exits_2(tmp_path: Path) -> None:
    result = runner.invoke(app, ["--params", str(tmp_path / "none.yaml"), "params"])
    assert result.exit_code == 2


def test_unknown_scene_exits_2(tmp_path: Path) -> None:
    root = tmp_path / "art"
    result = runner.invoke(app, ["--artifacts", str(root), "generate-maps", "--scene", "zz"])
    assert result.exit_code == 2
    assert "unknown scene 'zz'" in result.output
    assert not (root / "maps" / "maps.parquet").exists()


def test_params_command_lists_keys_with_overrides() -> None:
    result = runner.invoke(app, ["--set", "robot.speed_mps=0.4", "params"])
    assert result.exit_code == 0
    assert "robot.speed_mps = 0.4" in result.output


def test_console_script_error_is_one_line_on_stderr(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "namo_cli.cli", "--set", "bogus=1", "params"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines == ["namo: error: --set: unknown parameter 'bogus'"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("run", "--scene", "e", "--tier", "gazebo"), "unknown tier 'gazebo'"),
        (("run", "--scene", "e", "--strategy", "fly"), "unknown strategy 'fly'"),
        (("benchmark", "--envs", "a,q"), "unknown scene 'q'"),
        (("collect-costs", "--n", "1", "--executor", "slurm"), "unknown executor 'slurm'"),
    ],
)
def test_errors_past_the_engine_import_are_one_line(
    tmp_path: Path, args: tuple[str, ...], needle: str
) -> None:
    """Commands that import pybullet (whose C code prints a banner) still fail in one line:
    the engine's output is kept out of the terminal unless --verbose."""
    proc = subprocess.run(
        [sys.executable, "-m", "namo_cli.cli", "--artifacts", str(tmp_path / "a"), *args],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("namo: error:") and needle in lines[0], lines
    assert "pybullet" not in proc.stdout


def test_train_decision_rejects_a_bad_budget_in_one_line(tmp_path: Path) -> None:
    from stages import train_decision

    with pytest.raises(NamoInputError, match="at least 1"):
        train_decision.run(Params(), tmp_path, steps=0)
    assert not (tmp_path / "decision").exists()


def test_calibrate_drive_refuses_an_unknown_family_or_the_benchmark_seed(tmp_path: Path) -> None:
    root = str(tmp_path / "a")
    for bad in ("calibrate_drive.families=[hallways]", "calibrate_drive.scene_seed=0"):
        result = runner.invoke(app, ["--artifacts", root, "--set", bad, "calibrate-drive"])
        assert result.exit_code == 2, result.output
        assert "Traceback" not in result.output
    assert not (tmp_path / "a" / "calibration").exists()


RUN_OURS = ("--set", "cost.model=gbt", "run", "--scene", "e", "--strategy", "ours")


def test_a_bad_tree_model_fails_in_one_line(tmp_path: Path) -> None:
    """LightGBM's C parser prints its own [Fatal] line; the terminal sees only namo's."""
    model = tmp_path / "a" / "costs" / "removal_model_gbt.json"
    model.parent.mkdir(parents=True)
    state = {"lightgbm_model": "not trees"}
    window = {"mask_px": 40, "mask_resolution_m": 0.225}
    features = {"openness_radius_m": 1.0, "max_clearance_m": 3.0}
    model.write_text(
        json.dumps(
            {"format": "namo-removal-time-model-1", "family": "gbt", "state": state}
            | window
            | features
        )
    )
    proc = subprocess.run(
        [sys.executable, "-m", "namo_cli.cli", "--artifacts", str(tmp_path / "a"), *RUN_OURS],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "removal_model_gbt.json is unreadable" in lines[0], lines

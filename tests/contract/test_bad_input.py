"""Bad input through the CLI: one clear line, exit code 2, nothing written."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
import yaml
from typer.testing import CliRunner

from namo_cli.cli import app
from namo_cli.cost.net import CostNet

runner = CliRunner()


def invoke(root: Path, *args: str):
    return runner.invoke(app, ["--artifacts", str(root), *args])


def files_under(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.is_file()} if root.exists() else set()


def one_error_line(output: str, needle: str) -> None:
    lines = [line for line in output.strip().splitlines() if line.startswith("namo: error:")]
    assert len(lines) == 1 and needle in lines[0], output


def test_scene_with_start_inside_an_obstacle(tmp_path: Path) -> None:
    scene = {
        "name": "bad",
        "size_m": [4, 4],
        "static": [[0.0, 0.0, 2.0, 2.0]],
        "start_region": [0.5, 0.5, 1.0, 1.0],
        "goal_region": [3.0, 3.0, 3.5, 3.5],
    }
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(scene))
    result = invoke(tmp_path / "art", "generate-maps", "--scene", str(path))
    assert result.exit_code == 2
    one_error_line(result.output, "start_region lies in a static obstacle")
    assert not (tmp_path / "art").exists()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("benchmark", "--tier", "gazebo"), "unknown tier 'gazebo'"),
        (("benchmark", "--strategies", "bypass,fly"), "unknown strategy 'fly'"),
        (("benchmark", "--envs", "a,q"), "unknown scene 'q'"),
        (("collect-costs", "--tier", "gazebo"), "collect_costs.tier"),
        (("run", "--scene", "nowhere"), "unknown scene 'nowhere'"),
        (("run", "--scene", "e", "--tier", "gazebo"), "unknown tier 'gazebo'"),
        (("--set", "benchmark.n=-3", "benchmark"), "'benchmark.n' must be >= 1"),
        (("--profile", "huge", "status"), "unknown profile 'huge'"),
    ],
)
def test_unknown_names_and_values(tmp_path: Path, args: tuple[str, ...], needle: str) -> None:
    result = invoke(tmp_path, *args)
    assert result.exit_code == 2, result.output
    one_error_line(result.output, needle)
    assert files_under(tmp_path) == set()


def test_missing_cost_network_names_the_stage(tmp_path: Path) -> None:
    result = invoke(tmp_path, "run", "--scene", "e", "--strategy", "ours")
    assert result.exit_code == 2
    one_error_line(result.output, "run `namo train-cost`")
    assert files_under(tmp_path) == set()


def test_corrupt_dataset_names_the_file_and_the_stage(tmp_path: Path) -> None:
    bad = tmp_path / "costs" / "dataset.parquet"
    bad.parent.mkdir(parents=True)
    bad.write_bytes(b"PAR1\x00\x00truncated")
    before = files_under(tmp_path)
    result = invoke(tmp_path, "train-cost")
    assert result.exit_code == 2
    one_error_line(result.output, "dataset.parquet")
    assert "namo collect-costs" in result.output
    assert files_under(tmp_path) == before


@pytest.mark.parametrize("kind", ["truncated", "other_shape", "pickle"])
def test_bad_checkpoint_names_the_file_and_the_stage(tmp_path: Path, kind: str) -> None:
    ckpt = tmp_path / "costs" / "cost_net.pt"
    ckpt.parent.mkdir(parents=True)
    if kind == "truncated":
        ckpt.write_bytes(b"PK\x03\x04 not a zip")
    elif kind == "other_shape":
        net = CostNet(mask_px=24, in_channels=3)
        torch.save(
            {
                "format": "namo-cost-net/1",
                "mask_px": 40,
                "in_channels": 3,
                "state_dict": net.state_dict(),
                "target_mean_s": 5.0,
                "target_std_s": 1.0,
                "mask_resolution_m": 0.225,
            },
            ckpt,
        )
    else:

        class Payload:  # unpickling this would run code: weights_only must refuse it
            def __reduce__(self):
                return (print, ("code ran",))

        torch.save({"evil": Payload()}, ckpt)
    before = files_under(tmp_path)
    result = invoke(
        tmp_path, "--set", "cost.model=cnn", "run", "--scene", "e", "--strategy", "ours"
    )
    assert result.exit_code == 2, result.output
    one_error_line(result.output, "cost_net.pt is unreadable")
    assert "run `namo train-cost`" in result.output
    assert "code ran" not in result.output
    assert files_under(tmp_path) == before


@pytest.mark.parametrize(
    "content",
    [
        "{not json",
        '{"format": "namo-removal-time-model-1", "family": "gbt", "state": {}}',
        '{"format": "namo-removal-time-model-1", "family": "gbt", "mask_px": 40,'
        ' "mask_resolution_m": 0.225, "openness_radius_m": 1.0, "max_clearance_m": 3.0,'
        ' "state": {"lightgbm_model": "not trees"}}',
    ],
)
def test_bad_feature_model_names_the_file_and_the_stage(tmp_path: Path, content: str) -> None:
    model = tmp_path / "costs" / "removal_model_gbt.json"
    model.parent.mkdir(parents=True)
    model.write_text(content)
    before = files_under(tmp_path)
    result = invoke(
        tmp_path, "--set", "cost.model=gbt", "run", "--scene", "e", "--strategy", "ours"
    )
    assert result.exit_code == 2, result.output
    one_error_line(result.output, "removal_model_gbt.json is unreadable")
    assert "run `namo train-cost`" in result.output
    assert files_under(tmp_path) == before

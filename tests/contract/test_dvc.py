"""dvc.yaml declares the same stages as `namo repro` (namo_cli/pipeline.py)."""

from __future__ import annotations

from pathlib import Path

import yaml

from namo_cli.params import Params
from namo_cli.pipeline import PIPELINE

DVC = yaml.safe_load((Path(__file__).resolve().parents[2] / "dvc.yaml").read_text())["stages"]


def test_same_commands_in_the_same_order() -> None:
    commands = list(dict.fromkeys(stage.command for stage in PIPELINE))
    assert list(DVC) == commands


def test_each_dvc_stage_runs_its_command_and_reads_its_params() -> None:
    for stage in PIPELINE:
        entry = DVC[stage.command]
        assert entry["cmd"].startswith(f"namo {stage.command}")
        if stage.options.get("tier") == "realistic" or stage.overrides:
            assert "--tier realistic" in entry["cmd"], stage.id
        assert set(stage.sections) <= set(entry.get("params", [])), stage.id


def test_params_are_real_sections_and_deps_are_upstream_outs() -> None:
    sections = set(Params().to_dict())
    outs: set[str] = set()
    for name, entry in DVC.items():
        assert set(entry.get("params", [])) <= sections, name
        for dep in entry.get("deps", []):
            assert dep in {"namo_cli", "stages"} or dep in outs, (name, dep)
        for out in entry["outs"]:
            outs.add(next(iter(out)) if isinstance(out, dict) else out)

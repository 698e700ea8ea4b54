"""``namo calibrate-drive``: drives on development layouts, the rollout beside each,
resumable, and refusing rows made with other parameters."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pandas as pd
import pytest

from namo_cli.errors import ParamsError
from namo_cli.params import CalibrateDriveParams, Params


def tiny(**realistic: float) -> Params:
    params = Params()
    cfg = CalibrateDriveParams(families=("borderline",), n=1, seeds=2, workers=1)
    return dataclasses.replace(
        params,
        calibrate_drive=cfg,
        realistic=dataclasses.replace(params.realistic, **realistic),
    )


@pytest.mark.slow
def test_drives_are_timed_against_their_rollout_and_the_stage_resumes(tmp_path: Path) -> None:
    from stages import calibrate_drive

    summary = calibrate_drive.run(tiny(), tmp_path)
    table = pd.read_parquet(tmp_path / "calibration" / "drives.parquet")
    assert len(table) == 2 and summary["new"] == 2
    assert set(table["scene"]) == {"borderline_s9_000"}  # never the benchmark's draw
    assert table["success"].all()
    # The noise makes the drive slower than the noise-free rollout, not twice as slow.
    assert (table["ratio"] > 0.9).all() and (table["ratio"] < 1.3).all()
    assert (tmp_path / "calibration" / "calibration.md").read_text().count("slowdown") >= 2
    # The slowdown only scales the estimate: the same drives, nothing to do.
    again = calibrate_drive.run(tiny(traverse_slowdown=0.5), tmp_path)
    assert again["new"] == 0
    assert again["slowdown"] == pytest.approx(summary["slowdown"])
    # Other noise: other drives; the table refuses to mix them.
    with pytest.raises(ParamsError, match="other parameters"):
        calibrate_drive.run(tiny(command_noise=0.2), tmp_path)


def test_the_quiet_drive_is_its_rollout(tmp_path: Path) -> None:
    """With every noise source off, each drive takes its rollout's time to the step."""
    from namo_cli.experiments.drive_calibration import DriveRunner
    from namo_cli.sim.noise import silenced

    params = tiny()
    params = dataclasses.replace(params, realistic=silenced(params.realistic))
    row = DriveRunner(params, None).run(("doorways_s9_001", "doorways", 0))
    assert row["success"]
    assert row["realised_s"] == pytest.approx(row["rollout_s"], abs=1.5 / 60)

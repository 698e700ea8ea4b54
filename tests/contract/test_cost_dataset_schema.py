"""The removal-time dataset's contract: columns, units, masks, determinism, resumption."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from namo_cli.artifacts import ArtifactPaths
from namo_cli.cost.dataset import COLUMNS, MASK_COLUMNS, WALL_CLOCK_COLUMNS, masks_of
from namo_cli.cost.masks import removal_masks
from namo_cli.errors import ParamsError, SceneError
from namo_cli.experiments.removal_samples import check_scenes, params_hash
from namo_cli.params import Params, load_params
from namo_cli.scenes.raster import rasterize_scene
from stages import collect_costs

UNIT = re.compile(r"_(m|s|rad|bits)$")
NO_UNIT = {
    "tier",
    "seed",
    "sample_index",
    "situation_index",
    "scene",
    "params_hash",
    "proposer",
    "stock_social_cost",
    "success",
    "failure_reason",
    "draws",
    "mask_px",
}


@pytest.fixture(scope="module")
def collected(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, pd.DataFrame]:
    root = tmp_path_factory.mktemp("art")
    summary = collect_costs.run(Params(), root, n=3, workers=1)
    return root, summary, pd.read_parquet(ArtifactPaths(root).cost_dataset())


def test_columns_types_and_units(collected) -> None:
    root, _, frame = collected
    assert tuple(frame.columns) == COLUMNS
    assert frame["sample_index"].tolist() == [0, 1, 2]
    assert (frame["tier"] == "simple").all() and (frame["seed"] == 0).all()
    for column in COLUMNS:
        assert column in NO_UNIT or UNIT.search(column), f"{column} has no unit suffix"
        assert column == column.lower() and " " not in column
    assert frame["success"].dtype == bool
    assert frame["sample_index"].dtype == np.int64
    for column in COLUMNS:
        if UNIT.search(column) and not column.endswith("_bits"):
            assert frame[column].dtype == np.float64, column
    training = {"train_1", "train_2", "train_3", "train_4"}
    assert all(s in training or s.startswith("cost_proc_") for s in frame["scene"])
    # No pickle: plain parquet types only (strings, numbers, booleans, binary).
    schema = pq.read_schema(ArtifactPaths(root).cost_dataset())
    assert b"pickle" not in (schema.metadata or {}).get(b"pandas", b"")
    for name in MASK_COLUMNS:
        assert str(schema.field(name).type) == "binary"


def test_times_add_up_and_failures_are_kept(collected) -> None:
    _, summary, frame = collected
    assert (frame["success"] == (frame["failure_reason"] == "")).all()
    np.testing.assert_allclose(frame["total_s"], frame["planning_s"] + frame["execution_s"])
    parts = frame[["stock_planning_s", "task_planning_s", "motion_planning_s"]].sum(axis=1)
    np.testing.assert_allclose(frame["planning_s"], parts)
    ok = frame[frame["success"]]
    assert len(ok) >= 1
    assert (ok["planning_s"] > 0).all() and (ok["stock_planning_s"] > 0).all()
    # nav + load + pull + unload is the whole execution; the arm motions are 1 s each
    actions = ok[["nav_s", "load_s", "pull_s", "unload_s"]].sum(axis=1)
    np.testing.assert_allclose(ok["execution_s"], actions, atol=1e-9)
    np.testing.assert_allclose(ok[["load_s", "unload_s"]], 1.0, atol=0.02)
    off = np.hypot(ok["box_final_x_m"] - ok["stock_x_m"], ok["box_final_y_m"] - ok["stock_y_m"])
    assert (off <= Params().collect_costs.stock_tolerance_m).all()
    assert summary["n_rows"] == 3 and summary["n_new"] == 3
    assert summary["n_success"] + summary["n_failed"] == 3
    assert sum(summary["failures"].values()) == summary["n_failed"]


def test_situations_are_what_the_module_promises(collected) -> None:
    _, _, frame = collected
    p = Params()
    d_rb = np.hypot(frame["robot_x_m"] - frame["box_x_m"], frame["robot_y_m"] - frame["box_y_m"])
    half_diag = np.hypot(frame["box_size_x_m"], frame["box_size_y_m"]) / 2
    assert (d_rb <= p.sensing.detection_range_m + half_diag + 1e-9).all()
    assert (d_rb >= half_diag + p.robot.radius_m).all()
    sizes = frame[["box_size_x_m", "box_size_y_m"]].to_numpy()
    assert ((sizes >= 0.3) & (sizes <= 0.5)).all()
    assert (frame["stock_move_m"] > 0).all()


def test_masks_decode_and_match_a_rebuild_from_the_row(collected) -> None:
    _, _, frame = collected
    masks = masks_of(frame)
    assert masks.shape == (3, 3, 40, 40)
    p = Params()
    scenes = {s.name: s for s in check_scenes(p)}  # procedural ones are rebuilt from the seed
    for i, row in frame.iterrows():
        grid = rasterize_scene(scenes[row["scene"]], p.grid.resolution_m)
        rebuilt = removal_masks(
            grid.static,
            grid.spec,
            (row["robot_x_m"], row["robot_y_m"]),
            (row["box_x_m"], row["box_y_m"], row["box_yaw_rad"]),
            (row["box_size_x_m"], row["box_size_y_m"]),
            (row["stock_x_m"], row["stock_y_m"]),
        )
        assert (rebuilt == masks[i]).all()
        assert masks[i, 1].any() and masks[i, 2].any() and masks[i, 0].any()


def test_same_seed_same_rows_and_a_rerun_continues(collected, tmp_path: Path) -> None:
    _, _, frame = collected
    collect_costs.run(Params(), tmp_path, n=2, workers=1)
    summary = collect_costs.run(Params(), tmp_path, n=3, workers=1)
    assert summary["n_new"] == 1 and summary["n_rows"] == 3
    again = pd.read_parquet(ArtifactPaths(tmp_path).cost_dataset())
    drop = list(WALL_CLOCK_COLUMNS)
    pd.testing.assert_frame_equal(again.drop(columns=drop), frame.drop(columns=drop))
    assert collect_costs.run(Params(), tmp_path, n=3, workers=1)["n_new"] == 0
    assert (tmp_path / "costs" / "meta.collect-costs.json").is_file()
    other = load_params(None, ["seed=1"])
    assert params_hash(other) != params_hash(Params())
    with pytest.raises(ParamsError, match="other parameters"):
        collect_costs.run(other, tmp_path, n=4, workers=1)


def test_evaluation_scenes_are_refused_before_anything_is_written(tmp_path: Path) -> None:
    bad = load_params(None, ["collect_costs.scenes=[train_1, b]"])
    with pytest.raises(SceneError, match="evaluation"):
        collect_costs.run(bad, tmp_path, n=1, workers=1)
    assert not (tmp_path / "costs").exists()

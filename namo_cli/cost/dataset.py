"""The removal-time dataset's schema: its columns, the table, the masks.

One row per removal sample (:mod:`namo_cli.experiments.removal_samples` runs them):
who (tier, seed, sample index, scene, parameter hash, proposer), where (start, goal,
robot, box and stock poses), what happened (planned lengths, success, failure reason),
the timings and the three masks of appendix C, bit-packed. Times are seconds:
``execution_s`` and its parts are simulated; ``planning_s`` and its parts, ``total_s``
(their sum) and ``wall_s`` are wall clock, the only columns two runs of one seed may
differ in (:data:`WALL_CLOCK_COLUMNS`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from namo_cli.params import Params

#: Columns of ``dataset.parquet``, in order (grouped: who, where, what happened, masks).
COLUMNS: tuple[str, ...] = (
    *("tier", "seed", "sample_index", "situation_index", "scene", "params_hash", "proposer"),
    *("start_x_m", "start_y_m", "goal_x_m", "goal_y_m"),
    *("robot_x_m", "robot_y_m", "robot_yaw_rad"),
    *("box_x_m", "box_y_m", "box_yaw_rad", "box_size_x_m", "box_size_y_m"),
    *("stock_x_m", "stock_y_m", "stock_move_m", "stock_social_cost"),
    *("nav_length_m", "pull_length_m", "pull_rotation_rad", "success", "failure_reason"),
    *("planning_s", "stock_planning_s", "task_planning_s", "motion_planning_s"),
    *("execution_s", "nav_s", "load_s", "pull_s", "unload_s", "total_s"),
    *("box_final_x_m", "box_final_y_m", "box_final_yaw_rad", "draws"),
    *("mask_px", "mask_resolution_m", "mask_origin_x_m", "mask_origin_y_m"),
    *("mask_static_bits", "mask_box_bits", "mask_stock_bits", "wall_s"),
)
#: Columns measured with the wall clock: the only ones two runs of one seed may differ in.
WALL_CLOCK_COLUMNS: tuple[str, ...] = (
    *("planning_s", "stock_planning_s", "task_planning_s", "motion_planning_s"),
    *("total_s", "wall_s"),
)
#: The three mask columns, in channel order (:data:`namo_cli.cost.masks.CHANNELS`).
MASK_COLUMNS: tuple[str, ...] = ("mask_static_bits", "mask_box_bits", "mask_stock_bits")


def empty_row(params: Params, index: int, phash: str, proposer: str) -> dict[str, Any]:
    """A row with every column: NaN numbers, empty masks, not a success."""
    row: dict[str, Any] = dict.fromkeys(COLUMNS, math.nan)
    row.update(
        tier=params.collect_costs.tier,
        seed=params.seed,
        sample_index=index,
        situation_index=index,
        scene="",
        params_hash=phash,
        proposer=proposer,
        robot_yaw_rad=0.0,
        success=False,
        failure_reason="",
        planning_s=0.0,
        stock_planning_s=0.0,
        task_planning_s=0.0,
        motion_planning_s=0.0,
        execution_s=0.0,
        nav_s=0.0,
        load_s=0.0,
        pull_s=0.0,
        unload_s=0.0,
        total_s=0.0,
        draws=0,
        mask_px=params.cost.mask_px,
        mask_resolution_m=params.cost.mask_resolution_m,
        **dict.fromkeys(MASK_COLUMNS, b""),
    )
    return row


def dataset_frame(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """The dataset table, one row per sample sorted by (tier, sample index), no duplicates."""
    frame = pd.DataFrame.from_records(rows, columns=list(COLUMNS))
    frame = frame.drop_duplicates(subset=["tier", "sample_index"], keep="first")
    frame = frame.sort_values(["tier", "sample_index"], kind="stable").reset_index(drop=True)
    ints = ["seed", "sample_index", "situation_index", "draws", "mask_px"]
    frame[ints] = frame[ints].astype("int64")
    frame["success"] = frame["success"].astype(bool)
    return frame


def masks_of(frame: pd.DataFrame) -> np.ndarray:
    """``(N, 3, px, px) bool`` masks of every row (all rows share ``mask_px``).

    Raises:
        ValueError: Rows with different mask sizes, or a row without masks.
    """
    sizes = set(frame["mask_px"].tolist())
    if len(sizes) != 1:
        raise ValueError(f"rows with different mask sizes: {sorted(sizes)}")
    px = int(sizes.pop())
    out = np.empty((len(frame), 3, px, px), dtype=bool)
    for k, column in enumerate(MASK_COLUMNS):
        for i, data in enumerate(frame[column].tolist()):
            if not data:
                raise ValueError(f"row {i} has no masks")
            bits = np.unpackbits(np.frombuffer(data, dtype=np.uint8), count=px * px)
            out[i, k] = bits.reshape(px, px).astype(bool)
    return out

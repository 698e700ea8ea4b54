"""Scalar features of a removal that the decision knows before acting (issue 12).

The CNN of appendix C sees the situation only through three coarse masks; these are the
numbers a removal's time plainly depends on, computed from a dataset row (columns of
:data:`REQUIRED_COLUMNS`, those of ``dataset.parquet``) and its three masks
(``(N, 3, px, px) bool``, channels static / box / stock, see :mod:`.masks`).

Two groups, by what the decision must have done to know them:

* **Geometry** (:data:`GEOMETRY_FEATURES`): robot, box and stock pose, box size and the
  static mask: known at the detection, once the stock pose is proposed;
* **Planned** (:data:`PLANNED_FEATURES`): the lengths of the planned approach (A* to the
  grasp pose) and pull (the lattice path), and how far the pull turns the box (a short
  pull that turns a square box a quarter turn takes as long as a long straight one):
  known only after the removal's motion plan has been made. The dataset records them; a
  decision that uses them must run that planner (tens of ms: ``motion_planning_s``)
  before it decides.

Every feature is invariant under the 8 rotations/flips of the window except
``start_turn_rad`` and ``grasp_turn_rad``, which are measured against the robot's recorded
yaw (the differential drive of the realistic tier turns in place; the holonomic base holds
its yaw). The grasped face is the one :func:`namo_cli.planning.motion.grasp_pose` picks
(the face whose outward normal, in box-size-normalised terms, best points at the robot);
a removal that fell back to another face (``grasp_candidates``) is not told apart: the
dataset does not record the grasp pose.

**Accuracy of the mask features**: the static mask is pooled to ``mask_resolution_m``
(0.225 m, a cell is obstacle when any 0.025 m map cell in it is), so clearances are
distances to the nearest obstacle mask cell, as a square of that side, and walls look up
to one mask cell thicker than they are. Their error is of the order of one mask cell; a
collector that records clearances on the fine map would do better (see the report of
issue 12).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

#: Every feature, in column order: name -> meaning [unit].
FEATURES: dict[str, str] = {
    "nav_length_m": "planned approach length: A* from the robot to the grasp pose [m]",
    "pull_length_m": "planned pull length: the lattice path with the box [m]",
    "nav_excess_m": "nav_length_m - robot_box_m: how far the approach winds [m]",
    "pull_excess_m": "pull_length_m - stock_move_m: how far the pull winds [m]",
    "pull_rotation_rad": "how far the box turns along the planned pull, summed [rad]",
    "stock_move_m": "box centre displacement to the stock pose [m]",
    "robot_box_m": "robot centre to box centre at detection [m]",
    "robot_stock_m": "robot centre to the stock pose's centre [m]",
    "box_long_m": "longer box side [m]",
    "box_short_m": "shorter box side [m]",
    "box_area_m2": "box footprint area [m^2]",
    "approach_pull_angle_rad": "angle between robot->box and box->stock, 0 = straight on [rad]",
    "start_turn_rad": "angle between the robot's heading and robot->box [rad]",
    "pull_axis_angle_rad": "angle of box->stock from the nearest box axis, in [0, pi/4] [rad]",
    "grasp_turn_rad": "robot heading at detection to its heading at the grasp pose [rad]",
    "pull_turn_rad": "straight back from the grasped face (its outward normal) to box->stock [rad]",
    "robot_clearance_m": "robot centre to the nearest static obstacle (mask) [m]",
    "box_wall_m": "box centre to the nearest static obstacle (mask) [m]",
    "box_gap_m": "box footprint to the nearest static obstacle (mask) [m]",
    "stock_gap_m": "box footprint at the stock pose to the nearest static obstacle [m]",
    "box_openness": "free share of the static mask within openness_radius_m of the box [-]",
    "stock_openness": "free share of the static mask within openness_radius_m of the stock [-]",
}
#: Feature names, in column order.
FEATURE_NAMES: tuple[str, ...] = tuple(FEATURES)
#: Features that need the removal's motion plan (grasp pose, A*, pull lattice).
PLANNED_FEATURES: tuple[str, ...] = (
    "nav_length_m",
    "pull_length_m",
    "nav_excess_m",
    "pull_excess_m",
    "pull_rotation_rad",
)
#: Features known at the detection with the stock pose proposed, before any motion plan.
GEOMETRY_FEATURES: tuple[str, ...] = tuple(n for n in FEATURE_NAMES if n not in PLANNED_FEATURES)
#: Dataset columns the features are computed from.
REQUIRED_COLUMNS: tuple[str, ...] = (
    *("robot_x_m", "robot_y_m", "robot_yaw_rad"),
    *("box_x_m", "box_y_m", "box_yaw_rad", "box_size_x_m", "box_size_y_m"),
    *("stock_x_m", "stock_y_m", "stock_move_m", "nav_length_m", "pull_length_m"),
    "pull_rotation_rad",
    *("mask_resolution_m", "mask_origin_x_m", "mask_origin_y_m"),
)


@dataclass(frozen=True)
class FeatureConfig:
    """How the mask features are measured.

    Attributes:
        openness_radius_m: Radius of the disc whose free share is ``*_openness`` [m]
            (1.0: a robot diameter either side of a 0.5 m box).
        max_clearance_m: Clearances are capped here [m]; also the value when the window
            holds no obstacle at all.
    """

    openness_radius_m: float = 1.0
    max_clearance_m: float = 3.0


def _angle_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``(N,)`` angle between the rows of two ``(N, 2)`` vectors, in ``[0, pi]`` [rad];
    0 where either is (nearly) zero."""
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    dot = (u * v).sum(axis=1)
    out = np.abs(np.arctan2(cross, dot))
    small = (np.hypot(u[:, 0], u[:, 1]) < 1e-9) | (np.hypot(v[:, 0], v[:, 1]) < 1e-9)
    return np.where(small, 0.0, out)


def _grasp_normal(
    approach: np.ndarray, yaw: np.ndarray, sx: np.ndarray, sy: np.ndarray
) -> np.ndarray:
    """``(N, 2)`` world outward normal of the face toward the robot (``grasp_pose``'s rule).

    Args:
        approach: ``(N, 2)`` robot -> box vectors [m].
        yaw: ``(N,)`` box yaws [rad].
        sx: ``(N,)`` box sides along its x [m].
        sy: ``(N,)`` box sides along its y [m].
    """
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = -approach[:, 0], -approach[:, 1]  # box -> robot
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    x_face = np.abs(lx) / sx >= np.abs(ly) / sy
    nlx = np.where(x_face, np.sign(lx) + (lx == 0), 0.0)
    nly = np.where(x_face, 0.0, np.sign(ly) + (ly == 0))
    return np.stack([c * nlx - s * nly, s * nlx + c * nly], axis=1)


def _rect_distance(
    points: np.ndarray, centre: tuple[float, float], half: tuple[float, float], yaw: float
) -> np.ndarray:
    """``(M,)`` distance from each of ``(M, 2)`` points to a filled oriented rectangle [m]."""
    c, s = math.cos(yaw), math.sin(yaw)
    d = points - np.asarray(centre)
    lx = np.abs(c * d[:, 0] + s * d[:, 1]) - half[0]
    ly = np.abs(-s * d[:, 0] + c * d[:, 1]) - half[1]
    return np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))


def _mask_features(
    static: np.ndarray,
    origin_xy_m: tuple[float, float],
    res_m: float,
    robot_xy: tuple[float, float],
    box_xy: tuple[float, float],
    stock_xy: tuple[float, float],
    half: tuple[float, float],
    yaw: float,
    cfg: FeatureConfig,
) -> tuple[float, float, float, float, float, float]:
    """Clearances and openness of one situation from its ``(px, px) bool`` static mask:
    ``(robot_clearance_m, box_wall_m, box_gap_m, stock_gap_m, box_openness,
    stock_openness)``.

    An obstacle cell is a square of side ``res_m``: distances to it are exact for a point
    and for an axis-aligned box (every box of the dataset: ``box_yaw_max_rad`` 0); for a
    rotated box they are taken to the cell's centre less half a side (at most ~0.2 res
    short, at a corner).
    """
    rows, cols = np.nonzero(static)
    px_r, px_c = static.shape
    cap = cfg.max_clearance_m
    if len(rows) == 0:
        return cap, cap, cap, cap, 1.0, 1.0
    obst = np.stack(
        [origin_xy_m[0] + (cols + 0.5) * res_m, origin_xy_m[1] + (rows + 0.5) * res_m], axis=1
    )
    h = res_m / 2.0
    quarter_turns = round(yaw / (math.pi / 2.0))
    axis_aligned = abs(yaw - quarter_turns * math.pi / 2.0) < 1e-9
    # an axis-aligned box's half-sides along world x and y
    world_half = half if quarter_turns % 2 == 0 else (half[1], half[0])

    def box_to_cells(xy: tuple[float, float], hx: float, hy: float) -> float:
        dx = np.maximum(np.abs(obst[:, 0] - xy[0]) - hx - h, 0.0)
        dy = np.maximum(np.abs(obst[:, 1] - xy[1]) - hy - h, 0.0)
        return float(np.clip(np.hypot(dx, dy).min(), 0.0, cap))

    def point_clearance(xy: tuple[float, float]) -> float:
        return box_to_cells(xy, 0.0, 0.0)

    def rect_clearance(xy: tuple[float, float]) -> float:
        if axis_aligned:
            return box_to_cells(xy, *world_half)
        return float(np.clip(_rect_distance(obst, xy, half, yaw).min() - h, 0.0, cap))

    ys = origin_xy_m[1] + (np.arange(px_r) + 0.5) * res_m
    xs = origin_xy_m[0] + (np.arange(px_c) + 0.5) * res_m
    gx, gy = np.meshgrid(xs, ys)
    r2 = cfg.openness_radius_m**2

    def openness(xy: tuple[float, float]) -> float:
        disc = (gx - xy[0]) ** 2 + (gy - xy[1]) ** 2 <= r2
        n = int(disc.sum())
        return float((~static[disc]).sum() / n) if n else 1.0

    return (
        point_clearance(robot_xy),
        point_clearance(box_xy),
        rect_clearance(box_xy),
        rect_clearance(stock_xy),
        openness(box_xy),
        openness(stock_xy),
    )


def feature_frame(
    frame: pd.DataFrame, masks: np.ndarray, cfg: FeatureConfig | None = None
) -> pd.DataFrame:
    """The features of every row: ``(N, len(FEATURE_NAMES))``, columns :data:`FEATURE_NAMES`.

    Args:
        frame: Dataset rows with the :data:`REQUIRED_COLUMNS` (``dataset.parquet``'s).
        masks: ``(N, 3, px, px) bool`` their masks, row order (static, box, stock).
        cfg: Openness radius and clearance cap; defaults when None.

    Returns:
        A frame with the row order and index of ``frame``. A row whose planned lengths are
        NaN (a failed removal) has NaN planned features.

    Raises:
        ValueError: A required column is missing, or masks and rows disagree in number.
    """
    cfg = cfg or FeatureConfig()
    missing = [c for c in REQUIRED_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"feature_frame: missing dataset columns {missing}")
    masks = np.asarray(masks, dtype=bool)
    if masks.ndim != 4 or masks.shape[0] != len(frame) or masks.shape[1] != 3:
        raise ValueError(
            f"feature_frame: masks {masks.shape} for {len(frame)} rows; want (N,3,px,px)"
        )

    def col(name: str) -> np.ndarray:
        return frame[name].to_numpy(dtype=float)

    robot = np.stack([col("robot_x_m"), col("robot_y_m")], axis=1)
    box = np.stack([col("box_x_m"), col("box_y_m")], axis=1)
    stock = np.stack([col("stock_x_m"), col("stock_y_m")], axis=1)
    sx, sy, yaw = col("box_size_x_m"), col("box_size_y_m"), col("box_yaw_rad")
    approach, pull = box - robot, stock - box
    robot_box = np.hypot(approach[:, 0], approach[:, 1])
    heading = np.stack([np.cos(col("robot_yaw_rad")), np.sin(col("robot_yaw_rad"))], axis=1)
    # The pull's direction in the box frame, folded onto [0, pi/4] (which face it leaves by
    # does not matter, only how far off an axis it goes).
    pull_dir = np.arctan2(pull[:, 1], pull[:, 0]) - yaw
    folded = np.mod(pull_dir, math.pi / 2.0)
    pull_axis = np.where(
        np.hypot(pull[:, 0], pull[:, 1]) < 1e-9, 0.0, np.minimum(folded, math.pi / 2 - folded)
    )

    normal = _grasp_normal(approach, yaw, sx, sy)

    mask_cols = np.empty((len(frame), 6))
    res, ox, oy = col("mask_resolution_m"), col("mask_origin_x_m"), col("mask_origin_y_m")
    for i in range(len(frame)):
        mask_cols[i] = _mask_features(
            masks[i, 0],
            (ox[i], oy[i]),
            res[i],
            (robot[i, 0], robot[i, 1]),
            (box[i, 0], box[i, 1]),
            (stock[i, 0], stock[i, 1]),
            (sx[i] / 2.0, sy[i] / 2.0),
            yaw[i],
            cfg,
        )
    data = {
        "nav_length_m": col("nav_length_m"),
        "pull_length_m": col("pull_length_m"),
        "nav_excess_m": col("nav_length_m") - robot_box,
        "pull_excess_m": col("pull_length_m") - col("stock_move_m"),
        "pull_rotation_rad": col("pull_rotation_rad"),
        "stock_move_m": col("stock_move_m"),
        "robot_box_m": robot_box,
        "robot_stock_m": np.hypot(*(stock - robot).T),
        "box_long_m": np.maximum(sx, sy),
        "box_short_m": np.minimum(sx, sy),
        "box_area_m2": sx * sy,
        "approach_pull_angle_rad": _angle_between(approach, pull),
        "start_turn_rad": _angle_between(heading, approach),
        "pull_axis_angle_rad": pull_axis,
        "grasp_turn_rad": _angle_between(heading, -normal),
        "pull_turn_rad": _angle_between(normal, pull),
        "robot_clearance_m": mask_cols[:, 0],
        "box_wall_m": mask_cols[:, 1],
        "box_gap_m": mask_cols[:, 2],
        "stock_gap_m": mask_cols[:, 3],
        "box_openness": mask_cols[:, 4],
        "stock_openness": mask_cols[:, 5],
    }
    return pd.DataFrame(data, index=frame.index, columns=list(FEATURE_NAMES))


def feature_matrix(
    frame: pd.DataFrame, masks: np.ndarray, cfg: FeatureConfig | None = None
) -> np.ndarray:
    """:func:`feature_frame` as a ``(N, len(FEATURE_NAMES))`` float array."""
    return feature_frame(frame, masks, cfg).to_numpy(dtype=float)

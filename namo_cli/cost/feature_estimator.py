"""The removal-time estimator ``ours`` uses by default: a feature model, saved as JSON.

At a detection, with the stock pose proposed and (for the families that read them) the
removal planned, the situation becomes one row of the dataset's columns; its three masks
and :mod:`~namo_cli.cost.features` give the same features the model was trained on, and
the fitted family (:mod:`~namo_cli.cost.families`: ``linear`` (ridge) by default, ``gbt``,
``linear_lengths``, ``mean``, ...) predicts the removal time [s]: the simulated execution
time by default (``cost.target``), which two runs of one seed reproduce exactly; planning
enters the decision as the planning the decision itself measures.

Which family is the default, and why: ``train-cost`` cross-validates every family on the
same folds (``estimators*.md``); see the README's estimator table. The paper's CNN stays
selectable (``--set cost.model=cnn``, saved as a checkpoint).

The saved model (``removal_model*.json``) holds the family's fitted state (numbers, or
LightGBM's model text), the mask window and the target; loading it runs no code.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from namo_cli.artifacts import write_json
from namo_cli.cost.families import SAVABLE_FAMILIES, model_from_dict
from namo_cli.cost.features import PLANNED_FEATURES, FeatureConfig, feature_matrix
from namo_cli.cost.masks import mask_window, removal_masks
from namo_cli.errors import MissingArtifactError
from namo_cli.geometry.grid import GridSpec

#: Format tag of the saved model.
MODEL_FORMAT = "namo-removal-time-model-1"


def plan_lengths(plan: Any) -> tuple[float, float]:
    """``(nav_length_m, pull_length_m)`` of a removal plan (its ``nav_xy`` and ``pull``)."""
    nav = np.asarray(plan.nav_xy, dtype=float)
    nav_m = float(np.hypot(*np.diff(nav, axis=0).T).sum()) if len(nav) > 1 else 0.0
    return nav_m, float(plan.pull.length_m)


def plan_rotation_rad(plan: Any) -> float:
    """How far the box turns along a removal plan's pull, summed over its steps [rad]."""
    yaw = np.asarray(plan.pull.box_poses, dtype=float)[:, 2]
    if len(yaw) < 2:
        return 0.0
    return float(np.abs(np.angle(np.exp(1j * np.diff(yaw)))).sum())


def situation_row(
    spec: GridSpec,
    robot_pose: tuple[float, float, float],
    box_pose: tuple[float, float, float],
    box_size_m: tuple[float, float],
    stock_xy_m: tuple[float, float],
    lengths_m: tuple[float, float],
    mask_px: int,
    mask_resolution_m: float,
    rotation_rad: float = math.nan,
) -> pd.DataFrame:
    """One situation as a one-row frame of the dataset's feature columns.

    Args:
        spec: The static map's grid.
        robot_pose: Robot ``(x [m], y [m], yaw [rad])`` at the detection.
        box_pose: Box ``(x [m], y [m], yaw [rad])``.
        box_size_m: Box sides [m].
        stock_xy_m: Box centre at the stock pose [m].
        lengths_m: Planned approach and pull lengths [m] (NaN when not planned).
        mask_px: Mask side [px].
        mask_resolution_m: Mask cell side [m/px].
        rotation_rad: How far the planned pull turns the box [rad] (NaN when not planned).
    """
    window = mask_window(spec, robot_pose[:2], mask_px, mask_resolution_m)
    row = {
        "robot_x_m": robot_pose[0],
        "robot_y_m": robot_pose[1],
        "robot_yaw_rad": robot_pose[2],
        "box_x_m": box_pose[0],
        "box_y_m": box_pose[1],
        "box_yaw_rad": box_pose[2],
        "box_size_x_m": box_size_m[0],
        "box_size_y_m": box_size_m[1],
        "stock_x_m": stock_xy_m[0],
        "stock_y_m": stock_xy_m[1],
        "stock_move_m": math.hypot(stock_xy_m[0] - box_pose[0], stock_xy_m[1] - box_pose[1]),
        "nav_length_m": lengths_m[0],
        "pull_length_m": lengths_m[1],
        "pull_rotation_rad": rotation_rad,
        "mask_resolution_m": mask_resolution_m,
        "mask_origin_x_m": window.coarse.origin_x_m,
        "mask_origin_y_m": window.coarse.origin_y_m,
    }
    return pd.DataFrame([row])


@dataclass
class FeatureRemovalTime:
    """A fitted feature family as the ``ours`` strategy's removal-time estimator.

    Attributes:
        name: The family (``gbt``, ``linear``, ...).
        model: The fitted model (``predict(features, masks)``).
        target: The dataset column it predicts (``execution_s`` or ``total_s``).
        mask_px: Side of the masks the clearance features are measured on [px].
        mask_resolution_m: Their cell side [m/px].
        features: How the mask features are measured.
    """

    name: str
    model: Any
    target: str = "execution_s"
    mask_px: int = 40
    mask_resolution_m: float = 0.225
    features: FeatureConfig = field(default_factory=FeatureConfig)

    @property
    def needs_plan(self) -> bool:
        """Whether the family reads the planned lengths (so the decision plans first)."""
        return any(n in PLANNED_FEATURES for n in getattr(self.model, "names", ()))

    def predict_s(
        self,
        static: np.ndarray,
        spec: GridSpec,
        robot_xy_m: tuple[float, float],
        box_pose: tuple[float, float, float],
        box_size_m: tuple[float, float],
        stock_xy_m: tuple[float, float],
        plan: Any = None,
        robot_yaw_rad: float = 0.0,
    ) -> float:
        """Predicted removal time [s] (see :class:`~.estimator.CostEstimator`)."""
        if plan is None and self.needs_plan:
            raise ValueError(f"the {self.name} estimator needs the planned removal (plan=...)")
        lengths = plan_lengths(plan) if plan is not None else (math.nan, math.nan)
        frame = situation_row(
            spec,
            (robot_xy_m[0], robot_xy_m[1], robot_yaw_rad),
            box_pose,
            box_size_m,
            stock_xy_m,
            lengths,
            self.mask_px,
            self.mask_resolution_m,
            plan_rotation_rad(plan) if plan is not None else math.nan,
        )
        masks = removal_masks(
            static,
            spec,
            robot_xy_m,
            box_pose,
            box_size_m,
            stock_xy_m,
            self.mask_px,
            self.mask_resolution_m,
        )[None]
        return float(self.model.predict(feature_matrix(frame, masks, self.features), masks)[0])

    def save(self, path: Path, info: dict[str, Any]) -> None:
        """Write the model as JSON (family state, window, target, training facts)."""
        write_json(
            path,
            {
                "format": MODEL_FORMAT,
                "family": self.name,
                "target": self.target,
                "mask_px": self.mask_px,
                "mask_resolution_m": self.mask_resolution_m,
                "openness_radius_m": self.features.openness_radius_m,
                "max_clearance_m": self.features.max_clearance_m,
                "state": self.model.to_dict(),
                **info,
            },
        )


def load_feature_estimator(path: Path) -> FeatureRemovalTime:
    """Read a saved model.

    Raises:
        MissingArtifactError: Missing or not a model of this format (names train-cost).
    """
    if not path.exists():
        raise MissingArtifactError(str(path), "train-cost")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(data, dict) or data.get("format") != MODEL_FORMAT:
            raise ValueError(f"not a {MODEL_FORMAT} file")
        family = str(data["family"])
        if family not in SAVABLE_FAMILIES:
            raise ValueError(f"unknown family '{family}'")
        return FeatureRemovalTime(
            name=family,
            model=model_from_dict(family, data["state"]),
            target=str(data.get("target", "execution_s")),
            mask_px=int(data["mask_px"]),
            mask_resolution_m=float(data["mask_resolution_m"]),
            features=FeatureConfig(
                float(data["openness_radius_m"]), float(data["max_clearance_m"])
            ),
        )
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise MissingArtifactError(str(path), "train-cost", f"unreadable ({exc})") from exc

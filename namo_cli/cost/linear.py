"""The default removal-time estimator: a line through the planned removal's lengths.

``removal_time_s = a + b * nav_length_m + c * pull_length_m``: the planned approach to
the grasp pose and the planned pull, both known before anything is executed once the
removal is planned, which the decision then does (the plan is executed as it is when
removing, so its planning time is real and counted). Fitted by ordinary least squares
(three parameters: it cannot memorise), saved as JSON (no pickle), predicting the
simulated execution time by default (``cost.target``), which two runs of one seed
reproduce exactly; planning time enters the decision as the planning the decision itself
measures.

Why this and not the paper's CNN: on the same samples and folds it is several times
more accurate (``train-cost`` writes the comparison table of every family); the CNN stays
selectable (``--set cost.model=cnn``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from namo_cli.artifacts import write_json
from namo_cli.errors import MissingArtifactError

#: The inputs, in coefficient order after the intercept (dataset columns, planned) [m].
FEATURES: tuple[str, ...] = ("nav_length_m", "pull_length_m")
#: Format tag of the saved model.
MODEL_FORMAT = "namo-linear-removal-time-1"


def plan_lengths(plan: Any) -> tuple[float, float]:
    """``(nav_length_m, pull_length_m)`` of a removal plan (its ``nav_xy`` and ``pull``)."""
    nav = np.asarray(plan.nav_xy, dtype=float)
    nav_m = float(np.hypot(*np.diff(nav, axis=0).T).sum()) if len(nav) > 1 else 0.0
    return nav_m, float(plan.pull.length_m)


def fit_linear(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least-squares ``(intercept, coefficients...)`` of ``y`` [s] on ``(N, F)`` ``x``."""
    design = np.column_stack([np.ones(len(x)), x])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    return coef


def predict_linear(coef: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``(N,)`` predictions [s] of a :func:`fit_linear` model."""
    return coef[0] + np.asarray(x, dtype=float) @ coef[1:]


def cross_validate_linear(
    x: np.ndarray, y: np.ndarray, folds: np.ndarray
) -> tuple[np.ndarray, dict[str, Any]]:
    """Out-of-fold predictions [s] and the pooled and per-fold ``d_abs``, ``d_avg``.

    ``d_avg`` is the mean absolute deviation from the training folds' mean (the paper's
    mean predictor, judged the same way).
    """
    pred = np.empty(len(y))
    mean_pred = np.empty(len(y))
    per_fold = []
    for k in np.unique(folds):
        test, train = folds == k, folds != k
        pred[test] = predict_linear(fit_linear(x[train], y[train]), x[test])
        mean_pred[test] = y[train].mean()
        d_abs = float(np.abs(pred[test] - y[test]).mean())
        d_avg = float(np.abs(mean_pred[test] - y[test]).mean())
        per_fold.append({"fold": int(k), "n_test": int(test.sum()), "d_abs": d_abs, "d_avg": d_avg})
    d_abs = float(np.abs(pred - y).mean())
    d_avg = float(np.abs(mean_pred - y).mean())
    return pred, {
        "d_abs": d_abs,
        "d_avg": d_avg,
        "ratio": d_abs / d_avg if d_avg > 0 else math.nan,
        "folds": per_fold,
    }


@dataclass(frozen=True)
class LinearRemovalTime:
    """The fitted line, as the ``ours`` strategy's removal-time estimator.

    Attributes:
        coef: ``(intercept [s], per nav metre [s/m], per pull metre [s/m])``.
        target: The dataset column it predicts (``execution_s`` or ``total_s``).
    """

    coef: tuple[float, ...]
    target: str = "execution_s"
    name: str = "linear"
    needs_plan: bool = True

    def predict_s(
        self,
        static: np.ndarray,
        spec: Any,
        robot_xy_m: tuple[float, float],
        box_pose: tuple[float, float, float],
        box_size_m: tuple[float, float],
        stock_xy_m: tuple[float, float],
        plan: Any = None,
    ) -> float:
        """Predicted removal time [s] of the planned removal ``plan``."""
        if plan is None:
            raise ValueError("the linear estimator needs the planned removal (plan=...)")
        x = np.array([plan_lengths(plan)])
        return float(predict_linear(np.asarray(self.coef), x)[0])

    def save(self, path: Path, info: dict[str, Any]) -> None:
        """Write the model as JSON (coefficients, target, training facts)."""
        write_json(
            path,
            {
                "format": MODEL_FORMAT,
                "features": list(FEATURES),
                "coef": list(self.coef),
                "target": self.target,
                **info,
            },
        )


def load_linear(path: Path) -> LinearRemovalTime:
    """Read a saved model.

    Raises:
        MissingArtifactError: Missing or not a model of this format (names train-cost).
    """
    if not path.exists():
        raise MissingArtifactError(str(path), "train-cost")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("format") != MODEL_FORMAT or data.get("features") != list(FEATURES):
            raise ValueError("not a linear removal-time model")
        coef = tuple(float(c) for c in data["coef"])
        if len(coef) != len(FEATURES) + 1 or not all(math.isfinite(c) for c in coef):
            raise ValueError("bad coefficients")
        return LinearRemovalTime(coef, str(data.get("target", "execution_s")))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise MissingArtifactError(str(path), "train-cost", f"unreadable ({exc})") from exc

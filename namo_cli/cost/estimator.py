"""Removal-time estimators behind one interface: what the decision strategy calls (III-C).

At a detection, with a stock pose proposed, the strategy asks for the predicted removal
time ``c_hat`` [s] (planning + execution from the robot's pose until the box is
unloaded, as the dataset measured it: :mod:`namo_cli.cost.dataset`), and adds the time of
the remaining path from the drop-off to the goal itself.

* :class:`CnnCostEstimator`: appendix C's network, loaded from ``cost_net.pt`` with
  ``torch.load(..., weights_only=True)`` (no code runs on load). For speed the network is
  traced and frozen (batch norm folded into the convolutions) once at load. With the
  checkpoint's ``tta`` the answer is the mean over the 8 rotations/flips of the masks
  (one batch of 8). Measured per call, one torch thread, on the shared 2-core machine:
  ~0.2-0.3 ms (masks ~0.12 ms, frozen network ~0.09 ms); with ``tta`` ~0.6-1.1 ms.
  Every call runs torch on one intra-op thread (and restores the count): with two, on a
  busy machine, one call took 80 ms.
* :class:`MeanTimeEstimator`: the paper's baseline, always the training mean (D_avg).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from namo_cli.cost.masks import removal_masks
from namo_cli.cost.net import CostNet
from namo_cli.cost.training import CHECKPOINT_FORMAT, symmetrised, torch_threads
from namo_cli.errors import MissingArtifactError
from namo_cli.geometry.grid import GridSpec


class CostEstimator(Protocol):
    """Predicts the removal time of a box to a stock pose, before anything is executed.

    ``needs_plan``: the estimator reads the planned removal (``plan``: its approach and
    pull), so the decision plans the removal first; otherwise ``plan`` is None.
    """

    name: str
    needs_plan: bool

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
        """Predicted removal time [s].

        Args:
            static: ``(H, W) bool`` the static map the robot knows (True = obstacle).
            spec: Its grid.
            robot_xy_m: Robot position at detection [m].
            box_pose: Box ``(x [m], y [m], yaw [rad])`` at detection.
            box_size_m: Box sides [m].
            stock_xy_m: Box centre at the proposed stock pose [m].
            plan: The planned removal (``needs_plan``), else None.
            robot_yaw_rad: Robot heading at detection [rad].
        """
        ...


@dataclass(frozen=True)
class MeanTimeEstimator:
    """Always the mean removal time of the training samples (the paper's D_avg predictor)."""

    mean_s: float
    name: str = "mean"
    needs_plan: bool = False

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
        return float(self.mean_s)


class CnnCostEstimator:
    """Appendix C's network on the three masks of the situation.

    Args:
        model: The trained network (put in eval mode here).
        target_mean_s: Training mean of the removal time [s].
        target_std_s: Training standard deviation [s].
        mask_resolution_m: Mask cell side the network was trained on [m/px].
        tta: Average the prediction over the 8 rotations/flips of the masks.
        freeze: Trace and freeze the network for speed (falls back to eager on failure).
    """

    name = "cnn"
    needs_plan = False

    def __init__(
        self,
        model: CostNet,
        target_mean_s: float,
        target_std_s: float,
        mask_resolution_m: float,
        tta: bool = False,
        freeze: bool = True,
    ) -> None:
        self.model = model.eval()
        self.target_mean_s = float(target_mean_s)
        self.target_std_s = float(target_std_s)
        self.mask_px = int(model.mask_px)
        self.mask_resolution_m = float(mask_resolution_m)
        self.tta = bool(tta)
        channels = model.features[0].in_channels
        self._buffer = torch.zeros(8 if tta else 1, channels, self.mask_px, self.mask_px)
        self._forward: Any = self.model
        if freeze:
            try:
                with torch_threads(1), torch.inference_mode(), warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    self._forward = torch.jit.freeze(torch.jit.trace(self.model, self._buffer))
            except Exception:  # a torch build without TorchScript: eager is correct, slower
                self._forward = self.model

    def masks(
        self,
        static: np.ndarray,
        spec: GridSpec,
        robot_xy_m: tuple[float, float],
        box_pose: tuple[float, float, float],
        box_size_m: tuple[float, float],
        stock_xy_m: tuple[float, float],
    ) -> np.ndarray:
        """The network's input for this situation, ``(3, px, px) bool``."""
        return removal_masks(
            static,
            spec,
            robot_xy_m,
            box_pose,
            box_size_m,
            stock_xy_m,
            self.mask_px,
            self.mask_resolution_m,
        )

    def predict_masks_s(self, masks: np.ndarray) -> np.ndarray:
        """``(N, 3, px, px)`` masks -> ``(N,)`` predicted times [s]."""
        x = torch.from_numpy(np.ascontiguousarray(masks, dtype=np.float32))
        with torch_threads(1), torch.inference_mode():
            out = (
                self._forward(symmetrised(x)).reshape(8, len(x)).mean(0)
                if self.tta
                else self._forward(x)
            )
        return out.numpy().astype(float) * self.target_std_s + self.target_mean_s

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
        m = self.masks(static, spec, robot_xy_m, box_pose, box_size_m, stock_xy_m)
        buf = self._buffer.numpy()
        if self.tta:
            # the 8 transforms of training.dihedral, in numpy (views, then one copy each)
            flipped = m[:, :, ::-1]
            for k in range(4):
                buf[k] = np.rot90(m, k, axes=(1, 2))
                buf[4 + k] = np.rot90(flipped, k, axes=(1, 2))
        else:
            buf[0] = m
        with torch_threads(1), torch.inference_mode():
            out = float(self._forward(self._buffer).mean())
        return out * self.target_std_s + self.target_mean_s


def estimator_from_checkpoint(
    data: dict[str, Any], freeze: bool = True, tta: bool | None = None
) -> CnnCostEstimator:
    """The CNN estimator of a checkpoint dict (see :func:`namo_cli.cost.training.checkpoint`).

    ``tta`` None follows the checkpoint.

    Raises:
        ValueError: Not a cost-net checkpoint.
    """
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"not a {CHECKPOINT_FORMAT} checkpoint")
    model = CostNet(mask_px=int(data["mask_px"]), in_channels=int(data["in_channels"]))
    model.load_state_dict(data["state_dict"])
    return CnnCostEstimator(
        model,
        float(data["target_mean_s"]),
        float(data["target_std_s"]),
        float(data["mask_resolution_m"]),
        tta=bool(data.get("tta", False)) if tta is None else tta,
        freeze=freeze,
    )


def load_cost_estimator(
    path: Path, freeze: bool = True, tta: bool | None = None
) -> CnnCostEstimator:
    """Load ``cost_net.pt`` with ``torch.load(..., weights_only=True)``.

    ``tta`` None follows the checkpoint (``train_cost.tta`` when it was trained).

    Raises:
        MissingArtifactError: The file is missing or is not a readable cost-net checkpoint
            (the message names ``namo train-cost``).
    """
    if not path.exists():
        raise MissingArtifactError(str(path), "train-cost")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
        return estimator_from_checkpoint(data, freeze=freeze, tta=tta)
    except Exception as exc:
        raise MissingArtifactError(
            str(path), "train-cost", f"unreadable ({type(exc).__name__})"
        ) from exc

"""Training and evaluating the removal-cost network (paper IV-A.3, appendix C).

* Data: the successful samples of one tier; input the three masks, target ``total_s``
  standardised with the training split's mean and standard deviation (stored in the
  checkpoint, so predictions come back in seconds).
* Split: 80/20 by sample seed: the sample indices in a permutation drawn from
  ``params.seed`` (the same seed, the same split, whatever order the rows came in).
* Optimiser: Adam, ``train_cost.lr`` (1e-3), ``train_cost.epochs`` (500) epochs of
  minibatches; ``torch.manual_seed`` fixes initialisation and batching.
* Augmentation (``train_cost.augment``, beyond the paper): each sample is seen under a
  random one of the 8 rotations/flips of the square window. The grid planners (8-connected
  A*, the 16-heading pull lattice) and the disc robot are symmetric under them, so a
  rotated situation takes the same time.
* Metrics: ``d_abs`` (eq. 5, the mean absolute error on the test split) and ``d_avg``
  (the same for the predictor that always answers the training mean), and their ratio;
  the same from k-fold cross-validation over all samples (each fold trained afresh).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from namo_cli.artifacts import atomic_path
from namo_cli.cost.masks import CHANNELS
from namo_cli.cost.net import CostNet
from namo_cli.params import TrainCostParams

#: Format tag of the checkpoint.
CHECKPOINT_FORMAT = "namo-cost-net/1"
#: Salts of the split and cross-validation permutations.
SPLIT_SALT = 0x5B17
CV_SALT = 0xCF01


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with ``n`` torch intra-op threads, then restore the previous count.

    This network is tiny: on a busy machine extra intra-op threads make it orders of
    magnitude slower, not faster.
    """
    previous = torch.get_num_threads()
    if previous == n:
        yield
        return
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def d_abs(predicted_s: np.ndarray, true_s: np.ndarray) -> float:
    """Eq. (5): mean absolute difference between predicted and true times [s]."""
    return float(np.mean(np.abs(np.asarray(predicted_s) - np.asarray(true_s))))


def split_by_seed(
    sample_index: np.ndarray, test_fraction: float, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Positions of the train and test rows.

    Args:
        sample_index: ``(N,)`` sample indices of the rows (unique).
        test_fraction: Held-out share (0.2).
        seed: ``params.seed``.

    Returns:
        ``(train, test)`` row positions, each sorted.
    """
    order = np.argsort(sample_index, kind="stable")
    perm = np.random.default_rng([seed, SPLIT_SALT]).permutation(len(order))
    n_test = max(1, round(test_fraction * len(order)))
    test = np.sort(order[perm[:n_test]])
    train = np.sort(order[perm[n_test:]])
    return train, test


def folds_by_seed(sample_index: np.ndarray, k: int, seed: int) -> list[np.ndarray]:
    """``k`` disjoint test folds (row positions) covering every row."""
    order = np.argsort(sample_index, kind="stable")
    perm = np.random.default_rng([seed, CV_SALT]).permutation(len(order))
    return [np.sort(order[part]) for part in np.array_split(perm, k)]


def dihedral(x: torch.Tensor, k: int) -> torch.Tensor:
    """Transform ``k`` (0-7) of the square's symmetry group on ``(..., H, W)``."""
    if k >= 4:
        x = torch.flip(x, dims=(-1,))
    return torch.rot90(x, k % 4, dims=(-2, -1))


def symmetrised(x: torch.Tensor) -> torch.Tensor:
    """``(N, C, H, W)`` -> ``(8 N, C, H, W)``: the 8 transforms, transform-major."""
    return torch.cat([dihedral(x, k) for k in range(8)])


def _augment(batch: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    ks = torch.randint(0, 8, (batch.shape[0],), generator=generator)
    out = torch.empty_like(batch)
    for k in range(8):
        idx = (ks == k).nonzero(as_tuple=True)[0]
        if idx.numel():
            out[idx] = dihedral(batch[idx], k)
    return out


@dataclass
class TrainedCost:
    """A trained network and what turns its output into seconds.

    Attributes:
        model: The network, in eval mode.
        target_mean_s: Mean removal time of the training samples [s].
        target_std_s: Their standard deviation [s] (the output's unit).
        tta: Predictions average the 8 rotations/flips of the masks.
        losses: Training loss per epoch.
    """

    model: CostNet
    target_mean_s: float
    target_std_s: float
    tta: bool = False
    losses: list[float] = field(default_factory=list)

    def predict_s(self, masks: np.ndarray, tta: bool | None = None) -> np.ndarray:
        """``(N, 3, px, px)`` masks -> ``(N,)`` predicted removal times [s]."""
        use = self.tta if tta is None else tta
        return predict_s(self.model, self.target_mean_s, self.target_std_s, masks, use)


def predict_s(
    model: CostNet, mean_s: float, std_s: float, masks: np.ndarray, tta: bool = False
) -> np.ndarray:
    """Predicted removal times [s] of ``(N, 3, px, px)`` masks, ``(N,)``.

    With ``tta`` each prediction is the mean over the 8 rotations/flips of its masks.
    """
    model.eval()
    x = torch.from_numpy(np.ascontiguousarray(masks, dtype=np.float32))
    with torch_threads(1), torch.inference_mode():
        out = model(symmetrised(x)).reshape(8, len(x)).mean(0) if tta else model(x)
    return out.numpy().astype(float) * std_s + mean_s


def train_cost_net(
    masks: np.ndarray,
    times_s: np.ndarray,
    cfg: TrainCostParams,
    seed: int,
    on_epoch: Callable[[int, float], None] | None = None,
) -> TrainedCost:
    """Train a fresh network (on ``cfg.torch_threads`` threads).

    Args:
        masks: ``(N, 3, px, px) bool`` training inputs.
        times_s: ``(N,)`` removal times [s].
        cfg: Epochs, learning rate, batch size, loss, augmentation, torch threads.
        seed: Seed of initialisation, batching and augmentation.
        on_epoch: Called with ``(epoch, mean loss)`` after each epoch.

    Returns:
        The trained network (eval mode) and its normalisation.
    """
    with torch_threads(cfg.torch_threads):
        return _train(masks, times_s, cfg, seed, on_epoch)


def _train(
    masks: np.ndarray,
    times_s: np.ndarray,
    cfg: TrainCostParams,
    seed: int,
    on_epoch: Callable[[int, float], None] | None = None,
) -> TrainedCost:
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    mean = float(np.mean(times_s))
    std = float(np.std(times_s)) or 1.0
    x = torch.from_numpy(np.ascontiguousarray(masks, dtype=np.float32))
    y = torch.from_numpy(((np.asarray(times_s) - mean) / std).astype(np.float32))
    model = CostNet(mask_px=masks.shape[-1], in_channels=masks.shape[1])
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    loss_fn = torch.nn.L1Loss() if cfg.loss == "l1" else torch.nn.MSELoss()
    n = len(y)
    losses = []
    model.train()
    for epoch in range(cfg.epochs):
        perm = torch.randperm(n, generator=gen)
        total = 0.0
        for lo in range(0, n, cfg.batch_size):
            idx = perm[lo : lo + cfg.batch_size]
            if len(idx) < 2 and n > 1:
                continue  # BatchNorm needs two samples to train on
            xb = _augment(x[idx], gen) if cfg.augment else x[idx]
            loss = loss_fn(model(xb), y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        losses.append(total / n)
        if on_epoch is not None:
            on_epoch(epoch, losses[-1])
    model.eval()
    return TrainedCost(model, mean, std, cfg.tta, losses)


def evaluate(
    trained: TrainedCost, train_y: np.ndarray, test_masks: np.ndarray, test_y: np.ndarray
) -> dict[str, Any]:
    """``d_abs``, ``d_avg`` (training-mean predictor) and their ratio on a test set.

    ``d_abs`` is that of the configured inference; ``d_abs_tta`` and ``d_abs_plain`` give
    both, with and without the 8-transform mean.
    """
    pred = trained.predict_s(test_masks)
    dabs = d_abs(pred, test_y)
    davg = d_abs(np.full(len(test_y), float(np.mean(train_y))), test_y)
    other = d_abs(trained.predict_s(test_masks, tta=not trained.tta), test_y)
    return {
        "d_abs": dabs,
        "d_avg": davg,
        "ratio": dabs / davg if davg > 0 else float("nan"),
        "d_abs_tta": dabs if trained.tta else other,
        "d_abs_plain": other if trained.tta else dabs,
        "predicted_s": pred,
    }


def cross_validate(
    masks: np.ndarray,
    times_s: np.ndarray,
    sample_index: np.ndarray,
    cfg: TrainCostParams,
    seed: int,
    on_fold: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """k-fold cross-validation (``cfg.cv_folds`` folds), each fold trained afresh.

    Returns:
        Per-fold ``d_abs``/``d_avg``/``ratio``, their means, the pooled values over all
        out-of-fold predictions, and those predictions (``predicted_s``, row order).
    """
    folds = folds_by_seed(sample_index, cfg.cv_folds, seed)
    pred = np.full(len(times_s), np.nan)
    alt = np.full(len(times_s), np.nan)  # with the other inference (tta or not)
    mean_pred = np.full(len(times_s), np.nan)
    per_fold = []
    for f, test in enumerate(folds):
        train = np.setdiff1d(np.arange(len(times_s)), test)
        trained = train_cost_net(masks[train], times_s[train], cfg, seed + 1 + f)
        res = evaluate(trained, times_s[train], masks[test], times_s[test])
        pred[test] = res.pop("predicted_s")
        alt[test] = trained.predict_s(masks[test], tta=not cfg.tta)
        mean_pred[test] = float(np.mean(times_s[train]))
        per_fold.append({"fold": f, "n_test": len(test), **res})
        if on_fold is not None:
            on_fold(f)
    pooled_abs = d_abs(pred, times_s)
    pooled_avg = d_abs(mean_pred, times_s)
    return {
        "folds": cfg.cv_folds,
        "per_fold": per_fold,
        "d_abs_mean": float(np.mean([r["d_abs"] for r in per_fold])),
        "d_avg_mean": float(np.mean([r["d_avg"] for r in per_fold])),
        "ratio_mean": float(np.mean([r["ratio"] for r in per_fold])),
        "d_abs_pooled": pooled_abs,
        "d_avg_pooled": pooled_avg,
        "ratio_pooled": pooled_abs / pooled_avg if pooled_avg > 0 else float("nan"),
        "d_abs_tta_pooled": pooled_abs if cfg.tta else d_abs(alt, times_s),
        "d_abs_plain_pooled": d_abs(alt, times_s) if cfg.tta else pooled_abs,
        "predicted_s": pred,
    }


def checkpoint(
    trained: TrainedCost, mask_resolution_m: float, tier: str, n_train: int
) -> dict[str, Any]:
    """The checkpoint: state dict + normalisation, plain tensors and numbers only."""
    return {
        "format": CHECKPOINT_FORMAT,
        "state_dict": {k: v.detach().clone() for k, v in trained.model.state_dict().items()},
        "target_mean_s": float(trained.target_mean_s),
        "target_std_s": float(trained.target_std_s),
        "mask_px": int(trained.model.mask_px),
        "mask_resolution_m": float(mask_resolution_m),
        "in_channels": len(CHANNELS),
        "tta": bool(trained.tta),
        "channels": list(CHANNELS),
        "tier": tier,
        "n_train": int(n_train),
    }


def save_checkpoint(path: Path, data: dict[str, Any]) -> None:
    """Write a checkpoint atomically (``torch.save`` to a temporary file, then rename)."""
    with atomic_path(path) as tmp:
        torch.save(data, tmp)

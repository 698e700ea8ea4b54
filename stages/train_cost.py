"""Stage ``train-cost``: the CNN removal-time estimator (paper IV-A.3, appendix C).

Reads ``artifacts/costs/dataset.parquet`` (``namo collect-costs``), keeps the successful
samples of the tier, splits them 80/20 by sample seed, trains appendix C's network and
writes, under ``artifacts/costs/``:

* ``cost_net.pt``: state dict + normalisation, plain tensors and numbers only, so
  ``torch.load(..., weights_only=True)`` loads it;
* ``metrics.json``: ``d_abs`` (eq. 5) and ``d_avg`` (training-mean predictor) on the
  held-out split, their ratio, ``mean_time_s``, ``n_train``, ``n_test``, the failed
  samples left out, and k-fold cross-validation (each fold trained afresh);
* ``cost_scatter.png``: predicted vs true time, held-out split and cross-validation.

A tier other than ``simple`` gets its own files (``cost_net_<tier>.pt`` ...).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from namo_cli.artifacts import ArtifactPaths, atomic_path, read_parquet, write_json
from namo_cli.cost.dataset import masks_of
from namo_cli.cost.training import (
    checkpoint,
    cross_validate,
    evaluate,
    save_checkpoint,
    split_by_seed,
    torch_threads,
    train_cost_net,
)
from namo_cli.errors import NamoInputError
from namo_cli.params import Params
from namo_cli.pipeline import stage_id, write_meta
from namo_cli.platforms.tiers import tier_spec
from namo_cli.progress import progress_bar

STAGE = "train-cost"
#: Fewest successful samples a training run accepts (a split needs both sides).
MIN_SAMPLES = 5


def output_paths(root: Path, tier: str) -> dict[str, Path]:
    """Checkpoint, metrics and scatter-plot paths of a tier."""
    paths, suffix = ArtifactPaths(root), tier_spec(tier).file_suffix
    return {
        "checkpoint": paths.cost_net(suffix),
        "metrics": paths.cost_metrics(suffix),
        "scatter": paths.cost_scatter(suffix),
    }


def _scatter(
    path: Path, test: tuple[np.ndarray, np.ndarray], cv: tuple[np.ndarray, np.ndarray] | None
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 5), dpi=110)
    if cv is not None:
        ax.scatter(cv[0], cv[1], s=14, c="0.65", label="cross-validation (out of fold)")
    ax.scatter(test[0], test[1], s=22, c="tab:blue", label="held-out split")
    values = np.concatenate([test[0], test[1]] + ([cv[0], cv[1]] if cv is not None else []))
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    pad = 0.05 * (hi - lo + 1e-9)
    ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k--", lw=1, label="predicted = true")
    ax.set_xlim(lo - pad, hi + pad)
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlabel("true removal time c [s]")
    ax.set_ylabel("predicted removal time ĉ [s]")
    ax.set_title("Removal-time estimator (appendix C CNN)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def run(params: Params, root: Path, epochs: int | None = None) -> dict[str, Any]:
    """Train, evaluate and write the estimator; return the metrics.

    Args:
        params: Parameters (``train_cost``, ``collect_costs.tier``, ``seed``).
        root: Artifacts root; reads and writes under ``<root>/costs/``.
        epochs: Training epochs; ``train_cost.epochs`` when None.

    Raises:
        MissingArtifactError: No dataset (run ``namo collect-costs``).
        NamoInputError: Too few successful samples of the tier.
    """
    import dataclasses

    cfg = params.train_cost
    if epochs is not None:
        cfg = dataclasses.replace(cfg, epochs=epochs)
    tier = params.collect_costs.tier
    data_path = ArtifactPaths(root).cost_dataset(tier_spec(tier).file_suffix)
    frame = read_parquet(data_path, "collect-costs")
    mine = frame[frame["tier"] == tier]
    ok = mine[mine["success"]].reset_index(drop=True)
    if len(ok) < MIN_SAMPLES:
        raise NamoInputError(
            f"{data_path}: {len(ok)} successful {tier} samples; train-cost needs at least "
            f"{MIN_SAMPLES} (run `namo collect-costs --n` with more)"
        )
    res = sorted(set(ok["mask_resolution_m"].tolist()))
    if len(res) != 1:
        raise NamoInputError(f"{data_path}: rows with different mask resolutions {res}")
    masks = masks_of(ok)
    times = ok["total_s"].to_numpy(dtype=float)
    index = ok["sample_index"].to_numpy()
    wall0 = time.perf_counter()
    with torch_threads(cfg.torch_threads):
        train, test = split_by_seed(index, cfg.test_fraction, params.seed)
        n_cv = cfg.cv_folds if cfg.cv_folds >= 2 and len(ok) >= cfg.cv_folds else 0
        with progress_bar("train-cost", cfg.epochs + n_cv) as advance:
            trained = train_cost_net(
                masks[train], times[train], cfg, params.seed, on_epoch=lambda e, loss: advance(1)
            )
            held = evaluate(trained, times[train], masks[test], times[test])
            cv = None
            if n_cv:
                cv = cross_validate(
                    masks,
                    times,
                    index,
                    dataclasses.replace(cfg, cv_folds=n_cv),
                    params.seed,
                    on_fold=lambda f: advance(1),
                )
    out = output_paths(root, tier)
    save_checkpoint(out["checkpoint"], checkpoint(trained, res[0], tier, len(train)))
    test_pred = held.pop("predicted_s")
    metrics: dict[str, Any] = {
        "tier": tier,
        "d_abs": held["d_abs"],
        "d_avg": held["d_avg"],
        "ratio_d_abs_d_avg": held["ratio"],
        "d_abs_plain": held["d_abs_plain"],
        "d_abs_tta": held["d_abs_tta"],
        "target_ratio": 0.75,
        "mean_time_s": float(times.mean()),
        "train_mean_time_s": float(times[train].mean()),
        "n_train": int(len(train)),
        "n_test": int(len(test)),
        "n_failed_left_out": int(len(mine) - len(ok)),
        "test_sample_index": [int(i) for i in index[test]],
        "epochs": cfg.epochs,
        "final_train_loss": trained.losses[-1],
        "train_wall_s": time.perf_counter() - wall0,
        "train_cost": dataclasses.asdict(cfg),
    }
    if cv is not None:
        cv_pred = cv.pop("predicted_s")
        metrics["cross_validation"] = cv
    write_json(out["metrics"], metrics)
    _scatter(out["scatter"], (times[test], test_pred), (times, cv_pred) if cv is not None else None)
    write_meta(
        ArtifactPaths(root),
        stage_id(STAGE, tier),
        params,
        [data_path],
        list(out.values()),
        {k: v for k, v in metrics.items() if k not in ("test_sample_index", "train_cost")},
    )
    return metrics

"""Stage ``train-cost``: the removal-time estimator (paper IV-A.3, appendix C).

Reads ``artifacts/costs/dataset.parquet`` (``namo collect-costs``) and keeps the
successful samples of the tier. Every estimator family (:mod:`namo_cli.cost.families`:
the mean, linear models, gradient-boosted trees, the paper's CNN and the CNN with the
scalar features) is cross-validated on the same folds, with learning curves:
``estimators.parquet`` / ``.md`` / ``.png``. Then every feature family of the
comparison (and ``cost.model``'s) is fitted on every sample and saved as
``removal_model_<family>.json`` (:mod:`namo_cli.cost.feature_estimator`, no pickle), so
``--set cost.model=<family>`` benchmarks any of them without retraining;
``metrics.json`` holds the cross-validated figures of ``cost.model`` (the comparison's
folds) and ``cost_scatter.png`` its out-of-fold predictions. ``cost.model=cnn``
(appendix C) splits 80/20 by sample seed and writes:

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

from namo_cli.artifacts import (
    ArtifactPaths,
    atomic_path,
    read_parquet,
    write_json,
    write_parquet,
    write_text,
)
from namo_cli.cost.comparison import (
    POOLED,
    ComparisonConfig,
    best_family,
    compare,
    markdown_table,
    plot_learning_curves,
)
from namo_cli.cost.dataset import masks_of
from namo_cli.cost.families import SAVABLE_FAMILIES, FamilyConfig, make_model
from namo_cli.cost.feature_estimator import FeatureRemovalTime
from namo_cli.cost.features import feature_matrix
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
        "estimators": paths.cost_estimators(suffix),
        "metrics": paths.cost_metrics(suffix),
        "scatter": paths.cost_scatter(suffix),
    }


def _scatter(
    path: Path,
    test: tuple[np.ndarray, np.ndarray],
    cv: tuple[np.ndarray, np.ndarray] | None,
    title: str = "Removal-time estimator (appendix C CNN)",
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 5), dpi=110)
    if cv is not None:
        ax.scatter(cv[0], cv[1], s=14, c="0.65", label="cross-validation (out of fold)")
    ax.scatter(
        test[0], test[1], s=22, c="tab:blue", label="held-out split" if cv else "out of fold"
    )
    values = np.concatenate([test[0], test[1]] + ([cv[0], cv[1]] if cv is not None else []))
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    pad = 0.05 * (hi - lo + 1e-9)
    ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k--", lw=1, label="predicted = true")
    ax.set_xlim(lo - pad, hi + pad)
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlabel("true removal time c [s]")
    ax.set_ylabel("predicted removal time ĉ [s]")
    ax.set_title(title)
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
    target = params.cost.target
    times = ok[target].to_numpy(dtype=float)
    index = ok["sample_index"].to_numpy()
    out = output_paths(root, tier)
    n_cv = cfg.cv_folds if cfg.cv_folds >= 2 and len(ok) >= cfg.cv_folds else 0
    wall0 = time.perf_counter()
    features = feature_matrix(ok, masks)
    table = _compare_families(ok, masks, features, params, cfg, n_cv, out, tier) if n_cv else None
    if params.cost.model != "cnn":
        metrics, outputs = _train_features(ok, masks, features, table, params, root, out, tier)
        metrics["n_failed_left_out"] = int(len(mine) - len(ok))
    else:
        metrics = _train_cnn(masks, times, index, ok, mine, params, cfg, res[0], out, tier)
        outputs = [out[k] for k in ("checkpoint", "metrics", "scatter")]
    metrics["train_wall_s"] = time.perf_counter() - wall0
    if n_cv and params.cost.model == "cnn":
        outputs.append(out["estimators"])
    write_meta(
        ArtifactPaths(root),
        stage_id(STAGE, tier),
        params,
        [data_path],
        outputs,
        {k: v for k, v in metrics.items() if k not in ("test_sample_index", "train_cost")},
    )
    return metrics


#: The families every train-cost compares (``cost.model``'s is added when not among them).
COMPARED: tuple[str, ...] = (
    *("mean", "linear_baseline", "linear_lengths", "linear", "gbt", "cnn", "cnn_features"),
)


def _compare_families(
    ok: Any,
    masks: np.ndarray,
    features: np.ndarray,
    params: Params,
    cfg: Any,
    n_cv: int,
    out: dict,
    tier: str,
) -> Any:
    """Every family on the same folds and learning-curve sizes; the table and the curves.

    Returns:
        The :class:`~namo_cli.cost.comparison.Comparison`.
    """
    import dataclasses

    families = COMPARED + tuple(f for f in (params.cost.model,) if f not in COMPARED)
    ccfg = ComparisonConfig(
        folds=n_cv,
        seed=params.seed,
        target=params.cost.target,
        network_max_n=cfg.network_max_n or None,
    )
    fcfg = FamilyConfig(seed=params.seed, threads=cfg.torch_threads, cnn=dataclasses.replace(cfg))
    fits = n_cv * len(families) * 8
    with progress_bar(f"estimators ({tier})", fits) as advance:
        result = compare(ok, masks, features, families, ccfg, fcfg, on_fit=lambda *_: advance(1))
    table = result.table
    write_parquet(out["estimators"], table)
    write_text(
        out["estimators"].with_suffix(".md"),
        f"# Removal-time estimators, {tier} tier ({n_cv}-fold, target {params.cost.target})\n\n"
        + markdown_table(table)
        + "\n",
    )
    plot_learning_curves(
        table, out["estimators"].with_suffix(".png"), f"Removal-time estimators, {tier} tier"
    )
    return result


def _train_features(
    ok: Any,
    masks: np.ndarray,
    features: np.ndarray,
    comparison: Any,
    params: Params,
    root: Path,
    out: dict,
    tier: str,
) -> tuple[dict[str, Any], list[Path]]:
    """Fit every savable family on all samples and save each; metrics of ``cost.model``.

    Returns:
        The metrics (cross-validated figures of ``cost.model`` from the comparison's
        folds at the full size; the family cross-validation ranks first) and the files.
    """
    model, target = params.cost.model, params.cost.target
    y = ok[target].to_numpy(dtype=float)
    paths, suffix = ArtifactPaths(root), tier_spec(tier).file_suffix
    families = [f for f in (*COMPARED, model) if f in SAVABLE_FAMILIES]
    written: list[Path] = []
    for family in dict.fromkeys(families):
        fitted = make_model(family, FamilyConfig(seed=params.seed)).fit(features, masks, y)
        estimator = FeatureRemovalTime(
            family, fitted, target, params.cost.mask_px, params.cost.mask_resolution_m
        )
        path = paths.cost_model(family, suffix)
        estimator.save(path, {"tier": tier, "n_train": int(len(ok))})
        written.append(path)
    metrics: dict[str, Any] = {
        "tier": tier,
        "model": model,
        "target": target,
        "n_train": int(len(ok)),
        "n_test": 0,
        "mean_time_s": float(y.mean()),
        "target_ratio": 0.75,
    }
    if comparison is not None:
        table = comparison.table
        n = int(table["n"].max())
        mine = table[(table["family"] == model) & (table["n"] == n)]
        pooled = mine[mine["fold"] == POOLED].iloc[0]
        metrics["cross_validation"] = {
            "d_abs": float(pooled["d_abs_s"]),
            "d_avg": float(pooled["d_avg_s"]),
            "ratio": float(pooled["ratio"]),
            "folds": [
                {
                    "fold": int(r.fold),
                    "n_test": int(r.n_test),
                    "d_abs": r.d_abs_s,
                    "d_avg": r.d_avg_s,
                }
                for r in mine[mine["fold"] != POOLED].itertuples()
            ],
        }
        metrics.update(
            d_abs=float(pooled["d_abs_s"]),
            d_avg=float(pooled["d_avg_s"]),
            ratio_d_abs_d_avg=float(pooled["ratio"]),
            best_by_cross_validation=best_family(table),
        )
        pred = comparison.predictions
        oof = pred[(pred["family"] == model) & (pred["n"] == n)]
        _scatter(
            out["scatter"],
            (oof["y_s"].to_numpy(), oof["predicted_s"].to_numpy()),
            None,
            f"Removal-time estimator ({model}, out of fold)",
        )
        written += [out["scatter"], out["estimators"]]
    write_json(out["metrics"], metrics)
    return metrics, [*written, out["metrics"]]


def _train_cnn(
    masks: np.ndarray,
    times: np.ndarray,
    index: np.ndarray,
    ok: Any,
    mine: Any,
    params: Params,
    cfg: Any,
    resolution_m: float,
    out: dict,
    tier: str,
) -> dict[str, Any]:
    """Appendix C's network: 80/20 split by seed, k-fold cross-validation."""
    import dataclasses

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
    save_checkpoint(out["checkpoint"], checkpoint(trained, resolution_m, tier, len(train)))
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
        "train_cost": dataclasses.asdict(cfg),
    }
    if cv is not None:
        cv_pred = cv.pop("predicted_s")
        metrics["cross_validation"] = cv
    metrics["model"] = "cnn"
    write_json(out["metrics"], metrics)
    _scatter(out["scatter"], (times[test], test_pred), (times, cv_pred) if cv is not None else None)
    return metrics

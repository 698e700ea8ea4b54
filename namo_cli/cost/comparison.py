"""Removal-time model families compared on the same folds (issue 12).

* **Folds**: a sample's fold is ``hash(seed, sample_index) mod K`` (splitmix64): a function
  of the sample alone, not of row order nor of which other samples are in the dataset, so
  a larger dataset of the same seed keeps every old sample in its fold, and every family
  and every learning-curve size sees the same folds. Fold sizes vary a little
  (binomial) around ``n / K``.
* **Learning curves**: the subset of size ``n`` is the ``n`` samples of smallest
  ``hash(seed, salt, sample_index)``: nested (the 50 lie inside the 100), the same for
  every family. Sizes ``cfg.sizes`` up to the dataset's size, and the whole dataset.
* **Metrics** (eq. 5): ``d_abs_s``, the mean absolute error of the out-of-fold
  predictions [s]; ``d_avg_s``, that of the training fold's mean (the ``mean`` family's
  D_abs, what the paper calls D_avg) [s]; ``ratio = d_abs_s / d_avg_s``. Per fold
  (``fold`` 0..K-1) and pooled over every out-of-fold prediction (``fold = -1``).
* **Noise floor** (:func:`noise_floor`): where one situation was run k times under
  different noise seeds, the D_abs of predicting each run by its situation's mean: what no
  estimator of the expected time can beat.

Only ``fit_wall_s`` is wall-clock; every other figure is a function of the data, the
seeds and the configs.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from namo_cli.artifacts import atomic_path
from namo_cli.cost.families import FAMILIES, NETWORK_FAMILIES, FamilyConfig, make_model
from namo_cli.cost.features import feature_matrix

#: Salts of the fold and subsample hashes (streams of their own).
FOLD_SALT = 0xF01D
SUBSAMPLE_SALT = 0x5AB5
#: Columns of the tidy result table.
TABLE_COLUMNS: tuple[str, ...] = (
    *("target", "family", "n", "fold", "n_train", "n_test"),
    *("d_abs_s", "d_avg_s", "ratio", "fit_wall_s"),
)
#: Fold value of the pooled rows.
POOLED = -1

_M64 = (1 << 64) - 1


@dataclass(frozen=True)
class ComparisonConfig:
    """What the comparison runs.

    Attributes:
        folds: K of the cross-validation.
        seed: Seed of the folds, the subsamples and every fit.
        sizes: Learning-curve sizes (those above the dataset's size are dropped; the whole
            dataset is always added).
        target: Dataset column predicted [s] (``total_s``: planning + execution, as the
            decision uses it; ``execution_s``: simulated time only).
        network_max_n: Largest size the network families are trained at (None: all);
            CPU time grows with n.
    """

    folds: int = 5
    seed: int = 0
    sizes: tuple[int, ...] = (50, 100, 200, 500, 1000, 2000, 5000, 10000)
    target: str = "total_s"
    network_max_n: int | None = None


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`.

    Attributes:
        table: Tidy metrics, :data:`TABLE_COLUMNS`: one row per (family, n, fold) and one
            pooled row (``fold == -1``) per (family, n), whose ``n_train`` is the folds'
            mean training size and ``fit_wall_s`` their sum.
        predictions: Out-of-fold predictions: ``family, n, sample_index, fold, y_s,
            predicted_s, mean_s`` (``mean_s``: the training fold's mean).
    """

    table: pd.DataFrame
    predictions: pd.DataFrame

    def pooled(self) -> pd.DataFrame:
        """The pooled rows of :attr:`table`."""
        return self.table[self.table["fold"] == POOLED].reset_index(drop=True)


@dataclass(frozen=True)
class NoiseFloor:
    """The noise floor of repeated situations (:func:`noise_floor`).

    Attributes:
        d_abs_s: Mean over runs of ``|y - mean of its situation's runs|`` [s].
        d_abs_unbiased_s: The same with each group's term scaled by ``sqrt(k/(k-1))``
            (the in-group mean includes the run itself and sits closer to it than the
            expected time does; exact for Gaussian noise) [s].
        d_avg_s: Mean over the same runs of ``|y - mean of all of them|`` [s].
        n_groups: Situations with at least two runs.
        n_runs: Their runs.
    """

    d_abs_s: float
    d_abs_unbiased_s: float
    d_avg_s: float
    n_groups: int
    n_runs: int

    @property
    def ratio(self) -> float:
        """``d_abs_unbiased_s / d_avg_s``: the floor of D_abs / D_avg."""
        return self.d_abs_unbiased_s / self.d_avg_s if self.d_avg_s > 0 else math.nan


def _splitmix64(x: np.ndarray) -> np.ndarray:
    """The splitmix64 finaliser on ``uint64`` arrays (wrapping arithmetic)."""
    with np.errstate(over="ignore"):
        x = x + np.uint64(0x9E3779B97F4A7C15)
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return x ^ (x >> np.uint64(31))


def sample_hash(sample_index: np.ndarray, seed: int, salt: int) -> np.ndarray:
    """``(N,) uint64``: a hash of ``(seed, salt, sample_index)`` per sample."""
    key = _splitmix64(np.array([(int(seed) & _M64) ^ ((int(salt) << 32) & _M64)], np.uint64))
    idx = np.asarray(sample_index, dtype=np.int64).astype(np.uint64)
    with np.errstate(over="ignore"):
        return _splitmix64(_splitmix64(idx ^ key))


def fold_of(sample_index: np.ndarray, k: int, seed: int) -> np.ndarray:
    """``(N,) int``: the cross-validation fold (0..k-1) of each sample."""
    if k < 2:
        raise ValueError(f"cross-validation needs at least 2 folds, got {k}")
    return (sample_hash(sample_index, seed, FOLD_SALT) % np.uint64(k)).astype(np.int64)


def subsample(sample_index: np.ndarray, n: int, seed: int) -> np.ndarray:
    """Row positions (sorted) of the learning-curve subset of size ``n`` (nested in ``n``)."""
    h = sample_hash(sample_index, seed, SUBSAMPLE_SALT)
    order = np.lexsort((np.asarray(sample_index), h))  # ties (never, in practice) by index
    return np.sort(order[: min(n, len(order))])


def curve_sizes(n_total: int, sizes: Sequence[int]) -> list[int]:
    """The learning-curve sizes for a dataset of ``n_total`` samples (ascending)."""
    return sorted({s for s in sizes if s < n_total} | {n_total})


def _mae(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.abs(np.asarray(a) - np.asarray(b)))) if len(a) else math.nan


def _ratio(d_abs: float, d_avg: float) -> float:
    return d_abs / d_avg if d_avg > 0 else math.nan


def compare(
    frame: pd.DataFrame,
    masks: np.ndarray,
    features: np.ndarray | None = None,
    families: Sequence[str] = tuple(FAMILIES),
    cfg: ComparisonConfig | None = None,
    family_cfg: FamilyConfig | None = None,
    on_fit: Callable[[str, int, int], None] | None = None,
) -> Comparison:
    """K-fold cross-validation of every family, at every learning-curve size.

    Args:
        frame: The samples (successful removals of one tier): columns ``sample_index``
            (unique) and ``cfg.target``.
        masks: ``(N, 3, px, px) bool`` their masks, row order.
        features: ``(N, len(FEATURE_NAMES))`` their features; None computes them with
            :func:`namo_cli.cost.features.feature_matrix` (default config).
        families: Family names (:data:`~namo_cli.cost.families.FAMILIES`).
        cfg: Folds, seed, sizes, target; defaults when None.
        family_cfg: Hyper-parameters; its ``seed`` is replaced by ``cfg.seed + 1 + fold``.
        on_fit: Called with ``(family, n, fold)`` after each fit.

    Raises:
        ValueError: Unknown family, duplicate sample indices, or inputs of other lengths.
    """
    cfg = cfg or ComparisonConfig()
    family_cfg = family_cfg or FamilyConfig()
    unknown = [f for f in families if f not in FAMILIES]
    if unknown:
        raise ValueError(f"unknown families {unknown}; known: {list(FAMILIES)}")
    index = frame["sample_index"].to_numpy(dtype=np.int64)
    if len(np.unique(index)) != len(index):
        raise ValueError("compare: duplicate sample_index values")
    if len(masks) != len(frame) or (features is not None and len(features) != len(frame)):
        raise ValueError("compare: frame, masks and features differ in length")
    if features is None:
        features = feature_matrix(frame, masks)
    y = frame[cfg.target].to_numpy(dtype=float)
    folds_all = fold_of(index, cfg.folds, cfg.seed)
    rows: list[dict[str, object]] = []
    preds: list[pd.DataFrame] = []
    for n in curve_sizes(len(frame), cfg.sizes):
        sub = subsample(index, n, cfg.seed)
        fold = folds_all[sub]
        for name in families:
            if name in NETWORK_FAMILIES and cfg.network_max_n is not None and n > cfg.network_max_n:
                continue
            pred = np.full(len(sub), np.nan)
            mean = np.full(len(sub), np.nan)
            for f in range(cfg.folds):
                test, train = sub[fold == f], sub[fold != f]
                if len(test) == 0 or len(train) < 2:
                    continue
                model = make_model(name, dataclasses.replace(family_cfg, seed=cfg.seed + 1 + f))
                t0 = time.perf_counter()
                model.fit(features[train], masks[train], y[train])
                p = model.predict(features[test], masks[test])
                wall = time.perf_counter() - t0
                pred[fold == f], mean[fold == f] = p, float(np.mean(y[train]))
                d_abs, d_avg = (
                    _mae(p, y[test]),
                    _mae(np.full(len(test), np.mean(y[train])), y[test]),
                )
                rows.append(
                    dict(
                        target=cfg.target, family=name, n=n, fold=f, n_train=len(train),
                        n_test=len(test), d_abs_s=d_abs, d_avg_s=d_avg,
                        ratio=_ratio(d_abs, d_avg), fit_wall_s=wall,
                    )
                )  # fmt: skip
                if on_fit is not None:
                    on_fit(name, n, f)
            done = ~np.isnan(pred)
            d_abs, d_avg = _mae(pred[done], y[sub][done]), _mae(mean[done], y[sub][done])
            mine = [r for r in rows if r["family"] == name and r["n"] == n]
            wall = sum(float(r["fit_wall_s"]) for r in mine)
            n_train = round(float(np.mean([r["n_train"] for r in mine]))) if mine else 0
            rows.append(
                dict(
                    target=cfg.target, family=name, n=n, fold=POOLED, n_train=n_train,
                    n_test=int(done.sum()), d_abs_s=d_abs, d_avg_s=d_avg,
                    ratio=_ratio(d_abs, d_avg), fit_wall_s=wall,
                )
            )  # fmt: skip
            preds.append(
                pd.DataFrame(
                    dict(
                        family=name, n=n, sample_index=index[sub][done], fold=fold[done],
                        y_s=y[sub][done], predicted_s=pred[done], mean_s=mean[done],
                    )
                )
            )  # fmt: skip
    table = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    predictions = pd.concat(preds, ignore_index=True) if preds else pd.DataFrame()
    return Comparison(table, predictions)


def noise_floor(frame: pd.DataFrame, group_col: str, target: str = "total_s") -> NoiseFloor:
    """The D_abs of predicting each run by the mean of its situation's runs.

    Args:
        frame: Runs: one row each, ``group_col`` naming the situation (the same situation
            run under different noise seeds), ``target`` its time [s].
        group_col: Column identifying the situation.
        target: Time column [s].

    Returns:
        The floor over the situations with at least two runs (NaN figures when none).
    """
    y = frame[target].to_numpy(dtype=float)
    groups = frame[group_col].to_numpy()
    _, inverse, counts = np.unique(groups, return_inverse=True, return_counts=True)
    k = counts[inverse]
    keep = k >= 2
    if not keep.any():
        return NoiseFloor(math.nan, math.nan, math.nan, 0, 0)
    sums = np.bincount(inverse, weights=y)
    dev = np.abs(y - sums[inverse] / k)[keep]
    scale = np.sqrt(k[keep] / (k[keep] - 1.0))
    y_kept = y[keep]
    return NoiseFloor(
        d_abs_s=float(dev.mean()),
        d_abs_unbiased_s=float((dev * scale).mean()),
        d_avg_s=float(np.mean(np.abs(y_kept - y_kept.mean()))),
        n_groups=int((counts >= 2).sum()),
        n_runs=int(keep.sum()),
    )


def best_family(table: pd.DataFrame, exclude: Sequence[str] = ("mean",)) -> str:
    """The family of lowest pooled D_abs at the largest n every candidate was run at."""
    pooled = table[(table["fold"] == POOLED) & ~table["family"].isin(list(exclude))]
    n = pooled.groupby("family")["n"].max().min()
    at = pooled[pooled["n"] == n].sort_values(["d_abs_s", "family"], kind="stable")
    return str(at["family"].iloc[0])


def markdown_table(table: pd.DataFrame, noise: NoiseFloor | None = None) -> str:
    """One line per family at its largest n: pooled D_abs, D_avg, their ratio, the per-fold
    ratios' range; with ``noise``, the floor [s] and D_abs over it."""
    pooled = table[table["fold"] == POOLED]
    head = ["family", "n", "D_abs [s]", "D_avg [s]", "D_abs/D_avg", "folds D_abs/D_avg"]
    if noise is not None:
        head += ["noise floor [s]", "D_abs/floor"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for family in dict.fromkeys(pooled["family"]):
        mine = pooled[pooled["family"] == family]
        r = mine[mine["n"] == mine["n"].max()].iloc[0]
        per = table[(table["family"] == family) & (table["n"] == r["n"]) & (table["fold"] >= 0)]
        cells = [
            str(family),
            str(int(r["n"])),
            f"{r['d_abs_s']:.3f}",
            f"{r['d_avg_s']:.3f}",
            f"{r['ratio']:.3f}",
            f"{per['ratio'].min():.2f}-{per['ratio'].max():.2f}",
        ]
        if noise is not None:
            floor = noise.d_abs_unbiased_s
            cells += [f"{floor:.3f}", f"{r['d_abs_s'] / floor:.2f}" if floor > 0 else "nan"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def learning_curve_markdown(table: pd.DataFrame) -> str:
    """Pooled D_abs/D_avg per family (rows) and n (columns); ``-`` where not run."""
    pooled = table[table["fold"] == POOLED]
    sizes = sorted(set(pooled["n"].tolist()))
    head = ["family", *(f"n={n}" for n in sizes)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for family in dict.fromkeys(pooled["family"]):
        mine = pooled[pooled["family"] == family].set_index("n")["ratio"]
        cells = [f"{mine[n]:.3f}" if n in mine.index else "-" for n in sizes]
        lines.append("| " + " | ".join([str(family), *cells]) + " |")
    return "\n".join(lines) + "\n"


def plot_learning_curves(
    table: pd.DataFrame, path: Path, title: str = "", noise: NoiseFloor | None = None
) -> None:
    """Learning curves to a PNG: pooled D_abs [s] and D_abs/D_avg against n, per family;
    the noise floor as a dashed line when given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    pooled = table[table["fold"] == POOLED].sort_values("n")
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), dpi=110)
    for family in dict.fromkeys(pooled["family"]):
        mine = pooled[pooled["family"] == family]
        for ax, col in zip(axes, ("d_abs_s", "ratio"), strict=True):
            ax.plot(mine["n"], mine[col], marker="o", ms=4, label=str(family))
    if noise is not None and noise.n_runs:
        axes[0].axhline(noise.d_abs_unbiased_s, color="k", ls="--", lw=1, label="noise floor")
        axes[1].axhline(noise.ratio, color="k", ls="--", lw=1, label="noise floor")
    axes[1].axhline(1.0, color="0.6", ls=":", lw=1)
    sizes = sorted(set(pooled["n"].tolist()))
    for ax, label in zip(axes, ("pooled D_abs [s]", "pooled D_abs / D_avg"), strict=True):
        ax.set_xscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("training + test samples n (K-fold)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)

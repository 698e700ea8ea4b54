"""Removal-time model families behind one interface, for an honest comparison (issue 12).

Every family learns ``c`` (the removal time [s], e.g. ``total_s``) from the same inputs:
``features`` ``(N, len(FEATURE_NAMES))`` float in :data:`~.features.FEATURE_NAMES` order
(:func:`~.features.feature_matrix`) and ``masks`` ``(N, 3, px, px) bool``
(:mod:`.masks`); each uses the part it needs (``None`` is accepted for the other).

==================  ====================================================================
``mean``            the training mean (the paper's D_avg predictor)
``linear``          ridge regression on the standardised features (alpha by
                    leave-one-out among ``ridge_alphas``)
``linear_baseline`` the same on ``stock_move_m`` and ``robot_box_m`` only: issue 12's
                    three-parameter line, which already beat the paper's CNN
``linear_lengths``  the same on the two planned lengths only (``nav_length_m``,
                    ``pull_length_m``): time = a + b nav + c pull, the fewest parameters
``linear_geom``     the same on :data:`~.features.GEOMETRY_FEATURES` only (no motion plan)
``gbt``             LightGBM's gradient-boosted trees on the features
``gbt_geom``        the same on the geometry features only
``cnn``             appendix C's CNN as printed (:mod:`.net`, trained by
                    :func:`~.training.train_cost_net`)
``cnn_features``    the same CNN with the standardised features joined to its flattened
                    convolution output, before FC(1)
==================  ====================================================================

**Determinism**: the networks and the ridge fit run under :func:`deterministic`:
``torch.manual_seed`` (inside the training loop), ``torch.use_deterministic_algorithms``,
``threads`` torch intra-op threads and as many OpenMP/BLAS threads (threadpoolctl),
restored after; LightGBM gets ``seed``, ``deterministic`` and ``threads``. Two fits on
the same data give identical predictions.

**Saving** (:data:`SAVABLE_FAMILIES`): the feature families write their fitted state as
JSON-safe data (``to_dict``; the trees as LightGBM's model text) and
:func:`model_from_dict` reads it back; nothing is unpickled.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np
import torch
from torch import nn

from namo_cli.cost.features import FEATURE_NAMES, GEOMETRY_FEATURES
from namo_cli.cost.net import CostNet
from namo_cli.cost.training import dihedral, torch_threads, train_cost_net
from namo_cli.errors import ParamsError
from namo_cli.params import TrainCostParams

#: The planned path lengths, the two inputs of ``linear_lengths``.
LENGTH_FEATURES: tuple[str, ...] = ("nav_length_m", "pull_length_m")
#: Issue 12's linear baseline: stock move and robot-to-box distance, no plan, no map.
BASELINE_FEATURES: tuple[str, ...] = ("stock_move_m", "robot_box_m")


class RemovalTimeModel(Protocol):
    """A removal-time model: fit on situations with known times, predict times [s]."""

    name: str

    def fit(
        self, features: np.ndarray | None, masks: np.ndarray | None, y_s: np.ndarray
    ) -> RemovalTimeModel:
        """Learn from ``(N, F)`` features and/or ``(N, 3, px, px)`` masks and ``(N,)`` times [s].

        Returns:
            ``self``, fitted.
        """
        ...

    def predict(self, features: np.ndarray | None, masks: np.ndarray | None) -> np.ndarray:
        """``(N,)`` predicted removal times [s]."""
        ...


@dataclass(frozen=True)
class FamilyConfig:
    """Hyper-parameters of every family (one frozen value, so a comparison is one config).

    Attributes:
        seed: Seed of every random choice of a fit (initialisation, batching, trees).
        threads: torch and OpenMP/BLAS threads during a fit and a prediction.
        ridge_alphas: Ridge penalties tried (leave-one-out picks one), on standardised
            features.
        gbt_max_iter: Boosting rounds (no early stopping: it would hold out a seeded split).
        gbt_learning_rate: Shrinkage of each round.
        gbt_max_leaf_nodes: Leaves per tree.
        gbt_min_samples_leaf: Fewest samples in a leaf (small data: 5, not LightGBM's 20).
        gbt_l2: L2 penalty on leaf values.
        gbt_loss: ``squared_error`` predicts the expected time (what the decision adds),
            ``absolute_error`` the median.
        cnn: Training of both CNN families: epochs, lr, batch size, loss, augmentation
            (``train_cost.*``; ``torch_threads`` is replaced by ``threads``).
    """

    seed: int = 0
    threads: int = 1
    ridge_alphas: tuple[float, ...] = (1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0)
    gbt_max_iter: int = 200
    gbt_learning_rate: float = 0.05
    gbt_max_leaf_nodes: int = 15
    gbt_min_samples_leaf: int = 5
    gbt_l2: float = 1.0
    gbt_loss: Literal["squared_error", "absolute_error"] = "squared_error"
    cnn: TrainCostParams = field(default_factory=TrainCostParams)


@contextlib.contextmanager
def deterministic(threads: int) -> Iterator[None]:
    """Deterministic torch algorithms and ``threads`` torch and OpenMP/BLAS threads for the
    block; the previous settings are restored after."""
    from threadpoolctl import threadpool_limits

    previous = torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    try:
        with torch_threads(threads), threadpool_limits(limits=threads):
            yield
    finally:
        torch.use_deterministic_algorithms(previous)


def _columns(names: tuple[str, ...]) -> np.ndarray:
    return np.array([FEATURE_NAMES.index(n) for n in names], dtype=int)


def _need(x: np.ndarray | None, what: str, model: str) -> np.ndarray:
    if x is None:
        raise ValueError(f"{model} needs {what}")
    return np.asarray(x)


class MeanModel:
    """Always the training mean [s]."""

    def __init__(self, cfg: FamilyConfig, name: str = "mean") -> None:
        self.name = name
        self.mean_s = float("nan")

    def fit(
        self, features: np.ndarray | None, masks: np.ndarray | None, y_s: np.ndarray
    ) -> MeanModel:
        self.mean_s = float(np.mean(y_s))
        return self

    def predict(self, features: np.ndarray | None, masks: np.ndarray | None) -> np.ndarray:
        n = len(features) if features is not None else len(_need(masks, "inputs", self.name))
        return np.full(n, self.mean_s)

    def to_dict(self) -> dict[str, Any]:
        """The fitted state as JSON-safe data (:func:`model_from_dict` reads it)."""
        return {"mean_s": self.mean_s}

    def load_state(self, state: dict[str, Any]) -> MeanModel:
        self.mean_s = float(state["mean_s"])
        return self


class LinearModel:
    """Ridge regression on standardised features (NaN imputed by the training median).

    scikit-learn fits it (alpha by leave-one-out among ``ridge_alphas``); the prediction
    is the fitted affine map in numpy, so a saved model is a few numbers in JSON.
    """

    def __init__(
        self, cfg: FamilyConfig, names: tuple[str, ...] = FEATURE_NAMES, name: str = "linear"
    ) -> None:
        self.name, self.cfg, self.names = name, cfg, names
        self._cols = _columns(names)
        self.fill = self.mean = self.scale = self.coef = np.zeros(len(names))
        self.intercept_s = float("nan")

    def fit(
        self, features: np.ndarray | None, masks: np.ndarray | None, y_s: np.ndarray
    ) -> LinearModel:
        from sklearn.impute import SimpleImputer
        from sklearn.linear_model import RidgeCV
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        x = _need(features, "features", self.name)[:, self._cols]
        imputer = SimpleImputer(strategy="median", keep_empty_features=True)
        scaler, ridge = StandardScaler(), RidgeCV(alphas=self.cfg.ridge_alphas)
        with deterministic(self.cfg.threads):
            make_pipeline(imputer, scaler, ridge).fit(x, np.asarray(y_s, dtype=float))
        self.fill = np.asarray(imputer.statistics_, dtype=float)
        self.mean, self.scale = np.asarray(scaler.mean_), np.asarray(scaler.scale_)
        self.coef, self.intercept_s = np.asarray(ridge.coef_), float(ridge.intercept_)
        return self

    def predict(self, features: np.ndarray | None, masks: np.ndarray | None) -> np.ndarray:
        x = np.asarray(_need(features, "features", self.name), dtype=float)[:, self._cols]
        x = np.where(np.isnan(x), self.fill, x)
        return ((x - self.mean) / self.scale) @ self.coef + self.intercept_s

    def to_dict(self) -> dict[str, Any]:
        """The fitted state as JSON-safe data (:func:`model_from_dict` reads it)."""
        arrays = {k: getattr(self, k).tolist() for k in ("fill", "mean", "scale", "coef")}
        return {**arrays, "intercept_s": self.intercept_s}

    def load_state(self, state: dict[str, Any]) -> LinearModel:
        for k in ("fill", "mean", "scale", "coef"):
            value = np.asarray(state[k], dtype=float)
            if value.shape != (len(self.names),) or not np.isfinite(value).all():
                raise ValueError(f"bad {k} for {len(self.names)} features")
            setattr(self, k, value)
        self.intercept_s = float(state["intercept_s"])
        return self


class _NullLogger:
    """LightGBM's log sink: its messages (a bad model file's ``[Fatal]`` line among them)
    would break the one-line error; the exception it raises says the same."""

    def info(self, msg: str) -> None:
        pass

    def warning(self, msg: str) -> None:
        pass


def _quiet_lightgbm() -> Any:
    import lightgbm

    lightgbm.register_logger(_NullLogger())
    return lightgbm


class GbtModel:
    """Gradient-boosted trees (LightGBM) on the features, NaN handled natively.

    LightGBM, not scikit-learn's HistGradientBoostingRegressor: its model has a
    documented text format (``model_to_string``), so the estimator ``ours`` uses is
    saved and loaded without pickle; ``deterministic`` with row-wise histograms and
    ``threads`` threads makes two fits on the same data identical.
    """

    def __init__(
        self, cfg: FamilyConfig, names: tuple[str, ...] = FEATURE_NAMES, name: str = "gbt"
    ) -> None:
        self.name, self.cfg, self.names = name, cfg, names
        self._cols = _columns(names)
        self._booster: Any = None

    def fit(
        self, features: np.ndarray | None, masks: np.ndarray | None, y_s: np.ndarray
    ) -> GbtModel:
        lightgbm = _quiet_lightgbm()
        c = self.cfg
        x = _need(features, "features", self.name)[:, self._cols]
        params = {
            "objective": "regression" if c.gbt_loss == "squared_error" else "regression_l1",
            "learning_rate": c.gbt_learning_rate,
            "num_leaves": c.gbt_max_leaf_nodes,
            "min_data_in_leaf": c.gbt_min_samples_leaf,
            "lambda_l2": c.gbt_l2,
            "seed": c.seed,
            "num_threads": c.threads,
            "deterministic": True,
            "force_row_wise": True,
            "verbose": -1,
        }
        data = lightgbm.Dataset(x, np.asarray(y_s, dtype=float), params={"verbose": -1})
        self._booster = lightgbm.train(params, data, num_boost_round=c.gbt_max_iter)
        return self

    def predict(self, features: np.ndarray | None, masks: np.ndarray | None) -> np.ndarray:
        x = np.asarray(_need(features, "features", self.name), dtype=float)[:, self._cols]
        return np.asarray(self._booster.predict(x, num_threads=self.cfg.threads), dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """The fitted trees in LightGBM's text format (:func:`model_from_dict` reads it)."""
        return {"lightgbm_model": self._booster.model_to_string()}

    def load_state(self, state: dict[str, Any]) -> GbtModel:
        from namo_cli.quiet import quiet_c_output

        lightgbm = _quiet_lightgbm()
        try:
            # its C parser prints a bad file's [Fatal] line itself; the exception says it
            with quiet_c_output():
                booster = lightgbm.Booster(model_str=str(state["lightgbm_model"]))
        except lightgbm.basic.LightGBMError as exc:
            raise ValueError(f"not LightGBM model text ({exc})") from None
        if booster.num_feature() != len(self.names):
            raise ValueError(f"trees over {booster.num_feature()} features, not {len(self.names)}")
        self._booster = booster
        return self


def _cnn_params(cfg: FamilyConfig) -> TrainCostParams:
    return dataclasses.replace(cfg.cnn, torch_threads=cfg.threads)


class CnnModel:
    """Appendix C's CNN on the masks, trained by :func:`~.training.train_cost_net`."""

    def __init__(self, cfg: FamilyConfig, name: str = "cnn") -> None:
        self.name, self.cfg = name, cfg
        self._trained = None

    def fit(
        self, features: np.ndarray | None, masks: np.ndarray | None, y_s: np.ndarray
    ) -> CnnModel:
        m = _need(masks, "masks", self.name)
        with deterministic(self.cfg.threads):
            self._trained = train_cost_net(
                m, np.asarray(y_s, dtype=float), _cnn_params(self.cfg), self.cfg.seed
            )
        return self

    def predict(self, features: np.ndarray | None, masks: np.ndarray | None) -> np.ndarray:
        with deterministic(self.cfg.threads):
            return self._trained.predict_s(_need(masks, "masks", self.name))


class CostNetWithFeatures(nn.Module):
    """Appendix C's CNN with ``n_features`` scalars joined to the flattened convolution
    output, so FC(1) takes ``flat_dim + n_features`` inputs; otherwise the same layers.

    Args:
        n_features: Number of (standardised) scalar features.
        mask_px: Side of the input masks [px].
        in_channels: Number of masks (3).
    """

    def __init__(self, n_features: int, mask_px: int = 40, in_channels: int = 3) -> None:
        super().__init__()
        self.net = CostNet(mask_px=mask_px, in_channels=in_channels)
        first = self.net.head[0]
        self.net.head[0] = nn.Linear(self.net.flat_dim + n_features, first.out_features)
        self.n_features = n_features

    def forward(self, masks: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        """``(N, 3, px, px)`` masks and ``(N, F)`` features -> ``(N,)`` normalised times."""
        z = torch.flatten(self.net.features(masks), 1)
        return self.net.head(torch.cat([z, features], dim=1)).squeeze(1)


class CnnFeaturesModel:
    """:class:`CostNetWithFeatures`, trained like :func:`~.training.train_cost_net` (Adam,
    standardised target, the same loss, batches and augmentation: the features are
    invariant under the 8 rotations/flips, the masks are transformed)."""

    def __init__(
        self, cfg: FamilyConfig, names: tuple[str, ...] = FEATURE_NAMES, name: str = "cnn_features"
    ) -> None:
        self.name, self.cfg, self.names = name, cfg, names
        self._cols = _columns(names)
        self._net: CostNetWithFeatures | None = None
        self._x_mean = self._x_std = np.zeros(0)
        self._fill = np.zeros(0)
        self.target_mean_s = 0.0
        self.target_std_s = 1.0
        self.losses: list[float] = []

    def _standardise(self, features: np.ndarray) -> torch.Tensor:
        x = np.asarray(features, dtype=float)[:, self._cols]
        x = np.where(np.isnan(x), self._fill, x)
        return torch.from_numpy(((x - self._x_mean) / self._x_std).astype(np.float32))

    def fit(
        self, features: np.ndarray | None, masks: np.ndarray | None, y_s: np.ndarray
    ) -> CnnFeaturesModel:
        f = _need(features, "features", self.name)[:, self._cols]
        m = _need(masks, "masks", self.name)
        cfg = _cnn_params(self.cfg)
        y_s = np.asarray(y_s, dtype=float)
        self._fill = np.nan_to_num(np.nanmedian(f, axis=0)) if len(f) else np.zeros(f.shape[1])
        f = np.where(np.isnan(f), self._fill, f)
        self._x_mean = f.mean(axis=0)
        self._x_std = np.where(f.std(axis=0) > 1e-12, f.std(axis=0), 1.0)
        self.target_mean_s = float(np.mean(y_s))
        self.target_std_s = float(np.std(y_s)) or 1.0
        with deterministic(self.cfg.threads):
            self._net, self.losses = self._train(m, features, y_s, cfg)
        return self

    def _train(
        self, masks: np.ndarray, features: np.ndarray, y_s: np.ndarray, cfg: TrainCostParams
    ) -> tuple[CostNetWithFeatures, list[float]]:
        seed = self.cfg.seed
        torch.manual_seed(seed)
        gen = torch.Generator().manual_seed(seed)
        x = torch.from_numpy(np.ascontiguousarray(masks, dtype=np.float32))
        f = self._standardise(features)
        y = torch.from_numpy(((y_s - self.target_mean_s) / self.target_std_s).astype(np.float32))
        net = CostNetWithFeatures(
            len(self._cols), mask_px=masks.shape[-1], in_channels=masks.shape[1]
        )
        opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        loss_fn = nn.L1Loss() if cfg.loss == "l1" else nn.MSELoss()
        n, losses = len(y), []
        net.train()
        for _ in range(cfg.epochs):
            perm = torch.randperm(n, generator=gen)
            total = 0.0
            for lo in range(0, n, cfg.batch_size):
                idx = perm[lo : lo + cfg.batch_size]
                if len(idx) < 2 and n > 1:
                    continue  # BatchNorm needs two samples to train on
                xb = _augment(x[idx], gen) if cfg.augment else x[idx]
                loss = loss_fn(net(xb, f[idx]), y[idx])
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += float(loss.detach()) * len(idx)
            losses.append(total / n)
        net.eval()
        return net, losses

    def predict(self, features: np.ndarray | None, masks: np.ndarray | None) -> np.ndarray:
        f = self._standardise(_need(features, "features", self.name))
        x = torch.from_numpy(
            np.ascontiguousarray(_need(masks, "masks", self.name), dtype=np.float32)
        )
        with deterministic(self.cfg.threads), torch.inference_mode():
            out = self._net(x, f)
        return out.numpy().astype(float) * self.target_std_s + self.target_mean_s


def _augment(batch: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Each sample under a random one of the 8 rotations/flips (drawn from ``generator``)."""
    ks = torch.randint(0, 8, (batch.shape[0],), generator=generator)
    out = torch.empty_like(batch)
    for k in range(8):
        idx = (ks == k).nonzero(as_tuple=True)[0]
        if idx.numel():
            out[idx] = dihedral(batch[idx], k)
    return out


#: Family name -> factory of an unfitted model (in the comparison table's order).
FAMILIES: dict[str, Callable[[FamilyConfig], RemovalTimeModel]] = {
    "mean": lambda cfg: MeanModel(cfg),
    "linear": lambda cfg: LinearModel(cfg),
    "linear_baseline": lambda cfg: LinearModel(cfg, BASELINE_FEATURES, "linear_baseline"),
    "linear_lengths": lambda cfg: LinearModel(cfg, LENGTH_FEATURES, "linear_lengths"),
    "linear_geom": lambda cfg: LinearModel(cfg, GEOMETRY_FEATURES, "linear_geom"),
    "gbt": lambda cfg: GbtModel(cfg),
    "gbt_geom": lambda cfg: GbtModel(cfg, GEOMETRY_FEATURES, "gbt_geom"),
    "cnn": lambda cfg: CnnModel(cfg),
    "cnn_features": lambda cfg: CnnFeaturesModel(cfg),
}
#: Families that train a network (slow: the comparison may run them on fewer sizes).
NETWORK_FAMILIES: frozenset[str] = frozenset({"cnn", "cnn_features"})


def make_model(name: str, cfg: FamilyConfig | None = None) -> RemovalTimeModel:
    """An unfitted model of family ``name``.

    Raises:
        ParamsError: Unknown family (the message lists the known ones).
    """
    if name not in FAMILIES:
        raise ParamsError(f"unknown estimator family '{name}'; known: {', '.join(FAMILIES)}")
    return FAMILIES[name](cfg or FamilyConfig())


#: Families the ``ours`` strategy can use from a saved JSON model (the networks are
#: saved as checkpoints instead: ``cost.model=cnn``).
SAVABLE_FAMILIES: tuple[str, ...] = (
    "mean", "linear_baseline", "linear", "linear_lengths", "linear_geom", "gbt", "gbt_geom",
)  # fmt: skip


def model_from_dict(name: str, state: dict[str, Any], cfg: FamilyConfig | None = None) -> Any:
    """A fitted model of family ``name`` from its :meth:`to_dict` state.

    Raises:
        ValueError: Not a savable family, or a state that does not fit it.
    """
    if name not in SAVABLE_FAMILIES:
        raise ValueError(f"family '{name}' is not saved as JSON; savable: {SAVABLE_FAMILIES}")
    try:
        return make_model(name, cfg).load_state(state)  # type: ignore[attr-defined]
    except (KeyError, TypeError) as exc:
        raise ValueError(f"bad {name} model state ({exc})") from exc

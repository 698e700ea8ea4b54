"""Appendix C's network, its training, its checkpoint and the estimator interface."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

from namo_cli.cost.estimator import MeanTimeEstimator, load_cost_estimator
from namo_cli.cost.masks import removal_masks
from namo_cli.cost.net import CostNet
from namo_cli.cost.training import (
    checkpoint,
    d_abs,
    dihedral,
    folds_by_seed,
    save_checkpoint,
    split_by_seed,
    train_cost_net,
)
from namo_cli.errors import MissingArtifactError
from namo_cli.geometry.grid import GridSpec
from namo_cli.params import Params


def test_layers_are_those_of_appendix_c() -> None:
    net = CostNet()
    convs = [m for m in net.features if isinstance(m, nn.Conv2d)]
    assert [(c.kernel_size[0], c.stride[0], c.padding[0], c.out_channels) for c in convs] == [
        (3, 2, 1, 16),
        (3, 2, 1, 32),
        (3, 1, 1, 32),
    ]
    kinds = [type(m).__name__ for m in net.features]
    assert kinds == ["Conv2d", "BatchNorm2d", "ReLU", "MaxPool2d"] * 3
    fcs = [m for m in net.head if isinstance(m, nn.Linear)]
    assert [(f.in_features, f.out_features) for f in fcs] == [(128, 128), (128, 64), (64, 1)]
    assert net.flat_dim == 128  # 32 channels x 2 x 2: the appendix's FC(1) input


@pytest.mark.parametrize("px, flat", [(40, 128), (64, 32 * 2 * 2), (80, 32 * 3 * 3), (16, 32)])
def test_flattened_size_is_computed_and_output_is_one_time_per_sample(px: int, flat: int) -> None:
    net = CostNet(mask_px=px).eval()
    assert net.flat_dim == flat
    out = net(torch.zeros(5, 3, px, px))
    assert out.shape == (5,)


def test_d_abs_is_eq_5() -> None:
    assert d_abs(np.array([1.0, 2.0, 4.0]), np.array([2.0, 2.0, 1.0])) == pytest.approx(4 / 3)


def test_split_by_seed_is_deterministic_disjoint_and_order_free() -> None:
    index = np.arange(100, 200)
    train, test = split_by_seed(index, 0.2, seed=0)
    assert len(test) == 20 and len(train) == 80
    assert not set(train) & set(test) and set(train) | set(test) == set(range(100))
    shuffled = np.random.default_rng(1).permutation(index)
    _, te2 = split_by_seed(shuffled, 0.2, seed=0)
    assert set(shuffled[te2]) == set(index[test])  # by sample seed, not by row order
    assert set(split_by_seed(index, 0.2, seed=1)[1]) != set(test)
    folds = folds_by_seed(index, 5, seed=0)
    assert sorted(np.concatenate(folds).tolist()) == list(range(100))


def test_dihedral_gives_eight_distinct_invertible_transforms() -> None:
    x = torch.arange(16.0).reshape(1, 4, 4)
    images = {tuple(dihedral(x, k).flatten().tolist()) for k in range(8)}
    assert len(images) == 8
    for k in range(8):
        y = dihedral(x, k)
        assert any(torch.equal(dihedral(y, j), x) for j in range(8))


def tiny_data(n: int = 12) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    masks = rng.random((n, 3, 40, 40)) < 0.2
    times = 4.0 + 2.0 * masks[:, 1].mean(axis=(1, 2)) * 10 + rng.normal(0, 0.1, n)
    return masks, times


def test_tiny_training_saves_reloads_weights_only_and_predicts_the_same(tmp_path: Path) -> None:
    masks, times = tiny_data()
    cfg = dataclasses.replace(Params().train_cost, epochs=3, batch_size=4, tta=True)
    trained = train_cost_net(masks, times, cfg, seed=0)
    assert len(trained.losses) == 3
    path = tmp_path / "cost_net.pt"
    save_checkpoint(path, checkpoint(trained, 0.225, "simple", len(times)))
    raw = torch.load(path, weights_only=True)  # plain tensors and numbers only
    assert raw["mask_px"] == 40 and raw["target_mean_s"] == pytest.approx(times.mean())
    expected = trained.predict_s(masks)
    assert trained.tta and raw["tta"]  # the mean over the 8 rotations/flips
    plain = trained.predict_s(masks, tta=False)
    assert not np.allclose(plain, expected)
    for freeze in (False, True):
        est = load_cost_estimator(path, freeze=freeze)
        np.testing.assert_allclose(est.predict_masks_s(masks), expected, rtol=1e-5, atol=1e-5)
        est = load_cost_estimator(path, freeze=freeze, tta=False)
        np.testing.assert_allclose(est.predict_masks_s(masks), plain, rtol=1e-5, atol=1e-5)
    # Same seed, same network.
    again = train_cost_net(masks, times, cfg, seed=0)
    np.testing.assert_allclose(again.predict_s(masks), expected, rtol=1e-6)


def test_estimator_predicts_from_the_situation_on_one_thread(tmp_path: Path) -> None:
    masks, times = tiny_data()
    cfg = dataclasses.replace(Params().train_cost, epochs=1, batch_size=4)
    path = tmp_path / "cost_net.pt"
    save_checkpoint(path, checkpoint(train_cost_net(masks, times, cfg, 0), 0.225, "simple", 12))
    spec = GridSpec((240, 320), 0.025)
    static = np.zeros(spec.shape, dtype=bool)
    static[100:110, :] = True
    args = (static, spec, (3.0, 1.5), (4.0, 1.6, 0.0), (0.4, 0.3), (4.3, 0.9))
    threads = torch.get_num_threads()
    torch.set_num_threads(2)  # the estimator runs on one thread whatever the process has
    try:
        for tta in (True, False):
            est = load_cost_estimator(path, tta=tta)
            value = est.predict_s(*args)
            expected = est.predict_masks_s(removal_masks(*args)[None])[0]
            assert value == pytest.approx(expected, abs=1e-5)
        assert torch.get_num_threads() == 2  # restored after each call
    finally:
        torch.set_num_threads(threads)


def test_mean_estimator_and_missing_or_bad_checkpoints(tmp_path: Path) -> None:
    spec = GridSpec((10, 10), 0.025)
    est = MeanTimeEstimator(5.03)
    zeros = np.zeros((10, 10), dtype=bool)
    assert est.predict_s(zeros, spec, (0, 0), (0, 0, 0), (0.4, 0.4), (0, 0)) == 5.03
    with pytest.raises(MissingArtifactError, match="namo train-cost"):
        load_cost_estimator(tmp_path / "absent.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(MissingArtifactError, match="unreadable"):
        load_cost_estimator(bad)
    other = tmp_path / "other.pt"
    torch.save({"format": "something-else"}, other)
    with pytest.raises(MissingArtifactError, match="unreadable"):
        load_cost_estimator(other)

"""collect-costs and train-cost end to end: killed workers, a killed collector, training."""

from __future__ import annotations

import io
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import pytest
import torch

from namo_cli.artifacts import ArtifactPaths
from namo_cli.cost.dataset import WALL_CLOCK_COLUMNS
from namo_cli.cost.estimator import load_cost_estimator
from namo_cli.errors import MissingArtifactError
from namo_cli.experiments.removal_samples import check_scenes
from namo_cli.factory import make_strategy
from namo_cli.params import Params, load_params
from namo_cli.scenes.raster import rasterize_scene
from stages import collect_costs, train_cost

REPO = Path(__file__).resolve().parents[2]


def collector(root: Path, n: int, workers: int) -> subprocess.Popen:
    code = (
        "from pathlib import Path; from namo_cli.params import Params; "
        "from stages.collect_costs import run; "
        f"run(Params(), Path({str(root)!r}), n={n}, workers={workers})"
    )
    return subprocess.Popen(
        [sys.executable, "-c", code],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )


def rows(root: Path) -> pd.DataFrame:
    path = ArtifactPaths(root).cost_dataset()
    if not path.exists():
        return pd.DataFrame({"sample_index": []})
    # One read of one file: a reader that opened the path twice (footer, then pages) could
    # straddle the collector's atomic rename and see half of each version.
    return pd.read_parquet(io.BytesIO(path.read_bytes()))


def wait_for(predicate, proc: subprocess.Popen, timeout_s: float = 120.0) -> None:
    t0 = time.monotonic()
    while not predicate():
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
        assert time.monotonic() - t0 < timeout_s, "condition not reached"
        time.sleep(0.05)


def workers_of(pid: int) -> list[psutil.Process]:
    out = []
    for child in psutil.Process(pid).children():
        try:
            if "spawn_main" in " ".join(child.cmdline()):
                out.append(child)
        except psutil.NoSuchProcess:
            pass
    return out


@pytest.mark.slow
def test_a_killed_worker_is_replaced_and_no_sample_is_lost_or_doubled(tmp_path: Path) -> None:
    n = 8
    proc = collector(tmp_path, n, workers=2)
    try:
        wait_for(lambda: len(rows(tmp_path)) >= 1 and len(workers_of(proc.pid)) == 2, proc)
        victim = workers_of(proc.pid)[0]
        victim.send_signal(signal.SIGKILL)
        assert len(rows(tmp_path)) < n  # killed mid-run
        assert proc.wait(timeout=180) == 0, proc.stderr.read().decode()
    finally:
        proc.kill()
    assert not victim.is_running()
    frame = rows(tmp_path)
    assert sorted(frame["sample_index"]) == list(range(n))


@pytest.mark.slow
def test_a_killed_collector_loses_only_samples_in_flight_and_resumes(tmp_path: Path) -> None:
    n = 6
    proc = collector(tmp_path, n, workers=2)
    try:
        wait_for(lambda: len(rows(tmp_path)) >= 2, proc)
        children = workers_of(proc.pid)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    before = rows(tmp_path)  # readable: every write was a rename
    assert before["sample_index"].is_unique and len(before) >= 2
    # Orphaned workers notice their parent is gone and exit on their own.
    _, alive = psutil.wait_procs(children, timeout=15)
    assert not alive
    summary = collect_costs.run(Params(), tmp_path, n=n, workers=1)
    after = rows(tmp_path)
    assert sorted(after["sample_index"]) == list(range(n))
    assert summary["n_new"] == n - len(before)
    drop = list(WALL_CLOCK_COLUMNS)
    kept = after[after["sample_index"].isin(before["sample_index"])].reset_index(drop=True)
    pd.testing.assert_frame_equal(kept.drop(columns=drop), before.drop(columns=drop))
    # Those rows were not rerun: their wall-clock columns are the first run's.
    pd.testing.assert_frame_equal(kept[drop], before[drop])


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("art")
    collect_costs.run(Params(), root, n=10, workers=1)
    return root


def test_train_cost_writes_checkpoint_metrics_and_plot(small_dataset: Path) -> None:
    # The paper's CNN as printed: a held-out split by seed, the target planning + execution.
    params = load_params(
        None,
        [
            "train_cost.cv_folds=2",
            "train_cost.batch_size=4",
            "cost.model=cnn",
            "cost.target=total_s",
        ],
    )
    metrics = train_cost.run(params, small_dataset, epochs=3)
    out = train_cost.output_paths(small_dataset, "simple")
    frame = rows(small_dataset)
    n_ok = int(frame["success"].sum())
    assert metrics["n_train"] + metrics["n_test"] == n_ok
    assert metrics["n_test"] == round(0.2 * n_ok)
    assert metrics["n_failed_left_out"] == len(frame) - n_ok
    written = json.loads(out["metrics"].read_text())
    for key in ("d_abs", "d_avg", "mean_time_s", "n_train", "n_test", "cross_validation"):
        assert key in written
    assert written["d_abs"] >= 0 and written["d_avg"] > 0
    assert len(written["cross_validation"]["per_fold"]) == 2
    ok = frame[frame["success"]]
    assert written["mean_time_s"] == pytest.approx(ok["total_s"].mean())
    test_rows = ok[ok["sample_index"].isin(written["test_sample_index"])]
    assert written["d_avg"] == pytest.approx(
        np.abs(test_rows["total_s"] - written["train_mean_time_s"]).mean()
    )
    assert out["scatter"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    raw = torch.load(out["checkpoint"], weights_only=True)
    assert raw["n_train"] == metrics["n_train"]
    est = load_cost_estimator(out["checkpoint"])
    assert np.isfinite(est.predict_masks_s(np.zeros((1, 3, 40, 40), dtype=bool))).all()
    # What the `ours` strategy is built with: the tier's estimator from the artifacts root.
    row = ok.iloc[0]
    scenes = {sc.name: sc for sc in check_scenes(params)}  # procedural ones rebuilt by seed
    grid = rasterize_scene(scenes[row["scene"]], 0.025)
    situation = (
        grid.static,
        grid.spec,
        (row["robot_x_m"], row["robot_y_m"]),
        (row["box_x_m"], row["box_y_m"], row["box_yaw_rad"]),
        (row["box_size_x_m"], row["box_size_y_m"]),
        (row["stock_x_m"], row["stock_y_m"]),
    )
    ours = make_strategy("ours", params, small_dataset)
    from_root = ours.estimator.predict_s(*situation)  # type: ignore[attr-defined]
    assert from_root == pytest.approx(est.predict_s(*situation), abs=1e-6)
    assert (small_dataset / "costs" / "meta.train-cost.json").is_file()


def test_train_cost_without_a_dataset_names_collect_costs(tmp_path: Path) -> None:
    with pytest.raises(MissingArtifactError, match="namo collect-costs"):
        train_cost.run(Params(), tmp_path)

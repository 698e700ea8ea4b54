"""Really interrupting stages: the last good artifact survives, long stages resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from namo_cli.artifacts import file_sha256

pytestmark = pytest.mark.slow


def namo(root: Path, *args: str) -> list[str]:
    return [sys.executable, "-m", "namo_cli.cli", "--artifacts", str(root), *args]


def wait_for(predicate, timeout_s: float = 120.0) -> None:
    t0 = time.monotonic()
    while not predicate():
        if time.monotonic() - t0 > timeout_s:
            raise TimeoutError("condition not reached")
        time.sleep(0.05)


def test_killed_generate_maps_leaves_the_previous_maps(tmp_path: Path) -> None:
    subprocess.run(namo(tmp_path, "generate-maps"), check=True, capture_output=True)
    maps = tmp_path / "maps" / "maps.parquet"
    good = file_sha256(maps)
    proc = subprocess.Popen(
        namo(tmp_path, "generate-maps", "--random", "40"), stderr=subprocess.PIPE
    )
    # Kill it while it draws previews, before it can write the new table.
    wait_for(lambda: (tmp_path / "maps" / "proc_000.png").exists() or proc.poll() is not None)
    proc.kill()
    proc.wait()
    assert file_sha256(maps) == good
    assert len(pd.read_parquet(maps)) == 15


def test_ctrl_c_is_one_clear_note_and_exit_130(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        namo(
            tmp_path,
            "benchmark",
            "--strategies",
            "bypass",
            "--envs",
            "e",
            "--n",
            "50",
            "--workers",
            "1",
        ),
        stderr=subprocess.PIPE,
        text=True,
        # A shell that starts jobs in the background (CI runners may) leaves SIGINT
        # ignored, and Python then installs no KeyboardInterrupt: give Ctrl-C back.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    wait_for(lambda: len(list((tmp_path / "benchmark" / "parts").glob("*.json"))) >= 1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert "interrupted" in err and "intact" in err


def test_killed_benchmark_resumes(tmp_path: Path) -> None:
    args = ("benchmark", "--strategies", "bypass", "--envs", "e", "--n", "6", "--workers", "1")
    proc = subprocess.Popen(
        namo(tmp_path, *args), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    parts = tmp_path / "benchmark" / "parts"
    wait_for(lambda: len(list(parts.glob("*.json"))) >= 2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(list(parts.glob("*.json")))
    assert 2 <= done_before < 6
    out = subprocess.run(namo(tmp_path, *args), check=True, capture_output=True, text=True).stdout
    summary = json.loads(out[out.index("{") :])
    assert summary["reused"] == done_before and summary["ran"] == 6 - done_before
    episodes = pd.read_parquet(tmp_path / "benchmark" / "episodes.parquet")
    assert sorted(episodes["seed"]) == list(range(6))

"""Start-up: what one command costs a user who runs it, in a fresh process.

``namo run`` on a paper scene pays for everything a researcher iterating on one scene
pays each time: the imports, loading the numba caches, the warm-up, the episode, the
picture. Run with ``pytest tests/benchmarks/test_bench_startup.py --benchmark-enable``:
the benchmark's timings are the process's wall clock; ``extra_info`` holds its CPU time
(user + sys) [s], median over the rounds, the figure issue 14 budgets (1.5 s for ``run
--scene e --strategy bypass``, 0.5 s for ``--help``, on two cores with a warm disk
cache). In the normal test run each command executes once, as a smoke test.
"""

from __future__ import annotations

import json
import resource
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.benchmark

ROUNDS = 5


def _namo() -> list[str]:
    """The console script of this interpreter's environment (what a user types)."""
    script = Path(sys.executable).with_name("namo")
    if script.is_file():
        return [str(script)]
    found = shutil.which("namo")
    if found is None:
        pytest.skip("the namo console script is not installed")
    return [found]


def _cpu_s(args: list[str], cwd: Path) -> float:
    """Run ``namo <args>`` in ``cwd``; return its user + sys CPU time [s]."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run([*_namo(), *args], cwd=cwd, capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    assert done.returncode == 0, done.stderr
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _bench(benchmark, args: list[str], cwd: Path) -> None:
    cpu: list[float] = []
    benchmark.pedantic(lambda: cpu.append(_cpu_s(args, cwd)), rounds=ROUNDS, iterations=1)
    benchmark.extra_info["cpu_s_median"] = statistics.median(cpu)
    benchmark.extra_info["cpu_s"] = cpu


def test_run_bypass_on_scene_e(benchmark, tmp_path: Path) -> None:
    # A directory without params.yaml: the built-in defaults, as from /tmp.
    root = tmp_path / "artifacts"
    args = ["--artifacts", str(root), "run", "--scene", "e", "--strategy", "bypass"]
    _bench(benchmark, args, tmp_path)
    record = json.loads((root / "runs" / "e_bypass_seed0.json").read_text())
    assert record["success"] and record["scene"] == "e"
    assert [d["action"] for d in record["decisions"]] == ["bypass"] * len(record["decisions"])
    assert (root / "runs" / "e_bypass_seed0.png").stat().st_size > 0


def test_help(benchmark, tmp_path: Path) -> None:
    _bench(benchmark, ["--help"], tmp_path)

"""`namo repro` and `namo status`: stages are skipped while inputs, code and parameters
are unchanged, rerun when one changes or when forced."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from namo_cli import pipeline
from namo_cli.errors import NamoInputError
from namo_cli.params import Params, load_params
from stages import repro

MAPS = pipeline.STAGES["generate-maps"]
BENCH = pipeline.Stage(
    "benchmark",
    "benchmark",
    "benchmark",
    MAPS.sections,
    after=("generate-maps",),
    options={"strategies": "bypass", "envs": "e", "n": 1, "workers": 1},
)


@pytest.fixture
def small_pipeline(monkeypatch: pytest.MonkeyPatch) -> None:
    """generate-maps then a one-episode benchmark: the chain's logic at a tiny size."""
    monkeypatch.setattr(repro, "PIPELINE", (MAPS, BENCH))
    monkeypatch.setattr(pipeline, "PIPELINE", (MAPS, BENCH))
    monkeypatch.setattr(pipeline, "STAGES", {"generate-maps": MAPS, "benchmark": BENCH})


def statuses(params: Params, root: Path) -> dict[str, str]:
    return {row["stage"]: row["status"] for row in repro.status(params, root)}


def test_second_run_skips_everything_and_changes_rerun(small_pipeline, tmp_path: Path) -> None:
    params = Params()
    assert statuses(params, tmp_path) == {"generate-maps": "missing", "benchmark": "missing"}
    first = repro.run(params, tmp_path)["stages"]
    assert {k: v["status"] for k, v in first.items()} == {
        "generate-maps": "ran",
        "benchmark": "ran",
    }
    assert statuses(params, tmp_path) == {"generate-maps": "up to date", "benchmark": "up to date"}
    again = repro.run(params, tmp_path)["stages"]
    assert all(v["status"] == "up to date" for v in again.values())

    changed = load_params(None, ["maps.procedural.clutter_max=2"])
    state, why = pipeline.stage_status(changed, tmp_path, MAPS)
    assert state == "stale" and "maps" in why

    forced = repro.run(params, tmp_path, force=["generate-maps"])["stages"]
    assert forced["generate-maps"]["status"] == "ran" and forced["generate-maps"]["why"] == "forced"
    assert forced["benchmark"]["status"] == "ran"  # what depends on a forced stage reruns


def test_a_deleted_output_or_a_torn_meta_makes_a_stage_stale(
    small_pipeline, tmp_path: Path
) -> None:
    params = Params()
    repro.run(params, tmp_path)
    (tmp_path / "benchmark" / "table2.md").unlink()
    assert pipeline.stage_status(params, tmp_path, BENCH) == (
        "stale",
        "output benchmark/table2.md is missing",
    )
    meta = pipeline.meta_path(tmp_path, MAPS)
    meta.write_text(json.dumps({**json.loads(meta.read_text()), "code_version": "old"}))
    assert pipeline.stage_status(params, tmp_path, MAPS) == ("stale", "code changed")
    meta.write_text("{")
    assert pipeline.stage_status(params, tmp_path, MAPS)[0] == "stale"


def test_force_of_an_unknown_stage_is_an_input_error(small_pipeline, tmp_path: Path) -> None:
    with pytest.raises(NamoInputError, match="unknown stage 'bogus'"):
        repro.run(Params(), tmp_path, force=["bogus"])


def test_the_quick_profile_is_labelled_and_smaller() -> None:
    quick = load_params(Path(__file__).resolve().parents[2] / "params.yaml", profile="quick")
    paper = Params()
    assert quick.profile == "quick" and paper.profile == "paper"
    assert quick.benchmark.n < paper.benchmark.n
    assert quick.train_stock.paper.steps < paper.train_stock.paper.steps
    assert quick.collect_costs.n < paper.collect_costs.n

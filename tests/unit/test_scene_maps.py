"""generate-maps merges into maps.parquet and deletes the previews it made that went stale."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from namo_cli.params import Params, with_overrides
from stages import generate_maps, scene_new

SMALL = {"width_m": 6.0, "height_m": 5.0}


@pytest.fixture
def one_paper_scene(monkeypatch: pytest.MonkeyPatch) -> None:
    # generate-maps on scene e alone keeps this file's runtime small.
    monkeypatch.setattr(generate_maps, "PAPER_SCENES", {"e": "eval_e.yaml"})


@pytest.mark.usefixtures("one_paper_scene")
def test_generate_maps_merges_and_removes_stale_previews(tmp_path: Path) -> None:
    root = tmp_path / "art"
    mine = tmp_path / "mine.yaml"
    scene_new.run(Params(), root, 2, mine, **SMALL)
    first = generate_maps.run(Params(), root, scenes=[str(mine)], random_count=2)
    assert first["replaced"] and first["random_names"] == ["proc_000", "proc_001"]
    maps = root / "maps"
    assert {p.stem for p in maps.glob("*.png")} == {"e", "mine", "proc_000", "proc_001"}
    second = generate_maps.run(Params(), root, random_count=1)
    table = pd.read_parquet(maps / "maps.parquet")
    # The earlier call's extra scene stays; the random set is this call's alone.
    assert table["name"].tolist() == ["e", "mine", "proc_000"]
    assert second["kept"] == ["mine"] and second["previews_deleted"] == ["proc_001.png"]
    assert {p.stem for p in maps.glob("*.png")} == {"e", "mine", "proc_000"}
    meta = json.loads((maps / "meta.generate-maps.json").read_text())
    assert "maps/mine.png" in meta["outputs"]
    third = generate_maps.run(Params(), root, random_count=0, replace=True)
    assert pd.read_parquet(maps / "maps.parquet")["name"].tolist() == ["e"]
    assert sorted(third["previews_deleted"]) == ["mine.png", "proc_000.png"]
    assert [p.stem for p in maps.glob("*.png")] == ["e"]


@pytest.mark.usefixtures("one_paper_scene")
def test_a_kept_scene_is_rebuilt_at_a_new_resolution(tmp_path: Path) -> None:
    root = tmp_path / "art"
    mine = tmp_path / "mine.yaml"
    scene_new.run(Params(), root, 2, mine, **SMALL)
    generate_maps.run(Params(), root, scenes=[str(mine)], random_count=0)
    coarse = with_overrides(Params(), ["grid.resolution_m=0.05"])
    generate_maps.run(coarse, root, random_count=0)
    table = pd.read_parquet(root / "maps" / "maps.parquet")
    assert table["name"].tolist() == ["e", "mine"]
    assert table["resolution_m"].tolist() == [0.05, 0.05]
    assert table.loc[1, "width_px"] == 120

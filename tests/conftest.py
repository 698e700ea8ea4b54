"""Shared fixtures: a temporary artifacts root and default parameters."""

from __future__ import annotations

from pathlib import Path

import pytest

from namo_cli.params import Params, load_params

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def artifacts_root(tmp_path: Path) -> Path:
    """An empty artifacts root under pytest's tmp_path."""
    root = tmp_path / "artifacts"
    root.mkdir()
    return root


@pytest.fixture(scope="session")
def default_params() -> Params:
    """The repository's params.yaml (the paper's values)."""
    return load_params(REPO / "params.yaml")

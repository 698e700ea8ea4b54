"""Fuzzing the scene and parameter loaders: any input is a valid object or one clear error.

Whatever a user writes, the loaders either return a validated object or raise the
project's input error (one line, exit code 2 in the CLI) — never a stray TypeError,
KeyError or traceback.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from namo_cli.errors import ParamsError, SceneError
from namo_cli.params import load_params
from namo_cli.scenes.raster import validate_scene
from namo_cli.scenes.scene import Scene, scene_from_dict

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-10, 10),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
)
values = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)
numbers = st.floats(-1.0, 12.0, allow_nan=False)
rect = st.lists(numbers, min_size=4, max_size=4)
box = st.fixed_dictionaries(
    {
        "center_m": st.lists(numbers, min_size=2, max_size=2),
        "size_m": st.lists(st.floats(0.0, 1.0), min_size=2, max_size=2),
    },
    optional={
        "yaw_rad": st.floats(-4, 4),
        "mass_kg": st.floats(-1, 10),
        "name": st.text(min_size=1, max_size=4),
    },
)
plausible_scene = st.fixed_dictionaries(
    {
        "name": st.sampled_from(["s", "fuzz", "x-1"]),
        "size_m": st.lists(st.floats(0.0, 12.0), min_size=2, max_size=2),
        "start_region": rect,
        "goal_region": rect,
    },
    optional={
        "static": st.lists(rect, max_size=4),
        "boxes": st.lists(box, max_size=3),
        "kind": st.sampled_from(["custom", "evaluation", "bogus"]),
    },
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(values, plausible_scene))
def test_scene_loader_returns_a_scene_or_a_scene_error(data: object) -> None:
    try:
        scene = scene_from_dict(data, source="fuzz")
    except SceneError as exc:
        assert "\n" not in str(exc)
        return
    assert isinstance(scene, Scene)
    try:
        validate_scene(scene, 0.25, 0.1)
    except SceneError as exc:
        assert "\n" not in str(exc)


section_names = st.sampled_from(["robot", "sim", "stock", "social", "grid", "benchmark", "nope"])
keys = st.sampled_from(["radius_m", "speed_mps", "n", "proposer", "allowance", "x", "time_step_s"])


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    st.dictionaries(
        section_names, st.one_of(values, st.dictionaries(keys, values, max_size=3)), max_size=3
    )
)
def test_params_loader_returns_params_or_a_params_error(tmp_path: Path, data: dict) -> None:
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(data))
    try:
        load_params(path)
    except ParamsError as exc:
        assert "\n" not in str(exc)


@settings(
    max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.binary(max_size=200))
def test_params_loader_survives_any_bytes(tmp_path: Path, raw: bytes) -> None:
    path = tmp_path / "params.yaml"
    path.write_bytes(raw)
    with contextlib.suppress(ParamsError):
        load_params(path)


@settings(max_examples=60, deadline=None)
@given(st.text(max_size=30))
def test_set_overrides_never_crash(item: str) -> None:
    try:
        load_params(None, [item])
    except ParamsError as exc:
        assert "\n" not in str(exc)

"""Parameters: params.yaml -> typed frozen objects; every mistake names its key."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from namo_cli.errors import ParamsError
from namo_cli.params import Params, describe, load_params

REPO = Path(__file__).resolve().parents[2]


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "params.yaml"
    path.write_text(text)
    return path


def test_repository_params_equal_the_defaults() -> None:
    assert load_params(REPO / "params.yaml") == Params()


def test_paper_values() -> None:
    p = load_params(REPO / "params.yaml")
    assert p.grid.resolution_m == 0.025
    assert round(2.0 / p.grid.resolution_m) == 80  # 80 px = 2 m (III-B)
    assert p.robot.radius_m == 0.25 and p.robot.speed_mps == 0.5
    assert p.sensing.detection_range_m == 2.0 and p.sensing.lidar_rays == 360


def test_params_are_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        Params().robot.radius_m = 1.0  # type: ignore[misc]


def test_override_dotted_key_and_yaml_value() -> None:
    p = load_params(None, ["robot.speed_mps=0.4", "social.allowance=paper_double", "seed=7"])
    assert p.robot.speed_mps == 0.4
    assert p.social.allowance == "paper_double"
    assert p.seed == 7


def test_int_is_accepted_for_float() -> None:
    assert load_params(None, ["robot.speed_mps=1"]).robot.speed_mps == 1.0


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("robot:\n  radius: 0.3\n", "unknown parameter 'robot.radius'"),
        ("nonsense: 1\n", "unknown parameter 'nonsense'"),
        ("robot:\n  radius_m: fast\n", "'robot.radius_m' must be a number"),
        ("robot:\n  radius_m: -1\n", "'robot.radius_m' must be > 0"),
        ("sensing:\n  lidar_rays: 3.5\n", "'sensing.lidar_rays' must be an integer"),
        ("social:\n  allowance: double\n", "'social.allowance' must be one of"),
        ("robot: [1, 2]\n", "robot: expected a mapping"),
        ("robot: {radius_m: 0.3\n", "malformed YAML"),
        ("- 1\n- 2\n", "expected a mapping of sections"),
        ("seed: true\n", "'seed' must be an integer"),
        ("robot:\n  speed_mps: .inf\n", "'robot.speed_mps' must be finite"),
    ],
)
def test_bad_files_name_the_key(tmp_path: Path, text: str, needle: str) -> None:
    with pytest.raises(ParamsError, match=None) as info:
        load_params(write(tmp_path, text))
    assert needle in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("override", "needle"),
    [
        ("robot.nope=1", "unknown parameter 'robot.nope'"),
        ("robot=1", "robot: expected a mapping"),
        ("novalue", "expects key=value"),
        ("robot.radius_m=[", "not valid YAML"),
        ("robot.radius_m.x=1", "unknown parameter 'robot.radius_m.x'"),
    ],
)
def test_bad_overrides(override: str, needle: str) -> None:
    with pytest.raises(ParamsError) as info:
        load_params(None, [override])
    assert needle in str(info.value)


def test_missing_file() -> None:
    with pytest.raises(ParamsError, match="not found"):
        load_params(Path("/nonexistent/params.yaml"))


def test_f_conv_table_is_checked() -> None:
    with pytest.raises(ParamsError, match="strictly increasing"):
        load_params(None, ["social.f_conv_allowance_m=[0, 0.5, 0.4, 0.7, 0.9, 1.2, 1.5]"])
    with pytest.raises(ParamsError, match="same length"):
        load_params(None, ["social.f_conv_cost=[1.0, 0.5]"])


def test_every_parameter_is_documented() -> None:
    rows = describe()
    assert len(rows) > 20
    assert all(doc for _key, _default, doc in rows), [k for k, _d, doc in rows if not doc]

"""Episode animations: frame count and size, the robot and boxes moving, the lidar fan,
captions that never overlap, and the GIF/MP4 files."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from namo_cli import animation
from namo_cli.animation import (
    COLOURS,
    PALETTE,
    AnimationConfig,
    animate_episode,
    frame_count,
    frame_layout,
    render_frames,
)
from namo_cli.geometry.grid import GridSpec, rasterize_aabb

RES = 0.05
SPEC = GridSpec.covering(4.0, 2.0, RES)
CFG = AnimationConfig(hold_end_s=0.5, max_width_px=320)
FPS = 10


def _static() -> np.ndarray:
    static = np.zeros(SPEC.shape, dtype=bool)
    static[:2], static[-2:], static[:, :2], static[:, -2:] = True, True, True, True
    # An inner wall across the upper half: the fan must not pass it.
    return static | rasterize_aabb(SPEC, 2.0, 1.2, 2.1, 2.0)


def _record(decisions: list[dict] | None = None, **extra) -> dict:
    """6 s along y = 0.5 m from x = 0.5 to 3.5 m; box b1 removed from (2, 0.5) to (2.5, 1)."""
    t = np.linspace(0.0, 6.0, 31)
    traj = np.stack([0.5 + 0.5 * t, np.full_like(t, 0.5)], axis=1)
    if decisions is None:
        decisions = [
            {
                "t_s": 2.0,
                "robot_xy_m": [1.5, 0.5],
                "box": "b1",
                "action": "remove",
                "reason": "",
                "bypass_time_s": 9.0,
                "removal_time_s": 4.0,
                "stock_xy_m": [2.5, 1.0],
            }
        ]
    rec = {
        "scene": "toy",
        "strategy": "ours",
        "seed": 0,
        "success": True,
        "total_s": 6.5,
        "failure_reason": "",
        "execution_s": 6.0,
        "start_xy_m": [0.5, 0.5],
        "goal_xy_m": [3.5, 0.5],
        "trajectory_xy_m": traj.tolist(),
        "initial_path_xy_m": [[0.5, 0.5], [3.5, 0.5]],
        "boxes_initial": {"b1": [2.0, 0.5, 0.0]},
        "boxes_final": {"b1": [2.5, 1.0, 0.0]},
        "decisions": decisions,
        "removals": [{"box": "b1", "execution_s": 1.0, "box_final": [2.5, 1.0, 0.0]}],
    }
    rec.update(extra)
    return rec


def _frames(record: dict, **kw) -> list[np.ndarray]:
    return list(render_frames(record, _static(), SPEC, FPS, config=CFG, **kw))


@pytest.fixture(scope="module")
def plain() -> list[np.ndarray]:
    """The frames of the default record (rendered once for the tests that only look)."""
    return _frames(_record())


def _centroid(frame: np.ndarray, colour: str) -> np.ndarray:
    rows, cols = np.nonzero((frame == COLOURS[colour]).all(axis=2))
    assert rows.size, f"no {colour} pixel"
    return np.array([cols.mean(), rows.mean()])


def test_frame_count_and_fixed_size(plain: list[np.ndarray]) -> None:
    frames = plain
    # 0..6 s every 0.1 s, then 0.5 s held.
    assert len(frames) == 61 + 5 == frame_count(_record(), FPS, CFG)
    lay = frame_layout(SPEC, CFG)
    assert lay.width_px <= 640 and lay.height_px % 16 == 0
    assert {f.shape for f in frames} == {(lay.height_px, lay.width_px, 3)}
    assert all(f.dtype == np.uint8 for f in frames)


def test_long_episode_is_capped_at_max_frames() -> None:
    cfg = AnimationConfig(max_frames=40, hold_end_s=0.5)
    rec = _record(execution_s=600.0)
    assert frame_count(rec, FPS, cfg) == 40
    assert frame_count(rec, FPS, AnimationConfig(speed=6.0)) == 1001 + 10


def test_robot_moves_from_start_to_goal(plain: list[np.ndarray]) -> None:
    frames = plain
    lay = frame_layout(SPEC, CFG)
    first, last = _centroid(frames[0], "robot"), _centroid(frames[-1], "robot")
    assert np.allclose(first, lay.to_px(0.5, 0.5), atol=1.5)
    assert np.allclose(last, lay.to_px(3.5, 0.5), atol=1.5)
    assert last[0] - first[0] == pytest.approx(3.0 * lay.scale_px_per_m, abs=2.0)


def test_box_slides_during_its_removal_without_box_trajectories(plain: list[np.ndarray]) -> None:
    frames = plain
    lay = frame_layout(SPEC, CFG)
    # Removal from t = 2 s (the decision) for 1 s: still at t = 1.9 s, moved by t = 3.1 s.
    assert np.allclose(_centroid(frames[19], "box"), lay.to_px(2.0, 0.5), atol=2.0)
    middle = _centroid(frames[25], "box")
    assert np.allclose(middle, lay.to_px(2.25, 0.75), atol=2.0)
    assert np.allclose(_centroid(frames[31], "box"), lay.to_px(2.5, 1.0), atol=2.0)


def test_box_trajectories_are_followed_when_recorded() -> None:
    rec = _record(box_trajectories={"b1": [[0.0, 2.0, 0.5, 0.0], [6.0, 3.0, 1.5, 0.0]]})
    frames = _frames(rec)
    lay = frame_layout(SPEC, CFG)
    assert np.allclose(_centroid(frames[30], "box"), lay.to_px(2.5, 1.0), atol=2.0)


def test_record_read_back_as_arrays(plain: list[np.ndarray]) -> None:
    # A parquet round trip gives arrays (of arrays) where the record had lists.
    rec = _record()
    rec["trajectory_xy_m"] = np.array([np.array(r) for r in rec["trajectory_xy_m"]], dtype=object)
    rec["initial_path_xy_m"] = np.array(rec["initial_path_xy_m"])
    rec["decisions"][0]["stock_xy_m"] = np.array([2.5, 1.0])
    frames = _frames(rec)
    assert len(frames) == len(plain)
    assert np.array_equal(frames[-1], plain[-1])


def test_lidar_fan_lit_near_robot_and_blocked_by_the_wall(plain: list[np.ndarray]) -> None:
    frame = plain[0]
    lay = frame_layout(SPEC, CFG)
    lit = PALETTE[animation._LIT + animation._INDEX["free"]]

    def is_lit(x: float, y: float) -> bool:
        u, v = lay.to_px(x, y)
        return bool((frame[int(v), int(u)] == lit).all())

    assert is_lit(1.0, 1.0)
    assert is_lit(1.8, 1.6)
    # Behind the wall x in [2.0, 2.1] for y >= 1.2, seen from (0.5, 0.5): in its shadow.
    assert not is_lit(3.0, 1.8)


def test_path_in_force_is_drawn_and_dropped() -> None:
    path = [[0.5, 0.5], [0.5, 1.5], [3.5, 1.5]]
    rec = _record(paths=[{"t_s": 0.0, "xy_m": path}, {"t_s": 1.0, "xy_m": []}])
    frames = _frames(rec)
    orange = (frames[0] == COLOURS["path"]).all(axis=2).sum()
    assert orange > 50
    assert (frames[15] == COLOURS["path"]).all(axis=2).sum() == 0


def _ink_bands(strip: np.ndarray) -> list[tuple[int, int]]:
    """Row ranges of the strip that hold text pixels, separated by blank rows."""
    ink = ~(strip == COLOURS["strip"]).all(axis=2).all(axis=1)
    bands, start = [], None
    for i, on in enumerate([*ink, False]):
        if on and start is None:
            start = i
        elif not on and start is not None:
            bands.append((start, i))
            start = None
    return bands


def test_two_decisions_at_the_same_time_get_separate_caption_lines() -> None:
    same = {"t_s": 2.0, "robot_xy_m": [1.5, 0.5], "reason": "", "stock_xy_m": None}
    decisions = [
        {**same, "box": "b1", "action": "remove", "bypass_time_s": 9.0, "removal_time_s": 4.0},
        {**same, "box": "b2", "action": "bypass", "bypass_time_s": 3.0, "removal_time_s": 8.0},
    ]
    frames = _frames(_record(decisions))
    before, after = frames[10], frames[30]
    lay = frame_layout(SPEC, CFG)
    captions = slice(lay.map_height_px + lay.line_px, None)
    assert _ink_bands(before[captions]) == []
    bands = _ink_bands(after[captions])
    # One band per decision, disjoint, each inside its own line slot.
    assert len(bands) == 2
    (first_top, first_end), (second_top, second_end) = bands
    assert first_end <= second_top
    assert first_top >= 0 and first_end <= lay.line_px
    assert second_top >= lay.line_px and second_end <= 2 * lay.line_px
    # No caption ink on the map.
    ramp = PALETTE[animation._TEXT_RAMP + 1 : animation._NEW_RAMP + animation._RAMP]
    map_px = after[: lay.map_height_px].reshape(-1, 1, 3)
    assert not (map_px == ramp[None]).all(axis=2).any()


def test_gif_written_and_readable(tmp_path: Path, plain: list[np.ndarray]) -> None:
    rec = _record()
    written = animate_episode(
        rec, _static(), SPEC, tmp_path / "ep.gif", FPS, config=CFG, formats=("gif",)
    )
    assert written == [tmp_path / "ep.gif"]
    gif = iio.imread(tmp_path / "ep.gif", index=None)
    frames = plain
    assert gif.shape[0] == len(frames)
    for k in (0, 25, len(frames) - 1):
        assert np.array_equal(gif[k][..., :3], frames[k])
    meta = iio.immeta(tmp_path / "ep.gif", index=3)
    assert meta["duration"] == 1000 / FPS and meta["loop"] == 0
    assert [p.name for p in tmp_path.iterdir()] == ["ep.gif"]


def test_mp4_skipped_and_reported_without_an_encoder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(animation, "mp4_unavailable_reason", lambda: "no MP4 encoder: test")
    written = animate_episode(_record(), _static(), SPEC, tmp_path / "ep", FPS, config=CFG)
    assert written == [tmp_path / "ep.gif"]
    assert not (tmp_path / "ep.mp4").exists()


@pytest.mark.skipif(importlib.util.find_spec("imageio_ffmpeg") is None, reason="no imageio-ffmpeg")
def test_mp4_written_where_an_encoder_exists(tmp_path: Path) -> None:
    written = animate_episode(_record(), _static(), SPEC, tmp_path / "ep", FPS, config=CFG)
    assert tmp_path / "ep.mp4" in written
    video = iio.imread(tmp_path / "ep.mp4", index=None, plugin="FFMPEG")
    assert video.shape[0] == frame_count(_record(), FPS, CFG)


def test_unknown_format_rejected(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="avi"):
        animate_episode(_record(), _static(), SPEC, tmp_path / "ep", FPS, formats=("avi",))


def test_pedestrians_are_drawn_where_their_tracks_say() -> None:
    # One person walking down from (3, 1.8) to (3, 0.2) over the 6 s.
    rec = _record(people_tracks={"t_s": [0.0, 6.0], "xy_m": [[[3.0, 1.8]], [[3.0, 0.2]]]})
    frames = _frames(rec)
    lay = frame_layout(SPEC, CFG)
    assert np.allclose(_centroid(frames[30], "person"), lay.to_px(3.0, 1.0), atol=2.0)
    assert (frames[60] == COLOURS["person_track"]).all(axis=2).any()  # the track so far
    assert not (_frames(_record())[30] == COLOURS["person"]).all(axis=2).any()

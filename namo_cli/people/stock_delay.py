"""The delay a box's resting pose imposes on pedestrians: the stock pose's cost to others.

After a removal the box stays where the robot set it down. To measure what that pose
costs the people who come after, the same crowd (:class:`~namo_cli.people.crowd.Crowd`,
the same seed) walks for ``warmup_s + duration_s`` in three worlds that differ only by
the moved box:

* ``box_at_stock``: the box at its final (stock) pose;
* ``box_at_origin``: the box where the scene put it (where it stood before the removal);
* ``no_box``: the box taken away.

Every other box stands at its scene pose (or at the poses given), in all three: each
row isolates one box's pose, so the contributions of several moved boxes are marginal
ones and need not add up.

What people see. Boxes are occupied cells of the crowd's static grid (one grid per
condition): people know the building as it is and route around a box. Two consequences
are handled so that the three conditions stay comparable:

* **Detours are delay.** The crowd measures delay against the route on its own grid, so
  a detour round a box would count as "path needed". Each completed trip between two
  waypoints is therefore charged ``progress * (1 - L_ref / L_own) / v0`` on top of the
  crowd's delay, ``L_own`` and ``L_ref`` the route lengths between its waypoints with the
  condition's grid and with ``no_box``'s (0 for ``no_box`` itself). The trip still under
  way at the end, and one begun in the warm-up, are not charged this way.
* **A pose that cuts the building.** The crowd only sends people to the waypoints of its
  largest connected component; a box that closes a corridor would silently remove the
  destinations behind it. When a box pose disconnects waypoints that ``no_box``
  connects, that condition puts the box into the world as discs
  (:func:`~namo_cli.people.crowd.box_discs`) instead, on the ``no_box`` grid: people
  plan through, find the passage shut, and give up after ``give_up_after_s`` (counted
  in ``trips_not_arrived``), as they would at a blocked corridor. ``box_mode`` says which.

  The discs (:func:`box_discs`, a polygon box by its size) cover a little more than the
  box; that side only matters for a pose that shuts a passage anyway.

Pairing. Per seed, the three crowds get the same waypoints (read once off the
``no_box`` grid, each moved to the nearest cell with room for a person beside both box
poses, at most ``waypoint_shift_m``, else dropped), the same start positions (drawn
once, on the ``no_box`` grid, clear of the box at both poses) and the same per-person
generators (the crowd draws desired speeds and destinations from them), so the
differences ``delay_vs_no_box_s`` and ``delay_vs_origin_s`` are paired samples: a box
off every route gives exactly the ``no_box`` numbers.

Delay of a person over the measured window: the crowd's delay accumulated after the
warm-up (time walked minus free-walking time of the progress made) plus the detour
charge above [s]. Its absolute value includes what the crowd model costs anyway
(turning round at waypoints, people passing each other); read the contrasts.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from namo_cli.errors import ParamsError, SceneError
from namo_cli.geometry.grid import GridSpec
from namo_cli.geometry.inflate import distance_to_obstacles_m
from namo_cli.people.crowd import Crowd, CrowdConfig, box_discs
from namo_cli.people.waypoints import WaypointConfig, find_waypoints
from namo_cli.scenes.raster import box_mask_at, rasterize_scene
from namo_cli.scenes.scene import MovableBox, Scene

if TYPE_CHECKING:
    import pandas as pd

Pose = tuple[float, float, float]

#: The three worlds, in the order they are simulated and returned.
CONDITIONS: tuple[str, ...] = ("no_box", "box_at_origin", "box_at_stock")

#: The numeric columns of a condition row (NaN in a skipped row).
METRICS: tuple[str, ...] = (
    "mean_delay_s",
    "p90_delay_s",
    "trips",
    "trips_not_arrived",
    "mean_trip_delay_s",
    "walked_s",
    "detour_s",
    "delay_vs_no_box_s",
    "delay_vs_origin_s",
)


@dataclass(frozen=True)
class StockDelayConfig:
    """How the pedestrians' delay caused by a box pose is measured.

    Attributes:
        duration_s: Measured walk after the warm-up [s].
        warmup_s: Walk discarded first (people start at rest, anywhere) [s].
        seeds: Crowd seeds per condition (``seed, seed + 1, ...``).
        crowd: The crowd (count, speeds, social force parameters).
        resolution_m: Grid the scene is rasterised at [m/px] (the pipeline's 0.025).
        waypoint_shift_m: How far a waypoint may move to clear both box poses [m].
        moved_threshold_m: A box moved less than this (its centre) was not removed [m].
    """

    duration_s: float = 120.0
    warmup_s: float = 10.0
    seeds: int = 3
    crowd: CrowdConfig = field(default_factory=CrowdConfig)
    resolution_m: float = 0.025
    waypoint_shift_m: float = 0.5
    moved_threshold_m: float = 0.05

    def __post_init__(self) -> None:
        if not self.duration_s > 0 or self.warmup_s < 0:
            raise ParamsError("stock_delay: need duration_s > 0 and warmup_s >= 0")
        if self.seeds < 1:
            raise ParamsError("stock_delay.seeds must be >= 1")
        if not self.resolution_m > 0 or self.waypoint_shift_m < 0 or self.moved_threshold_m < 0:
            raise ParamsError(
                "stock_delay: need resolution_m > 0, waypoint_shift_m >= 0, moved_threshold_m >= 0"
            )


@dataclass(frozen=True)
class _World:
    """One condition: the crowd's grid, and the moved box as discs (for a cut, see above)."""

    static: np.ndarray
    discs: np.ndarray | None


def _shift_waypoints(
    xy: np.ndarray, union: np.ndarray, spec: GridSpec, need_m: float, max_shift_m: float
) -> np.ndarray:
    """Each waypoint moved to the nearest cell with ``need_m`` clearance in ``union``.

    Returns:
        ``(K', 2)`` [m], those with no such cell within ``max_shift_m`` dropped.
    """
    room = distance_to_obstacles_m(union, spec.resolution_m) >= need_m
    cells = np.argwhere(room)
    if not len(cells):
        return np.zeros((0, 2))
    centres = spec.cells_to_world(cells)
    out = []
    for x, y in xy:
        d2 = (centres[:, 0] - x) ** 2 + (centres[:, 1] - y) ** 2
        k = int(np.argmin(d2))
        if d2[k] <= max_shift_m**2 + 1e-12:
            out.append(centres[k])
    return np.array(out).reshape(-1, 2)


def _reachable(crowd: Crowd, anchor: int, n_waypoints: int) -> frozenset[int]:
    """Waypoints the crowd has a route to from waypoint ``anchor`` (and ``anchor``)."""
    return frozenset(
        j for j in range(n_waypoints) if j == anchor or crowd.route_length_m(anchor, j) is not None
    )


def _walk(
    crowd: Crowd, discs: np.ndarray | None, l_ref: Crowd, config: StockDelayConfig
) -> dict[str, float]:
    """Walk ``crowd``; its window metrics, with detours charged against ``l_ref``'s routes."""
    crowd.step(config.warmup_s, discs)
    delay0 = crowd.delay_s
    walked0 = crowd.walked_s
    crowd.step(config.duration_s, discs)
    delay = crowd.delay_s - delay0
    walked = crowd.walked_s - walked0
    detour = np.zeros(crowd.count)
    trips = [t for t in crowd.trips if t.start_s >= config.warmup_s - 1e-6]
    trip_delays = []
    for t in trips:
        if not t.arrived:
            continue
        extra = 0.0
        if t.from_waypoint >= 0:
            own = crowd.route_length_m(t.from_waypoint, t.to_waypoint)
            ref = l_ref.route_length_m(t.from_waypoint, t.to_waypoint)
            if own is not None and ref is not None and own > 1e-9:
                extra = t.progress_m * (1.0 - ref / own) / t.desired_speed_mps
        detour[t.person] += extra
        trip_delays.append(t.delay_s + extra)
    delay = delay + detour
    n = crowd.count
    return {
        "mean_delay_s": float(delay.mean()) if n else math.nan,
        "p90_delay_s": float(np.percentile(delay, 90)) if n else math.nan,
        "trips": len(trips),
        "trips_not_arrived": sum(not t.arrived for t in trips),
        "mean_trip_delay_s": float(np.mean(trip_delays)) if trip_delays else math.nan,
        "walked_s": float(walked.sum()),
        "detour_s": float(detour.mean()) if n else math.nan,
    }


def _one_seed(
    worlds: dict[str, _World],
    spec: GridSpec,
    waypoints_xy: np.ndarray,
    config: StockDelayConfig,
    seed: int,
) -> dict[str, dict[str, Any]]:
    """The three conditions' metrics for one crowd seed (see the module docstring).

    Raises:
        SceneError: The crowd cannot be spawned (too few waypoints, no room).
    """
    cfg = config.crowd
    # Drawn once, clear of the box at both poses, on the grid where every waypoint counts.
    avoid = np.vstack([worlds["box_at_origin"].discs, worlds["box_at_stock"].discs])
    base = worlds["no_box"].static
    rng = np.random.default_rng(seed)
    starts = Crowd.spawn(base, spec, waypoints_xy, cfg, rng, avoid_discs=avoid).positions

    def crowd_on(static: np.ndarray) -> Crowd:
        return Crowd.spawn(
            static, spec, waypoints_xy, cfg, np.random.default_rng(seed), starts=starts
        )

    nobox = crowd_on(base)
    k = len(waypoints_xy)
    anchor = int(nobox.goals[0]) if cfg.count else 0
    connected = _reachable(nobox, anchor, k)
    out: dict[str, dict[str, Any]] = {}
    for name in CONDITIONS:
        world = worlds[name]
        if name == "no_box":
            crowd, discs, mode = nobox, None, "none"
        else:
            try:
                crowd = crowd_on(world.static)
                cut = _reachable(crowd, anchor, k) != connected
            except SceneError:  # no component keeps two waypoints
                cut = True
            discs, mode = None, "grid"
            if cut:
                crowd, discs, mode = crowd_on(base), world.discs, "discs"
        metrics = _walk(crowd, discs, nobox, config)
        out[name] = {"box_mode": mode, "waypoints": k, **metrics}
    return out


def _box_worlds(
    scene: Scene,
    box: MovableBox,
    origin: Pose,
    final: Pose,
    other_poses: Mapping[str, Pose],
    config: StockDelayConfig,
) -> tuple[GridSpec, dict[str, _World], np.ndarray]:
    """The grid, the three worlds, and the union grid (the box at both poses)."""
    grid = rasterize_scene(scene, config.resolution_m)
    spec = grid.spec
    base = grid.static.copy()
    for other, mask in zip(scene.boxes, grid.box_masks, strict=True):
        if other.name == box.name:
            continue
        if other.name in other_poses:
            mask = box_mask_at(spec, other, *other_poses[other.name])
        base |= mask
    worlds = {"no_box": _World(base, None)}
    for name, pose in (("box_at_origin", origin), ("box_at_stock", final)):
        discs = box_discs((pose[0], pose[1]), (box.size_x_m, box.size_y_m), pose[2])
        worlds[name] = _World(base | box_mask_at(spec, box, *pose), discs)
    union = worlds["box_at_origin"].static | worlds["box_at_stock"].static
    return spec, worlds, union


def stock_pose_delay(
    scene: Scene,
    box_name: str,
    final_pose: Pose,
    config: StockDelayConfig,
    seed: int,
    origin_pose: Pose | None = None,
    other_poses: Mapping[str, Pose] | None = None,
) -> list[dict[str, Any]]:
    """Pedestrian delay with ``box_name`` at ``final_pose``, at its origin, and removed.

    Args:
        scene: The scene (static world and boxes).
        box_name: The moved box.
        final_pose: Its resting pose ``(x [m], y [m], yaw [rad])`` after the removal.
        config: Walk length, seeds, crowd.
        seed: First crowd seed; ``config.seeds`` consecutive seeds are walked.
        origin_pose: The box's pose before the removal (default: its scene pose).
        other_poses: Poses of other boxes (default: their scene poses).

    Returns:
        One row per (seed, condition), conditions in :data:`CONDITIONS` order, with
        ``scene``, ``box``, ``condition``, ``seed``, ``n_people``, ``box_mode``
        (``none``, ``grid``, ``discs``), ``waypoints``, the :data:`METRICS` and
        ``skipped`` (``""``, or why the seed could not be walked, its metrics NaN).
        ``delay_vs_no_box_s`` and ``delay_vs_origin_s`` are the row's ``mean_delay_s``
        minus that of ``no_box`` and of ``box_at_origin`` with the same seed [s].

    Raises:
        SceneError: ``scene`` has no box ``box_name``.
    """
    try:
        box = scene.box(box_name)
    except KeyError:
        raise SceneError(f"scene '{scene.name}' has no box '{box_name}'") from None
    origin = origin_pose or (box.x_m, box.y_m, box.yaw_rad)
    spec, worlds, union = _box_worlds(
        scene, box, tuple(origin), tuple(final_pose), other_poses or {}, config
    )
    cfg = config.crowd
    wp_config = WaypointConfig(radius_m=cfg.radius_m)
    rows: list[dict[str, Any]] = []
    waypoints_xy: np.ndarray | None = None
    reason = ""
    try:
        found = find_waypoints(
            worlds["no_box"].static, spec, wp_config, np.random.default_rng(seed)
        )
        need = cfg.radius_m + cfg.route_margin_m
        waypoints_xy = _shift_waypoints(found.xy, union, spec, need, config.waypoint_shift_m)
    except SceneError as err:
        reason = str(err)
    for s in range(seed, seed + config.seeds):
        head = {"scene": scene.name, "box": box_name, "seed": s, "n_people": cfg.count}
        try:
            if waypoints_xy is None:
                raise SceneError(reason)
            result = _one_seed(worlds, spec, waypoints_xy, config, s)
        except SceneError as err:
            for name in CONDITIONS:
                nan = dict.fromkeys(METRICS, math.nan)
                rows.append(
                    {**head, "condition": name, "box_mode": "", "waypoints": 0, **nan,
                     "skipped": str(err)}
                )  # fmt: skip
            continue
        for name in CONDITIONS:
            r = result[name]
            r["delay_vs_no_box_s"] = r["mean_delay_s"] - result["no_box"]["mean_delay_s"]
            r["delay_vs_origin_s"] = r["mean_delay_s"] - result["box_at_origin"]["mean_delay_s"]
            rows.append({**head, "condition": name, **r, "skipped": ""})
    return rows


def summarise_stock_delay(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over seeds of the ``box_at_stock`` rows of :func:`stock_pose_delay`.

    Returns:
        ``stock_delay_s``, ``origin_delay_s``, ``no_box_delay_s`` (mean per-person delay
        [s] of each condition), ``delay_vs_no_box_s`` and ``delay_vs_origin_s`` (paired
        means [s]) with their standard errors ``*_se_s`` (NaN with one seed),
        ``stock_trips_not_arrived`` (sum), ``stock_box_mode`` (``discs`` when the stock
        pose cut the building for some seed), ``seeds_walked`` and ``skipped`` (the first
        reason when no seed could be walked, else ``""``).
    """
    ok = [r for r in rows if not r["skipped"]]
    by = {c: [r for r in ok if r["condition"] == c] for c in CONDITIONS}
    stock = by["box_at_stock"]
    out: dict[str, Any] = {"seeds_walked": len(stock)}

    def mean(values: list[float]) -> float:
        return float(np.mean(values)) if values else math.nan

    def se(values: list[float]) -> float:
        return (
            float(np.std(values, ddof=1) / math.sqrt(len(values))) if len(values) > 1 else math.nan
        )

    for c, key in (("box_at_stock", "stock"), ("box_at_origin", "origin"), ("no_box", "no_box")):
        out[f"{key}_delay_s"] = mean([r["mean_delay_s"] for r in by[c]])
    for key in ("delay_vs_no_box_s", "delay_vs_origin_s"):
        values = [r[key] for r in stock]
        out[key] = mean(values)
        out[key.removesuffix("_s") + "_se_s"] = se(values)
    out["stock_trips_not_arrived"] = int(sum(r["trips_not_arrived"] for r in stock))
    out["stock_box_mode"] = "discs" if any(r["box_mode"] == "discs" for r in stock) else "grid"
    out["skipped"] = "" if stock else (rows[0]["skipped"] if rows else "no rows")
    return out


def episode_stock_delays(
    episodes: pd.DataFrame,
    resolve_scene: Callable[[str], Scene],
    config: StockDelayConfig,
    seed: int = 0,
) -> Iterator[dict[str, Any]]:
    """One row per (episode, moved box): the delay its stock pose imposes on pedestrians.

    Args:
        episodes: Benchmark rows with ``scene``, ``strategy``, ``seed``,
            ``boxes_initial_json`` and ``boxes_final_json`` (JSON ``{name: [x, y, yaw]}``).
        resolve_scene: Scene name -> :class:`Scene` (e.g.
            :func:`namo_cli.scenes.registry.resolve_scene`).
        config: The walk; a box counts as moved when its centre moved more than
            ``config.moved_threshold_m``.
        seed: First crowd seed, the same for every episode, so that strategies on a
            scene are compared on the same people as well.

    Yields:
        ``scene``, ``strategy``, ``seed`` (the episode's), ``box``, ``moved_m`` [m],
        ``final_x_m``, ``final_y_m``, ``final_yaw_rad``, then
        :func:`summarise_stock_delay`'s columns (``skipped`` non-empty when the crowd
        could not walk there). Other boxes stand at their initial poses of the episode.
    """
    for ep in episodes.to_dict("records"):
        scene = resolve_scene(str(ep["scene"]))
        initial = {k: tuple(map(float, v)) for k, v in json.loads(ep["boxes_initial_json"]).items()}
        final = {k: tuple(map(float, v)) for k, v in json.loads(ep["boxes_final_json"]).items()}
        for name, pose in final.items():
            start = initial.get(name)
            if start is None:
                b = scene.box(name)
                start = (b.x_m, b.y_m, b.yaw_rad)
            moved = math.hypot(pose[0] - start[0], pose[1] - start[1])
            if moved <= config.moved_threshold_m:
                continue
            others = {k: v for k, v in initial.items() if k != name}
            rows = stock_pose_delay(scene, name, pose, config, seed, start, others)
            yield {
                "scene": ep["scene"],
                "strategy": ep["strategy"],
                "seed": int(ep["seed"]),
                "box": name,
                "moved_m": moved,
                "final_x_m": pose[0],
                "final_y_m": pose[1],
                "final_yaw_rad": pose[2],
                **summarise_stock_delay(rows),
            }


def with_count(config: StockDelayConfig, count: int) -> StockDelayConfig:
    """``config`` with ``count`` people (the rest of its crowd unchanged)."""
    return replace(config, crowd=replace(config.crowd, count=count))

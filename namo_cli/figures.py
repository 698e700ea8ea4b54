"""Every picture namo draws (matplotlib, Agg backend, written atomically as PNG).

Colours follow the paper's figures: static obstacles black, movable boxes green, stock
regions blue, the goal red.

matplotlib is imported by the functions that draw, not with this module, and without
``pyplot``: a figure is a plain :class:`matplotlib.figure.Figure` (no global figure
manager, nothing to close), which saves a start-up's worth of imports for the commands
that draw nothing. The PNGs are the same bytes as through ``pyplot``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from namo_cli.artifacts import atomic_path

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from namo_cli.scenes.raster import SceneGrid
    from namo_cli.scenes.scene import Rect, Scene

STATIC_COLOUR = "black"
BOX_COLOUR = "tab:green"
START_COLOUR = "tab:blue"
GOAL_COLOUR = "tab:red"
PATH_COLOUR = "tab:orange"


def _subplots(figsize: tuple[float, float], dpi: float, **kwargs: Any) -> tuple[Figure, Any]:
    """``plt.subplots`` without pyplot: a figure and its axes (or array of axes)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi)
    return fig, fig.subplots(**kwargs)


def _save(fig: Figure, path: Path) -> None:
    """Write ``fig`` as PNG to ``path`` atomically (Agg renders a bare figure's PNG)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")


def _extent(grid: SceneGrid) -> tuple[float, float, float, float]:
    h, w = grid.spec.shape
    r = grid.spec.resolution_m
    x0, y0 = grid.spec.origin_x_m, grid.spec.origin_y_m
    return (x0, x0 + w * r, y0, y0 + h * r)


def _region(ax: Axes, rect: Rect, colour: str, label: str) -> None:
    from matplotlib.patches import Rectangle

    ax.add_patch(
        Rectangle(
            (rect.x_min, rect.y_min),
            rect.x_max - rect.x_min,
            rect.y_max - rect.y_min,
            facecolor=colour,
            alpha=0.2,
            edgecolor=colour,
            linewidth=1.5,
            linestyle="--",
            label=label,
        )
    )


def draw_static(ax: Axes, grid: SceneGrid) -> None:
    """The static map in black on white, in world metres (+y up)."""
    ax.imshow(
        np.where(grid.static, 0.0, 1.0),
        cmap="gray",
        vmin=0.0,
        vmax=1.0,
        origin="lower",
        extent=_extent(grid),
        interpolation="nearest",
    )


def draw_scene(ax: Axes, scene: Scene, grid: SceneGrid) -> None:
    """Draw a scene on ``ax``: static map, boxes, start and goal regions, in metres."""
    from matplotlib.patches import Polygon

    draw_static(ax, grid)
    _region(ax, scene.start_region, START_COLOUR, "start region")
    _region(ax, scene.goal_region, GOAL_COLOUR, "goal region")
    for i, box in enumerate(scene.boxes):
        ax.add_patch(
            Polygon(
                box.corners(),
                closed=True,
                facecolor=BOX_COLOUR,
                edgecolor="darkgreen",
                label="movable box" if i == 0 else None,
            )
        )
        ax.annotate(box.name, (box.x_m, box.y_m), ha="center", va="center", fontsize=6)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_xlim(0, scene.width_m)
    ax.set_ylim(0, scene.height_m)


def save_map_preview(
    path: Path,
    scene: Scene,
    grid: SceneGrid,
    path_xy_m: np.ndarray | None = None,
) -> None:
    """Write the preview of one map: static black, boxes green, regions marked.

    Args:
        path: PNG to write.
        scene: The scene.
        grid: Its rasterisation.
        path_xy_m: ``(N, 2)`` shortest static path between the region centres [m], drawn
            dashed when given (it should cross the boxes: that is the NAMO situation).
    """
    aspect = scene.height_m / scene.width_m
    fig, ax = _subplots((6.0, max(2.5, 6.0 * aspect) + 0.6), 110)
    draw_scene(ax, scene, grid)
    if path_xy_m is not None and len(path_xy_m):
        ax.plot(
            path_xy_m[:, 0], path_xy_m[:, 1], "--", color=PATH_COLOUR, lw=1.2, label="shortest path"
        )
    ax.set_title(f"{scene.name} ({scene.kind})", fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=4, fontsize=7, frameon=False)
    fig.tight_layout()
    _save(fig, path)


STOCK_COLOUR = "tab:blue"
TRAJECTORY_COLOUR = "tab:purple"


def draw_episode(ax: Axes, scene: Scene, grid: SceneGrid, record: dict) -> None:
    """Draw one episode on ``ax`` (paper Fig. 7): initial path, trajectory, boxes, stock poses.

    Args:
        ax: Axes.
        scene: The scene.
        grid: Its rasterisation.
        record: An :class:`~namo_cli.episode.EpisodeRecord` as a dict.
    """
    draw_static(ax, grid)
    initial = np.asarray(record["initial_path_xy_m"], dtype=float)
    if initial.size:
        ax.plot(*initial.T, "--", color=PATH_COLOUR, lw=1.2, label="initial shortest path")
    traj = np.asarray(record["trajectory_xy_m"], dtype=float)
    if traj.size:
        ax.plot(*traj.T, "-", color=TRAJECTORY_COLOUR, lw=1.6, label="executed trajectory")
    sizes = {b.name: (b.size_x_m, b.size_y_m) for b in scene.boxes}
    # Final poses first, so that the outline of an unmoved box stays visible on top.
    for i, (name, pose) in enumerate(record["boxes_final"].items()):
        _box_patch(ax, pose, sizes[name], fill=True, label="box, final" if i == 0 else None)
    for i, (name, pose) in enumerate(record["boxes_initial"].items()):
        _box_patch(ax, pose, sizes[name], fill=False, label="box, initial" if i == 0 else None)
    for i, rem in enumerate(record["removals"]):
        sx, sy = rem["stock_xy_m"]
        ax.plot(
            sx,
            sy,
            "s",
            ms=7,
            mfc="none",
            mec=STOCK_COLOUR,
            mew=1.5,
            label="stock pose" if i == 0 else None,
        )
    for d in record["decisions"]:
        x, y = d["robot_xy_m"]
        ax.plot(x, y, "o", color="black", ms=3)
        ax.annotate(
            f"{d['box']}: {d['action']}",
            (x, y),
            xytext=(4, 4),
            textcoords="offset points",
            fontsize=6,
        )
    sx, sy = record["start_xy_m"]
    gx, gy = record["goal_xy_m"]
    ax.plot(sx, sy, "o", color=START_COLOUR, ms=6, label="start")
    ax.plot(gx, gy, "s", color=GOAL_COLOUR, ms=6, label="goal")
    ax.set_aspect("equal")
    ax.set_xlim(0, scene.width_m)
    ax.set_ylim(0, scene.height_m)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _box_patch(
    ax: Axes, pose: list[float], size: tuple[float, float], fill: bool, label: str | None
) -> None:
    from matplotlib.patches import Polygon

    x, y, yaw = pose
    c, s = np.cos(yaw), np.sin(yaw)
    hx, hy = size[0] / 2.0, size[1] / 2.0
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    corners = local @ np.array([[c, -s], [s, c]]).T + np.array([x, y])
    ax.add_patch(
        Polygon(
            corners,
            closed=True,
            fill=fill,
            facecolor=BOX_COLOUR,
            edgecolor="darkgreen",
            lw=1.2,
            ls="-" if fill else "--",
            label=label,
        )
    )


def save_episode_picture(path: Path, scene: Scene, grid: SceneGrid, record: dict) -> None:
    """Write the picture of one episode (map, paths, boxes, stock poses, decisions)."""
    aspect = scene.height_m / scene.width_m
    fig, ax = _subplots((6.5, max(2.8, 6.5 * aspect) + 0.8), 120)
    draw_episode(ax, scene, grid, record)
    status = (
        f"{record['total_s']:.1f} s" if record["success"] else f"failed: {record['failure_reason']}"
    )
    ax.set_title(
        f"scene {scene.name}, {record['strategy']}, seed {record['seed']}: {status}", fontsize=9
    )
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4, fontsize=6.5, frameon=False)
    fig.tight_layout()
    _save(fig, path)


STRATEGY_COLOURS = {
    "bypass": "tab:orange",
    "removal": "tab:green",
    "detour_first": "tab:purple",
    "ours": "tab:blue",
    "oracle": "tab:gray",
}


def save_total_time_bars(path: Path, summary, tier: str) -> None:
    """Bar chart of mean total time per environment and strategy, std as error bars.

    Args:
        path: PNG to write.
        summary: :func:`namo_cli.tables.summarise` output.
        tier: Which tier's rows to draw.
    """
    part = summary[summary["tier"] == tier]
    envs = list(dict.fromkeys(part["scene"]))
    strategies = list(dict.fromkeys(part["strategy"]))
    width = 0.8 / max(len(strategies), 1)
    fig, ax = _subplots((1.2 + 1.1 * len(envs), 3.4), 120)
    for k, strategy in enumerate(strategies):
        rows = part[part["strategy"] == strategy].set_index("scene").reindex(envs)
        xs = np.arange(len(envs)) + (k - (len(strategies) - 1) / 2) * width
        ax.bar(
            xs,
            rows["total_mean_s"],
            width,
            yerr=rows["total_std_s"],
            capsize=2,
            color=STRATEGY_COLOURS.get(strategy),
            label=strategy,
        )
    ax.set_xticks(np.arange(len(envs)), envs)
    ax.set_xlabel("environment")
    ax.set_ylabel("total time [s]")
    ax.legend(fontsize=7, ncol=len(strategies), loc="upper left")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    _save(fig, path)


def save_strategy_panels(path: Path, scene: Scene, grid: SceneGrid, records: list[dict]) -> None:
    """One panel per strategy on the same draw (paper Fig. 7)."""
    aspect = scene.height_m / scene.width_m
    n = len(records)
    fig, axes = _subplots((4.2 * n, 4.2 * aspect + 1.2), 110, nrows=1, ncols=n, squeeze=False)
    for ax, record in zip(axes[0], records, strict=True):
        draw_episode(ax, scene, grid, record)
        status = f"{record['total_s']:.1f} s" if record["success"] else "failed"
        ax.set_title(f"{record['strategy']}: {status}", fontsize=9)
    legend: dict[str, object] = {}
    for ax in axes[0]:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(label, handle)
    fig.legend(
        list(legend.values()), list(legend), loc="lower center", ncol=5, fontsize=7, frameon=False
    )
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    _save(fig, path)

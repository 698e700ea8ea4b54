"""Scenes back to scene files: ``Scene -> YAML text`` that loads back to the same scene.

The text follows the hand-written files' layout (flow lists for coordinates, one line per
rectangle and per box) so that a written scene stays easy to read and edit. Floats are
written with ``repr``, hence exactly: ``load_scene_file(write_scene_file(s, p)) == s``.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from namo_cli.errors import SceneError
from namo_cli.scenes.scene import Scene
from namo_cli.scenes.schema import check_scene_data


class _Flow(dict):  # type: ignore[type-arg]
    """A mapping written on one line (a box)."""


class _Dumper(yaml.SafeDumper):
    """Safe YAML with coordinate lists and boxes in flow style, lists indented."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        super().increase_indent(flow, False)


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    flat = all(not isinstance(v, (list, dict)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flat and bool(data))


def _represent_flow(dumper: yaml.SafeDumper, data: _Flow) -> yaml.Node:
    return dumper.represent_mapping("tag:yaml.org,2002:map", dict(data), flow_style=True)


def _represent_str(dumper: yaml.SafeDumper, data: str) -> yaml.Node:
    # Long prose (descriptions) folded over several lines, as the shipped files write it.
    style = "|" if "\n" in data else (">" if len(data) > 80 else None)
    return dumper.represent_scalar("tag:yaml.org,2002:str", data, style=style)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(str, _represent_str)
_Dumper.add_representer(_Flow, _represent_flow)


def _plain(value: Any) -> Any:
    """Free-form data (``properties``) as YAML-safe builtins."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def scene_data(scene: Scene, relative_to: Path | None = None) -> dict[str, Any]:
    """The scene as file data; a static map's path relative to ``relative_to`` if given."""
    data = scene.to_dict()
    if scene.static_map is not None and relative_to is not None:
        # Relative only when the map sits in the file's folder tree; absolute otherwise (and
        # on another drive, where relpath fails).
        with contextlib.suppress(ValueError):
            rel = os.path.relpath(scene.static_map.source, relative_to)
            if not rel.startswith(".."):
                data["static_map"] = rel
    if "properties" in data:
        data["properties"] = _plain(data["properties"])
    return data


def scene_to_yaml(scene: Scene, relative_to: Path | None = None, header: str = "") -> str:
    """The scene file text.

    Args:
        scene: The scene.
        relative_to: Folder the file will be in: a static map inside it is referred to
            by a relative path (absolute otherwise).
        header: Comment lines put first (each prefixed ``# ``).

    Raises:
        SceneError: The scene breaks the schema (e.g. a name that is not an identifier).
    """
    data = scene_data(scene, relative_to)
    check_scene_data(data, f"scene '{scene.name}'")
    layout: dict[str, Any] = {}
    for key, value in data.items():
        if key == "boxes":
            value = [_Flow(b) for b in value]
        layout[key] = value
    text = yaml.dump(
        layout, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100, indent=2
    )
    comments = "".join(f"# {line}\n".replace("# \n", "#\n") for line in header.splitlines())
    return comments + text


def write_scene_file(scene: Scene, path: Path, header: str = "") -> Path:
    """Write ``scene`` to ``path`` (atomically; parent folders made).

    Returns:
        The path written.

    Raises:
        SceneError: The scene breaks the schema, or the path is a folder.
    """
    path = Path(path)
    if path.is_dir():
        raise SceneError(f"scene file {path} is a folder; give a file name ending in .yaml")
    text = scene_to_yaml(scene, relative_to=path.resolve().parent, header=header)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Atomic (temporary file + rename), without pulling in the artifacts module's pandas.
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        # mkstemp makes 0600 files; a scene file is shared like any other (umask applies).
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path

"""SVG drawings as closed outlines: what the scenario importers read from an SVG file.

An SVG file is read with the standard library's XML parser; every ``<path>`` (and the
basic shapes ``<rect>``, ``<polygon>``, ``<circle>``, ``<ellipse>``) outside ``<defs>``
and friends becomes an :class:`SvgShape`: its attributes (by local name, so that
``namo:type`` reads as ``type``), the ids of the groups it sits in, and its outline as
rings of points in the document's user units, every ``transform`` of the element and
its ancestors applied. ``svgelements`` (MIT) parses the path data and the transforms;
curves and arcs are flattened into segments of at most ``step`` user units.

Coordinates stay the SVG's (y down, user units): turning them into metres with y up is
the importer's business, since the unit depends on the scenario format.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from namo_cli.errors import SceneError

#: Elements whose content is not drawn where it stands (or is not a drawing at all).
_SKIP = {
    "defs",
    "metadata",
    "namedview",
    "clipPath",
    "mask",
    "symbol",
    "pattern",
    "marker",
    "style",
    "script",
    "title",
    "desc",
    "namo_config",
}
_SHAPES = {"path", "rect", "polygon", "polyline", "circle", "ellipse"}


@dataclass(frozen=True)
class SvgShape:
    """One drawn element as closed rings.

    Attributes:
        tag: Local tag name (``path``, ``rect``...).
        attrs: Attributes by local name (namespaces dropped).
        groups: Ids of the enclosing ``<g>`` elements, outermost first.
        rings: Each subpath as ``(N, 2)`` points [user units], closing point dropped.
    """

    tag: str
    attrs: dict[str, str]
    groups: tuple[str, ...]
    rings: tuple[np.ndarray, ...]

    @property
    def id(self) -> str:
        return self.attrs.get("id", "")

    @property
    def type(self) -> str:
        return self.attrs.get("type", "")


@dataclass(frozen=True)
class SvgDocument:
    """An SVG file's view box, its drawn shapes and its root element.

    Attributes:
        view_box: ``(min_x, min_y, width, height)`` [user units].
        shapes: Every drawn shape, in document order.
        groups: Id -> the shapes inside that ``<g>`` (at any depth).
        root: The parsed root element (for non-SVG elements such as ``<namo_config>``).
    """

    view_box: tuple[float, float, float, float]
    shapes: tuple[SvgShape, ...]
    groups: dict[str, list[SvgShape]] = field(default_factory=dict)
    root: ET.Element | None = None

    def by_id(self, ident: str) -> SvgShape | None:
        """The shape with id ``ident`` (None when no shape has it)."""
        for shape in self.shapes:
            if shape.id == ident:
                return shape
        return None


def local(name: str) -> str:
    """``{namespace}tag`` or ``prefix:tag`` -> ``tag``."""
    return name.rsplit("}", 1)[-1].rsplit(":", 1)[-1]


def _attrs(el: ET.Element) -> dict[str, str]:
    out: dict[str, str] = {}
    for key, value in el.attrib.items():
        name = local(key)
        # A plain attribute wins over a namespaced one of the same local name.
        if name not in out or "}" not in key:
            out[name] = value
    return out


def _flatten(path: object, step: float) -> list[np.ndarray]:
    """Rings of a (transformed) svgelements Path, curves cut into chords <= ``step``."""
    import svgelements as se

    rings: list[np.ndarray] = []
    for sub in path.as_subpaths():  # type: ignore[attr-defined]
        pts: list[tuple[float, float]] = []
        for seg in se.Path(sub):
            if isinstance(seg, se.Move):
                pts.append((seg.end.x, seg.end.y))
            elif isinstance(seg, (se.Line, se.Close)):
                if seg.end is not None:
                    pts.append((seg.end.x, seg.end.y))
            elif seg.end is not None:
                length = seg.length(error=1e-4)
                n = min(max(math.ceil(length / step), 1), 256)
                for x, y in seg.npoint(np.linspace(0.0, 1.0, n + 1)[1:]):
                    pts.append((float(x), float(y)))
        ring = np.asarray(pts, dtype=float).reshape(-1, 2)
        if len(ring) > 1 and np.allclose(ring[0], ring[-1], rtol=0, atol=1e-9):
            ring = ring[:-1]
        if len(ring):
            # Consecutive repeats (a zero-length segment) carry no shape.
            keep = np.ones(len(ring), dtype=bool)
            keep[1:] = np.any(np.abs(np.diff(ring, axis=0)) > 1e-12, axis=1)
            rings.append(ring[keep])
    return rings


def _element_path(tag: str, a: dict[str, str]) -> object | None:
    import svgelements as se

    if tag == "path":
        return se.Path(a["d"]) if a.get("d") else None
    if tag == "rect":
        x, y, w, h = (a.get(k, 0) for k in ("x", "y", "width", "height"))
        return se.Path(se.Rect(x=x, y=y, width=w, height=h))
    if tag in ("polygon", "polyline"):
        return se.Path(se.Polygon(a.get("points", ""))) if a.get("points") else None
    if tag == "circle":
        return se.Path(se.Circle(cx=a.get("cx", 0), cy=a.get("cy", 0), r=a.get("r", 0)))
    if tag == "ellipse":
        cx, cy, rx, ry = (a.get(k, 0) for k in ("cx", "cy", "rx", "ry"))
        return se.Path(se.Ellipse(cx=cx, cy=cy, rx=rx, ry=ry))
    return None


def read_svg(path: Path, step: float = 1.0) -> SvgDocument:
    """Read an SVG file's view box and shapes.

    Args:
        path: The ``.svg`` file.
        step: Longest chord when flattening curves and arcs [user units].

    Raises:
        SceneError: One line: unreadable XML, no ``<svg>`` root, a bad ``viewBox``, or path
            data that cannot be parsed (naming the element's id).
    """
    import svgelements as se

    where = f"SVG {path}"
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise SceneError(f"{where}: not well-formed XML ({exc})") from None
    except OSError as exc:
        raise SceneError(f"{where}: cannot read it ({exc.strerror or exc})") from None
    if local(root.tag) != "svg":
        raise SceneError(f"{where}: the root element is <{local(root.tag)}>, not <svg>")
    box = _attrs(root).get("viewBox")
    try:
        values = [float(v) for v in (box or "").replace(",", " ").split()]
    except ValueError:
        values = []
    if len(values) != 4 or values[2] <= 0 or values[3] <= 0 or not all(map(math.isfinite, values)):
        raise SceneError(f"{where}: needs a viewBox 'min_x min_y width height', got {box!r}")
    shapes: list[SvgShape] = []
    groups: dict[str, list[SvgShape]] = {}

    def walk(el: ET.Element, matrix: se.Matrix, chain: tuple[str, ...]) -> None:
        for child in el:
            if not isinstance(child.tag, str):
                continue  # comments, processing instructions
            tag = local(child.tag)
            if tag in _SKIP:
                continue
            a = _attrs(child)
            own = matrix
            if a.get("transform"):
                try:
                    own = se.Matrix(a["transform"]) * matrix
                except (ValueError, IndexError) as exc:
                    raise SceneError(
                        f"{where}: element '{a.get('id', tag)}' has a bad transform ({exc})"
                    ) from None
            if tag in ("g", "svg", "a"):
                walk(child, own, (*chain, a["id"]) if a.get("id") else chain)
                continue
            if tag not in _SHAPES:
                continue
            try:
                drawn = _element_path(tag, a)
                rings = _flatten(abs(drawn * own), step) if drawn is not None else []
            except (ValueError, IndexError, TypeError, ZeroDivisionError) as exc:
                raise SceneError(
                    f"{where}: cannot read the outline of '{a.get('id', tag)}' ({exc})"
                ) from None
            shape = SvgShape(tag, a, chain, tuple(rings))
            shapes.append(shape)
            for gid in chain:
                groups.setdefault(gid, []).append(shape)

    walk(root, se.Matrix(), ())
    return SvgDocument(
        view_box=(values[0], values[1], values[2], values[3]),
        shapes=tuple(shapes),
        groups=groups,
        root=root,
    )

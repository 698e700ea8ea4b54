"""The scene file's JSON Schema (``scene.schema.json``, shipped in the package) and its check.

Every key of a scene file is described in the schema; :func:`check_scene_data` validates
parsed YAML against it and turns the first fault into one line that names the file and
the key path, e.g. ``scene file foo.yaml: boxes[2].size_m[0]: must be > 0, got -0.1``.
JSON Schema cannot say that a number is finite, so NaN and infinities are caught here
too; geometric checks (``x_max > x_min``, simple polygons, unique names) follow in
:func:`namo_cli.scenes.scene.scene_from_dict`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from functools import cache
from importlib import resources
from typing import Any

from namo_cli.errors import SceneError

SCHEMA_FILE = "scene.schema.json"

_TYPE_WORDS = {
    "number": "a number",
    "integer": "an integer",
    "string": "a string",
    "array": "a list",
    "object": "a mapping",
    "null": "empty",
    "boolean": "true or false",
}
_BOX_FORMS = (
    "needs exactly one form: center_m + size_m (a rectangle), polygon_m (a polygon in the "
    "scene frame), or center_m + outline_m (a polygon in the box frame)"
)


def scene_schema() -> dict[str, Any]:
    """The scene file schema (JSON Schema draft 2020-12) as a mapping."""
    text = resources.files("namo_cli.scenes").joinpath(SCHEMA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


@cache
def _validator() -> Any:
    # jsonschema is imported here, not at module import: most commands never load a file.
    from jsonschema import Draft202012Validator

    # The schema itself is checked by the tests (check_schema costs 20 ms per process).
    return Draft202012Validator(scene_schema())


def key_path(parts: Iterable[str | int]) -> str:
    """``("boxes", 2, "size_m", 0)`` -> ``"boxes[2].size_m[0]"``."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _non_finite(
    data: Any, parts: tuple[str | int, ...] = ()
) -> tuple[tuple[str | int, ...], float] | None:
    """The path of the first NaN or infinite number (``properties`` skipped: free-form)."""
    if isinstance(data, float) and not math.isfinite(data):
        return parts, data
    if isinstance(data, dict):
        for key, value in data.items():
            if not parts and key == "properties":
                continue
            found = _non_finite(value, (*parts, str(key)))
            if found:
                return found
    if isinstance(data, list):
        for i, value in enumerate(data):
            found = _non_finite(value, (*parts, i))
            if found:
                return found
    return None


def _message(error: Any) -> str:
    """One phrase for one jsonschema error (without the key path)."""
    kind, value, instance = error.validator, error.validator_value, error.instance
    schema = error.schema if isinstance(error.schema, dict) else {}
    if kind == "required":
        missing = [k for k in value if isinstance(instance, dict) and k not in instance]
        return f"missing key '{missing[0] if missing else value[0]}'"
    if kind == "additionalProperties":
        known = list(schema.get("properties", {}))
        unknown = sorted(str(k) for k in instance if k not in known)
        return f"unknown key '{unknown[0]}' (known: {', '.join(known)})"
    if kind == "type":
        types = [value] if isinstance(value, str) else list(value)
        words = " or ".join(_TYPE_WORDS.get(t, t) for t in types)
        return f"must be {words}, got {_short(instance)}"
    if kind in ("minItems", "maxItems"):
        lo, hi = schema.get("minItems"), schema.get("maxItems")
        what = "vertices" if lo == 3 else "numbers"
        if lo == hi:
            return f"must be a list of {lo} {what}, got {_short(instance)}"
        bound = f"at least {lo}" if kind == "minItems" else f"at most {hi}"
        return f"must have {bound} {what}, got {len(instance)}"
    if kind == "exclusiveMinimum":
        return f"must be > {value}, got {_short(instance)}"
    if kind == "minimum":
        return f"must be >= {value}, got {_short(instance)}"
    if kind == "maximum":
        return f"must be <= {value}, got {_short(instance)}"
    if kind == "enum":
        return f"must be one of {list(value)}, got {_short(instance)}"
    if kind == "pattern":
        return f"must be an identifier (letters, digits, '_' and '-'), got {_short(instance)}"
    if kind == "minLength":
        return "must not be empty"
    if kind in ("oneOf", "anyOf"):
        return _BOX_FORMS
    return str(error.message).splitlines()[0]


def _order(error: Any) -> tuple[Any, ...]:
    # The shallowest fault first, then document order, then specific over "oneOf".
    parts = tuple((0, p) if isinstance(p, int) else (1, str(p)) for p in error.absolute_path)
    return (len(parts), parts, error.validator in ("oneOf", "anyOf"))


def check_scene_data(data: Any, source: str) -> None:
    """Validate parsed scene data against the schema.

    Args:
        data: The parsed YAML.
        source: Prefix of the error line, e.g. ``"scene file foo.yaml"``.

    Raises:
        SceneError: ``"<source>: <key path>: <what is wrong>"``, one line.
    """
    if not isinstance(data, dict):
        raise SceneError(f"{source}: a scene must be a mapping, got {type(data).__name__}")
    errors = list(_validator().iter_errors(data))
    if errors:
        error = min(errors, key=_order)
        path = key_path(error.absolute_path)
        raise SceneError(f"{source}: {path + ': ' if path else ''}{_message(error)}")
    bad = _non_finite(data)
    if bad is not None:
        raise SceneError(f"{source}: {key_path(bad[0])}: must be finite, got {bad[1]}")

"""Stage ``repro``: every built stage in order (caching and ``--force`` come with issue #8)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from namo_cli.params import Params
from stages import generate_maps

#: The pipeline, in order: (stage name, run function).
PIPELINE = (("generate-maps", generate_maps.run),)


def run(params: Params, root: Path) -> dict[str, Any]:
    """Run the pipeline's built stages in order; return each stage's summary."""
    return {name: fn(params, root) for name, fn in PIPELINE}

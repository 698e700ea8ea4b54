"""The architecture as a test: imports point down the layers, and no import closes a loop.

Every ``import`` in ``namo_cli/`` and ``stages/`` counts, also those inside functions
(lazy, for start-up speed) and under ``TYPE_CHECKING``: a layer may import from its own
layer or below, never above, and the module graph has no cycle. The layers are the
README's "Layout" section, lowest first.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: Lowest first; a module belongs to the first layer one of whose prefixes it starts with.
LAYERS: tuple[tuple[str, ...], ...] = (
    (
        "namo_cli.errors",
        "namo_cli.failures",
        "namo_cli.timing",
        "namo_cli.progress",
        "namo_cli.quiet",
    ),
    ("namo_cli.params", "namo_cli.artifacts"),
    ("namo_cli.geometry",),
    ("namo_cli.scenes",),
    ("namo_cli.sim", "namo_cli.people"),
    ("namo_cli.belief", "namo_cli.planning"),
    ("namo_cli.stock", "namo_cli.cost"),
    ("namo_cli.removal",),
    ("namo_cli.platforms",),
    ("namo_cli.decision", "namo_cli.boxes_in_view"),
    ("namo_cli.strategies",),
    ("namo_cli.episode",),
    ("namo_cli.oracle",),
    ("namo_cli.factory",),
    (
        "namo_cli.experiments",
        "namo_cli.tables",
        "namo_cli.figures",
        "namo_cli.maps",
        "namo_cli.animation",
    ),
    ("namo_cli.pipeline",),
    ("stages",),
    ("namo_cli.cli",),
)


def _modules() -> dict[str, Path]:
    mods = {}
    for package in ("namo_cli", "stages"):
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            mods[name] = path
    return mods


MODULES = _modules()


def layer_of(module: str) -> int:
    """The layer index of a module (``namo_cli`` itself, the package, is below all)."""
    if module == "namo_cli":
        return -1
    for k, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return k
    raise AssertionError(f"{module} is in no layer: add it to LAYERS (and the README)")


def _imports(module: str) -> set[str]:
    path = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                here = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
                here = here[: len(here) - (node.level - 1)]
                base = ".".join([*here, base] if base else here)
            targets = [f"{base}.{a.name}" for a in node.names] + [base]
        else:
            continue
        for target in targets:
            while target and target not in MODULES:
                target = target.rpartition(".")[0]
            if target and target != module:
                found.add(target)
    return found


GRAPH = {m: _imports(m) for m in MODULES}


def test_every_module_has_a_layer() -> None:
    for module in MODULES:
        layer_of(module)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_point_down(module: str) -> None:
    mine = layer_of(module)
    up = sorted(t for t in GRAPH[module] if layer_of(t) > mine)
    assert not up, f"{module} (layer {mine}) imports from a higher layer: {up}"


def test_no_import_closes_a_loop() -> None:
    # Tarjan's strongly connected components: any component of two or more is a loop.
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    loops: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                loops.append(sorted(component))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert not loops, f"import loops: {loops}"


def test_the_learned_estimator_knows_no_simulator() -> None:
    """``cost/`` (masks, network, training, the estimator) imports neither the simulator
    nor the episode code: it learns from a table, whoever made it."""
    for module, targets in GRAPH.items():
        if module == "namo_cli.cost" or module.startswith("namo_cli.cost."):
            bad = sorted(
                t
                for t in targets
                if t.startswith(("namo_cli.sim", "namo_cli.episode", "namo_cli.platforms"))
                or t.startswith(("namo_cli.removal", "namo_cli.experiments"))
            )
            assert not bad, f"{module} imports {bad}"


def test_the_check_can_fail() -> None:
    """The graph sees function-level imports (a test that could not fail is a defect)."""
    assert "namo_cli.platforms.simple" in GRAPH["namo_cli.platforms.tiers"]
    assert layer_of("namo_cli.cli") > layer_of("stages") > layer_of("namo_cli.episode")

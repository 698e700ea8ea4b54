"""Interaction planning, symbolic part (paper III-D): the nav / load / unload task planner.

The paper generates the action sequence with PDDLStream, which is not packaged. Here the
same structure runs on packaged parts: the PDDL domain ``domain.pddl`` beside this file
(the paper's m = 3 actions), a problem written as PDDL text from a :class:`Situation`,
both read by :mod:`namo_cli.planning.pddl` (STRIPS with typing and negative
preconditions), grounded here (static facts are compiled away), and solved by a
classical planner:

- ``"lapkt-brfs"`` (default): LAPKT's breadth-first search engine (``BRFS_Planner``),
  driven in process through its STRIPS interface; it writes its plan to a file in a
  temporary directory, which is read back and checked against the ground task.
- ``"bfs"``: a breadth-first search over the same ground operators, written here.

Both return a shortest plan and expand operators in grounding order, so they give the same
plan; the tests hold them to that. The domain is read once per process. tarski's parser,
which read both texts until the reader of :mod:`~namo_cli.planning.pddl` replaced it (20 of
a plan's 24 ms), is the tests' reference for the ground tasks.

The LAPKT engine prints its progress from C++; file descriptor 1 is pointed at a file in the
temporary directory for the duration of the call. That is process-wide: do not plan from
two threads at once. (LAPKT's ``BFWS`` would also write ``execution.details`` into the
working directory, one more reason to use BRFS, which writes nothing outside its paths.)
LAPKT 0.2.1 also never frees its ground problem (``~STRIPS_Interface`` does not delete it):
each call leaks ~35 KB (one box) to ~130 KB (two boxes), measured. Harmless for the plans
of an episode or a cost-collection run; for loops of many thousands of plans use
``"bfs"``, which gives the same plans.

Licence, from the wheel's METADATA: lapkt 0.2.1 is MIT (also stated in the header of
``lapkt/load_planner.py``), as this project; pyperplan (GPL-3.0) is deliberately not used.
"""

from __future__ import annotations

import ctypes
import functools
import os
import re
import sys
import tempfile
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

from namo_cli.planning.pddl import Atom as PddlAtom
from namo_cli.planning.pddl import Domain, PddlError, Problem, read_domain, read_problem
from namo_cli.planning.pddl import Literal as PddlLiteral

PlannerName = Literal["lapkt-brfs", "bfs"]


def _lapkt_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("lapkt") is not None


#: LAPKT when installed (``pip install 'namo[lapkt]'``: wheels exist for Linux x86_64 with
#: glibc >= 2.35 and Windows), else the breadth-first search here; both give the same plans.
DEFAULT_PLANNER: PlannerName = "lapkt-brfs" if _lapkt_available() else "bfs"
ActionName = Literal["nav", "load", "unload"]
PoseRole = Literal["start", "grasp", "drop", "resume", "place", "stock"]

_MAX_BFS_STATES = 1_000_000


class TaskPlanningError(RuntimeError):
    """The task planner found no plan (or could not run); the caller reports it."""


# --------------------------------------------------------------------------- data types


@dataclass(frozen=True, order=True)
class PoseRef:
    """A symbolic pose: its role and, for per-box poses, the box it belongs to.

    Robot poses: ``start`` (where the robot is when it plans), ``grasp`` (where it stands
    to load the box), ``drop`` (where it stands to set the box down), ``resume`` (where it
    rejoins its path). Box poses: ``place`` (where the box rests now), ``stock`` (its pose
    in the stock region). The caller maps each to geometry.
    """

    role: PoseRole
    box: str | None = None

    def __str__(self) -> str:
        return self.role if self.box is None else f"{self.role}({self.box})"


@dataclass(frozen=True)
class PlanStep:
    """One action of a task plan.

    Attributes:
        name: ``nav``, ``load`` or ``unload``.
        box: For ``load``/``unload`` the box handled; for ``nav`` the box being carried
            (a pull to the stock region), or None when the hand is empty.
        from_pose: For ``nav`` the robot pose it leaves; None for ``load``/``unload``.
        to_pose: For ``nav`` the robot pose it reaches; for ``load``/``unload`` the robot
            pose where the action happens.
        box_pose: For ``load`` the pose the box leaves (``place``); for ``unload`` the pose
            it is set down at (``stock``); None for ``nav``.
    """

    name: ActionName
    box: str | None
    from_pose: PoseRef | None
    to_pose: PoseRef
    box_pose: PoseRef | None = None


@dataclass(frozen=True)
class TaskPlan:
    """A task plan and how it was found.

    Attributes:
        steps: The actions in execution order.
        pddl: The same plan as ground PDDL actions, e.g. ``"(nav start b0-box1-grasp)"``.
        planning_s: Wall-clock time of writing, parsing, grounding and solving [s].
        planner: Which planner found it.
    """

    steps: tuple[PlanStep, ...]
    pddl: tuple[str, ...]
    planning_s: float
    planner: PlannerName

    @property
    def names(self) -> tuple[ActionName, ...]:
        """The action names in order, e.g. ``("nav", "load", "nav", "unload")``."""
        return tuple(s.name for s in self.steps)


@dataclass(frozen=True)
class Situation:
    """What the task planner is told (the paper's initial and goal states, locally).

    The robot stands at ``start`` with an empty hand. Every box in ``remove`` must end at
    its stock pose; boxes in ``keep`` are in the planning region but stay where they are.

    Attributes:
        remove: Boxes to put in their stock regions (names as in the scene).
        keep: Other boxes in the planning region, left in place.
        resume: Also end the plan at ``resume`` (the point where the robot rejoins its path).
        no_grasp: Boxes in ``remove`` with no reachable grasp pose (motion planning found
            none): they cannot be loaded.
        no_stock: Boxes in ``remove`` with no stock region: they cannot be set down.
    """

    remove: tuple[str, ...]
    keep: tuple[str, ...] = ()
    resume: bool = False
    no_grasp: frozenset[str] = frozenset()
    no_stock: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        names = (*self.remove, *self.keep)
        if any(not isinstance(n, str) or not n for n in names):
            raise ValueError(f"box names must be non-empty strings, got {names!r}")
        if len(set(names)) != len(names):
            raise ValueError(f"box names must be unique across remove and keep, got {names!r}")
        for what, subset in (("no_grasp", self.no_grasp), ("no_stock", self.no_stock)):
            stray = sorted(set(subset) - set(self.remove))
            if stray:
                raise ValueError(f"{what} names boxes that are not to be removed: {stray}")


# --------------------------------------------------------------------------- PDDL text


def domain_path() -> Path:
    """Path of the shipped PDDL domain (``nav``, ``load``, ``unload``)."""
    return Path(__file__).with_name("domain.pddl")


@dataclass(frozen=True)
class _Naming:
    """PDDL object names for a situation, and the way back to boxes and poses."""

    box_id: dict[str, str]
    boxes: dict[str, str]
    poses: dict[str, PoseRef]

    def pose_id(self, ref: PoseRef) -> str:
        return ref.role if ref.box is None else f"{self.box_id[ref.box]}-{ref.role}"


def _naming(situation: Situation) -> _Naming:
    """Give every box a valid, unique PDDL name (scene names may be any string)."""
    box_id: dict[str, str] = {}
    for i, name in enumerate((*situation.remove, *situation.keep)):
        slug = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")
        box_id[name] = f"b{i}-{slug}" if slug else f"b{i}"
    poses = {"start": PoseRef("start")}
    if situation.resume:
        poses["resume"] = PoseRef("resume")
    for name in situation.remove:
        for role in ("grasp", "drop", "place", "stock"):
            poses[f"{box_id[name]}-{role}"] = PoseRef(role, name)
    for name in situation.keep:
        poses[f"{box_id[name]}-place"] = PoseRef("place", name)
    return _Naming(box_id, {v: k for k, v in box_id.items()}, poses)


def _problem_text(situation: Situation, naming: _Naming) -> str:
    ids = naming.box_id
    init = ["(at start)", "(hand-empty)"]
    goal = []
    for name in situation.remove:
        b = ids[name]
        init.append(f"(box-at {b} {b}-place)")
        if name not in situation.no_grasp:
            init.append(f"(grasp-pose {b} {b}-place {b}-grasp)")
        if name not in situation.no_stock:
            init.append(f"(stock-pose {b} {b}-stock {b}-drop)")
        goal.append(f"(box-at {b} {b}-stock)")
    for name in situation.keep:
        init.append(f"(box-at {ids[name]} {ids[name]}-place)")
    goal.append("(hand-empty)")
    if situation.resume:
        goal.append("(at resume)")
    sep = "\n    "
    objects = [f"{' '.join(naming.poses)} - pose"]
    if ids:
        objects.append(f"{' '.join(ids.values())} - box")
    return (
        "(define (problem namo-removal)\n"
        "  (:domain namo-interaction)\n"
        f"  (:objects{sep}{sep.join(objects)})\n"
        f"  (:init{sep}{sep.join(init)})\n"
        f"  (:goal (and {' '.join(goal)})))\n"
    )


def problem_pddl(situation: Situation) -> str:
    """The PDDL problem for a situation, against the domain at :func:`domain_path`.

    Box ``i`` of ``remove + keep`` is the object ``b<i>-<slug of its name>``; its poses are
    that name with ``-grasp``, ``-drop``, ``-place`` and ``-stock`` appended.
    """
    return _problem_text(situation, _naming(situation))


# --------------------------------------------------------------------------- grounding


@dataclass(frozen=True)
class _Op:
    """A ground operator; fluents as indices into ``_GroundTask.fluents``."""

    name: str
    schema: str
    args: tuple[str, ...]
    pre_pos: tuple[int, ...]
    pre_neg: tuple[int, ...]
    add: tuple[int, ...]
    delete: tuple[int, ...]


@dataclass(frozen=True)
class _GroundTask:
    fluents: tuple[str, ...]
    ops: tuple[_Op, ...]
    init: frozenset[int]
    goal_pos: tuple[int, ...]
    goal_neg: tuple[int, ...]


def _atom_key(atom: PddlAtom, binding: dict[str, str]) -> str:
    """The ground atom's name, e.g. ``(at start)``."""
    pred, args = atom
    return f"({' '.join([pred, *(binding.get(a, a) for a in args)])})"


def _bindings(
    params: Sequence[str],
    domains: Sequence[Sequence[str]],
    static_at: Sequence[Sequence[PddlLiteral]],
    init_atoms: set[str],
) -> Iterator[dict[str, str]]:
    """Parameter bindings, the last parameter varying fastest; static literals prune as
    soon as their last variable is bound."""
    binding: dict[str, str] = {}

    def extend(k: int) -> Iterator[dict[str, str]]:
        if k == len(params):
            yield dict(binding)
            return
        for value in domains[k]:
            binding[params[k]] = value
            if all((_atom_key(a, binding) in init_atoms) == pos for a, pos in static_at[k]):
                yield from extend(k + 1)
        binding.pop(params[k], None)

    yield from extend(0)


def _ground(domain: Domain, problem: Problem) -> _GroundTask:
    """Ground every action over the typed objects; static literals are checked here.

    Operators come out in a fixed order (actions as in the domain, parameters varying over
    objects in declaration order, the last fastest), which both planners expand in.
    """
    actions = domain.actions
    fluent_preds = {atom[0] for a in actions for atom, _ in a.effect}
    init_atoms = {_atom_key(x, {}) for x in problem.init}

    raw_ops = []
    for action in actions:
        params = [v for v, _ in action.parameters]
        position = {v: i for i, v in enumerate(params)}
        literals = action.precondition
        for atom, _ in (*literals, *action.effect):
            unknown = [t for t in atom[1] if t.startswith("?") and t not in position]
            if unknown:
                raise TaskPlanningError(f"action {action.name}: undeclared {unknown}")
        fluent_lits = [(a, pos) for a, pos in literals if a[0] in fluent_preds]
        # a static literal is checked as soon as its last variable is bound
        static_at: list[list[PddlLiteral]] = [[] for _ in params]
        static_now = []
        for atom, positive in literals:
            if atom[0] in fluent_preds:
                continue
            idx = [position[t] for t in atom[1] if t in position]
            (static_at[max(idx)] if idx else static_now).append((atom, positive))
        if any((_atom_key(a, {}) in init_atoms) != pos for a, pos in static_now):
            continue
        domains = [
            [name for name, sort in problem.objects if domain.is_subtype(sort, vsort)]
            for _, vsort in action.parameters
        ]
        for binding in _bindings(params, domains, static_at, init_atoms):
            args = tuple(binding[v] for v in params)
            raw_ops.append(
                (
                    f"({' '.join([action.name, *args])})",
                    action.name,
                    args,
                    [(_atom_key(a, binding), pos) for a, pos in fluent_lits],
                    [(_atom_key(a, binding), add) for a, add in action.effect],
                )
            )

    for atom, positive in problem.goal:
        static = atom[0] not in fluent_preds
        if static and (_atom_key(atom, {}) in init_atoms) != positive:
            raise TaskPlanningError(
                f"the goal needs the static fact {_atom_key(atom, {})} to be {positive}"
            )
    goal = [(_atom_key(a, {}), pos) for a, pos in problem.goal if a[0] in fluent_preds]

    names = {key for _, _, _, pre, eff in raw_ops for key, _ in (*pre, *eff)}
    names |= {key for key, _ in goal}
    names |= {_atom_key(x, {}) for x in problem.init if x[0] in fluent_preds}
    fluents = tuple(sorted(names))
    index = {f: i for i, f in enumerate(fluents)}

    ops = []
    for name, schema, args, pre, eff in raw_ops:
        pre_pos = tuple(sorted({index[k] for k, pos in pre if pos}))
        pre_neg = tuple(sorted({index[k] for k, pos in pre if not pos}))
        if set(pre_pos) & set(pre_neg):
            continue  # e.g. nav(p, p): at(p) and not at(p)
        add = tuple(sorted({index[k] for k, is_add in eff if is_add}))
        # PDDL applies deletes before adds, so an atom both deleted and added stays true
        delete = tuple(sorted({index[k] for k, is_add in eff if not is_add} - set(add)))
        ops.append(_Op(name, schema, args, pre_pos, pre_neg, add, delete))
    return _GroundTask(
        fluents,
        tuple(ops),
        frozenset(index[k] for k in init_atoms if k in index),
        tuple(sorted({index[k] for k, pos in goal if pos})),
        tuple(sorted({index[k] for k, pos in goal if not pos})),
    )


def _bits(indices: Iterable[int]) -> int:
    mask = 0
    for i in indices:
        mask |= 1 << i
    return mask


def _goal_test(task: _GroundTask) -> Callable[[int], bool]:
    pos, neg = _bits(task.goal_pos), _bits(task.goal_neg)
    return lambda state: state & pos == pos and not state & neg


def _check_plan(task: _GroundTask, plan: Sequence[int], planner: str) -> None:
    """Replay a plan on the ground task; a planner's answer is trusted only after this."""
    state = _bits(task.init)
    for i in plan:
        op = task.ops[i]
        if state & _bits(op.pre_pos) != _bits(op.pre_pos) or state & _bits(op.pre_neg):
            raise TaskPlanningError(f"{planner} returned an inapplicable action {op.name}")
        state = (state & ~_bits(op.delete)) | _bits(op.add)
    if not _goal_test(task)(state):
        raise TaskPlanningError(f"{planner} returned a plan that does not reach the goal")


# --------------------------------------------------------------------------- planners


def _search_bfs(task: _GroundTask) -> list[int] | None:
    """Breadth-first search over bitmask states: a shortest plan, or None if none exists."""
    ops = [(_bits(o.pre_pos), _bits(o.pre_neg), _bits(o.add), ~_bits(o.delete)) for o in task.ops]
    is_goal = _goal_test(task)
    start = _bits(task.init)
    if is_goal(start):
        return []
    parent: dict[int, tuple[int, int] | None] = {start: None}
    frontier = deque([start])
    while frontier:
        state = frontier.popleft()
        for i, (pos, neg, add, keep) in enumerate(ops):
            if state & pos != pos or state & neg:
                continue
            succ = (state & keep) | add
            if succ in parent:
                continue
            parent[succ] = (state, i)
            if is_goal(succ):
                plan = []
                node: int = succ
                while parent[node] is not None:
                    node, op_index = parent[node]
                    plan.append(op_index)
                return plan[::-1]
            if len(parent) > _MAX_BFS_STATES:
                raise TaskPlanningError(
                    f"breadth-first search gave up after {_MAX_BFS_STATES} states"
                )
            frontier.append(succ)
    return None


@contextmanager
def _stdout_to(path: Path) -> Iterator[None]:
    """Point file descriptor 1 (C and C++ output included) at ``path`` meanwhile."""
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    libc.fflush(None)
    saved = os.dup(1)
    try:
        with open(path, "wb") as sink:
            os.dup2(sink.fileno(), 1)
            try:
                yield
            finally:
                libc.fflush(None)  # C++ output still buffered must land in the sink
                os.dup2(saved, 1)
    finally:
        os.close(saved)


def _search_lapkt(task: _GroundTask) -> list[int] | None:
    """LAPKT's breadth-first engine on the ground task: a shortest plan, or None."""
    if _goal_test(task)(_bits(task.init)):
        return []  # an empty plan file would read as "no plan"
    if not task.ops:
        return None
    from lapkt.core.lib import planner as lapkt_planner

    negated = sorted({f for o in task.ops for f in o.pre_neg} | set(task.goal_neg))
    by_name = {o.name: i for i, o in enumerate(task.ops)}
    with tempfile.TemporaryDirectory(prefix="namo-lapkt-") as tmp:
        work = Path(tmp)
        with _stdout_to(work / "lapkt.out"):
            engine = lapkt_planner.BRFS_Planner()
            for fluent in task.fluents:
                engine.add_atom(fluent)
            # negated fluents must exist before any action refers to them
            engine.notify_negated_conditions(negated)
            engine.create_negated_fluents()
            for i, op in enumerate(task.ops):
                engine.add_action(op.name, False)
                engine.add_precondition(
                    i, [(f, False) for f in op.pre_pos] + [(f, True) for f in op.pre_neg]
                )
                engine.add_effect(i, [(f, False) for f in op.add] + [(f, True) for f in op.delete])
            engine.finalize_actions()
            engine.set_init([(f, False) for f in sorted(task.init)])
            engine.set_goal(
                [(f, False) for f in task.goal_pos] + [(f, True) for f in task.goal_neg]
            )
            engine.plan_filename = str(work / "plan.ipc")
            engine.log_filename = str(work / "lapkt.log")
            # no match tree: applicable actions are then tried in index order, so ties
            # between equally short plans break as in the grounding (boxes in given order)
            engine.setup(False)
            engine.solve()
        plan_file = work / "plan.ipc"
        lines = plan_file.read_text().split("\n") if plan_file.exists() else []
    names = [line.strip() for line in lines if line.strip() and not line.startswith(";")]
    if not names:
        return None
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise TaskPlanningError(f"LAPKT returned unknown actions {unknown}")
    return [by_name[n] for n in names]


@functools.lru_cache(maxsize=8)
def _read_domain(text: str) -> Domain:
    """A domain text read once per process (it is a constant of the planner)."""
    return read_domain(text)


def _solve(
    problem_text: str, planner: PlannerName, domain: Path | None
) -> tuple[_GroundTask, list[int] | None]:
    if planner not in get_args(PlannerName):
        raise ValueError(f"unknown planner {planner!r}; choose one of {get_args(PlannerName)}")
    try:
        task = _ground(
            _read_domain((domain or domain_path()).read_text()), read_problem(problem_text)
        )
    except PddlError as exc:
        raise TaskPlanningError(str(exc)) from exc
    plan = _search_lapkt(task) if planner == "lapkt-brfs" else _search_bfs(task)
    if plan is not None:
        _check_plan(task, plan, planner)
    return task, plan


def solve_pddl(
    problem_text: str, planner: PlannerName = DEFAULT_PLANNER, domain: Path | None = None
) -> tuple[str, ...]:
    """Solve a PDDL problem text against a domain file (default: :func:`domain_path`).

    Returns:
        The plan as ground actions, e.g. ``("(nav start b0-grasp)", ...)``.

    Raises:
        TaskPlanningError: No plan exists (or the PDDL uses more than STRIPS with negation).
    """
    task, plan = _solve(problem_text, planner, domain)
    if plan is None:
        raise TaskPlanningError("no plan exists for this problem")
    return tuple(task.ops[i].name for i in plan)


# --------------------------------------------------------------------------- entry points


def _decode(task: _GroundTask, plan: Sequence[int], naming: _Naming) -> tuple[PlanStep, ...]:
    steps = []
    carried: str | None = None
    for i in plan:
        op = task.ops[i]
        if op.schema == "nav":
            src, dst = (naming.poses[a] for a in op.args)
            steps.append(PlanStep("nav", carried, src, dst))
            continue
        # load and unload take (?b box, ?l where the box is / goes, ?p where the robot stands)
        box = naming.boxes[op.args[0]]
        box_pose, robot_pose = naming.poses[op.args[1]], naming.poses[op.args[2]]
        carried = box if op.schema == "load" else None
        steps.append(PlanStep(op.schema, box, None, robot_pose, box_pose))
    return tuple(steps)


def _why_not(situation: Situation) -> str:
    hints = []
    if situation.no_grasp:
        hints.append(f"no grasp pose for {sorted(situation.no_grasp)}")
    if situation.no_stock:
        hints.append(f"no stock region for {sorted(situation.no_stock)}")
    return f" ({'; '.join(hints)})" if hints else ""


def plan_task(situation: Situation, planner: PlannerName = DEFAULT_PLANNER) -> TaskPlan:
    """Plan the removal of ``situation.remove`` (paper eq. 4).

    Args:
        situation: Boxes, which to remove, and which poses exist.
        planner: ``"lapkt-brfs"`` (LAPKT, default) or ``"bfs"`` (the search here).

    Returns:
        The shortest plan; for one box ``nav(start, grasp) load nav(grasp, drop) unload``
        (and ``nav(drop, resume)`` with ``resume``), boxes in the order given when ties.

    Raises:
        TaskPlanningError: No plan exists, e.g. a box without grasp pose or stock region.
    """
    t0 = time.perf_counter()
    naming = _naming(situation)
    task, plan = _solve(_problem_text(situation, naming), planner, None)
    if plan is None:
        raise TaskPlanningError(
            f"no task plan removes {list(situation.remove)}{_why_not(situation)} [{planner}]"
        )
    steps = _decode(task, plan, naming)
    pddl = tuple(task.ops[i].name for i in plan)
    return TaskPlan(steps, pddl, time.perf_counter() - t0, planner)


def plan_removal(
    boxes: Sequence[str],
    *,
    keep: Sequence[str] = (),
    resume: bool = False,
    no_grasp: Iterable[str] = (),
    no_stock: Iterable[str] = (),
    planner: PlannerName = DEFAULT_PLANNER,
) -> TaskPlan:
    """Plan the removal of ``boxes``; the arguments are those of :class:`Situation`."""
    situation = Situation(
        tuple(boxes), tuple(keep), resume, frozenset(no_grasp), frozenset(no_stock)
    )
    return plan_task(situation, planner)

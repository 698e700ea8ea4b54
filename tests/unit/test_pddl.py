"""The PDDL reader grounds exactly what tarski's parse grounded.

:mod:`namo_cli.planning.pddl` replaced tarski's ANTLR parser in the task planner (20 of a
plan's 24 ms). The reference below is the grounding the planner ran on tarski's parse
until then, kept verbatim: every situation shape the planner meets (boxes to remove and
to keep, resume, missing grasp or stock poses, any box names) must give the same ground
task, fluent for fluent and operator for operator, hence the same plans.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterator, Sequence

import pytest
from tarski.io import FstripsReader
from tarski.syntax import Atom, Variable

from namo_cli.planning.pddl import PddlError, read_domain, read_problem
from namo_cli.planning.task import (
    Situation,
    _ground,
    _GroundTask,
    _Op,
    domain_path,
    problem_pddl,
)

# ---------------------------------------------------------------- the tarski reference


def _literals(formula: object, what: str) -> list[tuple[Atom, bool]]:
    from tarski.syntax import Atom, CompoundFormula, Connective, Tautology

    """A conjunction of literals as (atom, positive) pairs; anything else is refused."""
    if isinstance(formula, Tautology):
        return []
    if isinstance(formula, Atom):
        return [(formula, True)]
    if isinstance(formula, CompoundFormula):
        if formula.connective == Connective.And:
            return [lit for sub in formula.subformulas for lit in _literals(sub, what)]
        if formula.connective == Connective.Not and isinstance(formula.subformulas[0], Atom):
            return [(formula.subformulas[0], False)]
    raise ValueError(f"{what}: only conjunctions of literals are supported, got {formula}")


def _atom_key(atom: Atom, binding: dict[str, str]) -> str:
    from tarski.syntax import Variable

    args = [binding[t.symbol] if isinstance(t, Variable) else str(t.symbol) for t in atom.subterms]
    return f"({' '.join([atom.predicate.name, *args])})"


def _bindings(
    params: Sequence[Variable],
    domains: Sequence[Sequence[str]],
    static_at: Sequence[Sequence[tuple[Atom, bool]]],
    init_atoms: set[str],
) -> Iterator[dict[str, str]]:
    """Parameter bindings, the last parameter varying fastest; static literals prune early."""
    binding: dict[str, str] = {}

    def extend(k: int) -> Iterator[dict[str, str]]:
        if k == len(params):
            yield dict(binding)
            return
        for value in domains[k]:
            binding[params[k].symbol] = value
            if all((_atom_key(a, binding) in init_atoms) == pos for a, pos in static_at[k]):
                yield from extend(k + 1)
        binding.pop(params[k].symbol, None)

    yield from extend(0)


def _ground_tarski(problem) -> _GroundTask:
    from tarski.fstrips import AddEffect, DelEffect
    from tarski.syntax import Atom, Tautology, Variable

    """Ground every action over the typed objects; static literals are checked here.

    Operators come out in a fixed order (actions as in the domain, parameters varying over
    objects in declaration order, the last fastest), which both planners expand in.
    """
    lang = problem.language
    actions = list(problem.actions.values())
    fluent_preds = {eff.atom.predicate.name for a in actions for eff in a.effects}
    for a in actions:
        for eff in a.effects:
            if not isinstance(eff, AddEffect | DelEffect) or not isinstance(
                eff.condition, Tautology
            ):
                raise ValueError(f"action {a.name}: only plain add/delete effects")
    init = [x for x in problem.init.as_atoms() if isinstance(x, Atom)]
    init_atoms = {_atom_key(x, {}) for x in init}
    constants = list(lang.constants())

    raw_ops = []
    for action in actions:
        params = list(action.parameters)
        literals = _literals(action.precondition, f"action {action.name}")
        fluent_lits = [(a, pos) for a, pos in literals if a.predicate.name in fluent_preds]
        effects = [(eff.atom, isinstance(eff, AddEffect)) for eff in action.effects]
        position = {v.symbol: i for i, v in enumerate(params)}
        # a static literal is checked as soon as its last variable is bound
        static_at: list[list[tuple[Atom, bool]]] = [[] for _ in params]
        static_now = []
        for atom, positive in literals:
            if atom.predicate.name in fluent_preds:
                continue
            idx = [position[t.symbol] for t in atom.subterms if isinstance(t, Variable)]
            (static_at[max(idx)] if idx else static_now).append((atom, positive))
        if any((_atom_key(a, {}) in init_atoms) != pos for a, pos in static_now):
            continue
        domains = [[c.symbol for c in constants if lang.is_subtype(c.sort, v.sort)] for v in params]
        for binding in _bindings(params, domains, static_at, init_atoms):
            args = tuple(binding[v.symbol] for v in params)
            raw_ops.append(
                (
                    f"({' '.join([action.name, *args])})",
                    action.name,
                    args,
                    [(_atom_key(a, binding), pos) for a, pos in fluent_lits],
                    [(_atom_key(a, binding), add) for a, add in effects],
                )
            )

    goal_lits = _literals(problem.goal, "goal")
    for atom, positive in goal_lits:
        static = atom.predicate.name not in fluent_preds
        if static and (_atom_key(atom, {}) in init_atoms) != positive:
            raise ValueError(f"the goal needs the static fact {atom} to be {positive}")
    goal = [(_atom_key(a, {}), pos) for a, pos in goal_lits if a.predicate.name in fluent_preds]

    names = {key for _, _, _, pre, eff in raw_ops for key, _ in (*pre, *eff)}
    names |= {key for key, _ in goal}
    names |= {_atom_key(x, {}) for x in init if x.predicate.name in fluent_preds}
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


def _tarski_task(situation: Situation) -> _GroundTask:
    reader = FstripsReader(raise_on_error=True, theories=None)
    reader.parse_domain_string(re.sub(r";[^\n]*", "", domain_path().read_text()))
    return _ground_tarski(reader.parse_instance_string(problem_pddl(situation)))


def _our_task(situation: Situation) -> _GroundTask:
    return _ground(read_domain(domain_path().read_text()), read_problem(problem_pddl(situation)))


def _situations() -> Iterator[Situation]:
    names = ["box_0", "Box 1", "b", "box_0-6", "7"]
    for n_remove, n_keep in itertools.product(range(1, 4), range(3)):
        remove = tuple(names[:n_remove])
        keep = tuple(names[n_remove : n_remove + n_keep])
        for resume in (False, True):
            yield Situation(remove, keep, resume)
        yield Situation(remove, keep, True, frozenset(remove[:1]), frozenset())
        yield Situation(remove, keep, True, frozenset(), frozenset(remove[-1:]))
        yield Situation(remove, keep, False, frozenset(remove[:1]), frozenset(remove[-1:]))


@pytest.mark.parametrize("situation", list(_situations()), ids=str)
def test_the_ground_task_is_tarskis(situation: Situation) -> None:
    ours, theirs = _our_task(situation), _tarski_task(situation)
    assert ours.fluents == theirs.fluents
    assert ours.ops == theirs.ops
    assert ours.init == theirs.init
    assert (ours.goal_pos, ours.goal_neg) == (theirs.goal_pos, theirs.goal_neg)
    assert len(ours.ops) > 0


def test_types_with_parents_and_untyped_objects() -> None:
    domain = read_domain(
        "(define (domain d) (:requirements :strips :typing)"
        " (:types crate - box box place)"
        " (:action a :parameters (?b - box ?p) :precondition (and (at ?p))"
        " :effect (not (at ?p))))"
    )
    assert domain.is_subtype("crate", "box") and domain.is_subtype("crate", "object")
    assert not domain.is_subtype("box", "crate")
    problem = read_problem(
        "(define (problem p) (:domain d) (:objects c1 - crate x y)"
        " (:init (at x)) (:goal (not (at x))))"
    )
    task = _ground(domain, problem)
    # ?p is untyped (object): every object, the crate included
    assert [op.name for op in task.ops] == ["(a c1 c1)", "(a c1 x)", "(a c1 y)"]


@pytest.mark.parametrize(
    "text",
    [
        "(define (domain d) (:requirements :strips :conditional-effects))",
        "(define (domain d) (:action a :parameters () :precondition (or (p) (q)) :effect (p)))",
        "(define (domain d) (:action a :parameters () :precondition (p) :effect (when (p) (q))))",
        "(define (domain d)",
        "(define (domain d)))",
        "(domain d)",
    ],
)
def test_outside_the_subset_is_refused(text: str) -> None:
    with pytest.raises(PddlError):
        read_domain(text)


def test_an_undeclared_variable_is_refused() -> None:
    from namo_cli.planning.task import TaskPlanningError

    domain = read_domain(
        "(define (domain d) (:action a :parameters (?x) :precondition (at ?y) :effect (at ?x)))"
    )
    problem = read_problem("(define (problem p) (:domain d) (:objects o) (:init) (:goal (at o)))")
    with pytest.raises(TaskPlanningError):
        _ground(domain, problem)

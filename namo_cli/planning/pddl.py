"""A reader for the PDDL the task planner uses: STRIPS with typing and negative
preconditions, read into plain tuples (:mod:`namo_cli.planning.task` grounds them).

tarski's ANTLR parser took ~20 ms of a ~24 ms task plan to read the 40-line domain and
the problem (the domain cannot be parsed once and reused: a tarski language can be
neither copied nor pickled). PDDL is s-expressions; this reader covers the subset the
shipped domain declares (``:strips :typing :negative-preconditions``) and refuses the
rest in one line. ``tests/unit/test_pddl.py`` holds its ground tasks equal to those of
tarski's parse, operator for operator, over every situation shape the planner meets.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

#: An atom: predicate name and arguments (``?x`` variables or object names).
Atom = tuple[str, tuple[str, ...]]
#: A literal: an atom and whether it is positive.
Literal = tuple[Atom, bool]


class PddlError(ValueError):
    """PDDL outside the supported subset, or malformed."""


@dataclass(frozen=True)
class Action:
    """An action schema: typed parameters, precondition and effect literals."""

    name: str
    parameters: tuple[tuple[str, str], ...]  # (variable, type)
    precondition: tuple[Literal, ...]
    effect: tuple[Literal, ...]


@dataclass(frozen=True)
class Domain:
    """A domain: types with their parents, and the action schemas in declared order."""

    name: str
    parents: dict[str, str]
    actions: tuple[Action, ...]

    def is_subtype(self, sort: str, of: str) -> bool:
        """Whether ``sort`` is ``of`` or below it in the type hierarchy."""
        seen = set()
        while sort not in seen:
            if sort == of:
                return True
            seen.add(sort)
            sort = self.parents.get(sort, "object")
        return of == "object"


@dataclass(frozen=True)
class Problem:
    """A problem: typed objects in declared order, the initial atoms, the goal."""

    objects: tuple[tuple[str, str], ...]  # (name, type)
    init: tuple[Atom, ...]
    goal: tuple[Literal, ...]


def _tokens(text: str) -> list[str]:
    text = re.sub(r";[^\n]*", "", text).lower()
    return re.findall(r"[()]|[^\s()]+", text)


def _sexpr(text: str) -> list:
    """The text's one top-level s-expression, as nested lists of strings."""
    stack: list[list] = [[]]
    for tok in _tokens(text):
        if tok == "(":
            stack.append([])
        elif tok == ")":
            if len(stack) == 1:
                raise PddlError("unbalanced ')'")
            done = stack.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(tok)
    if len(stack) != 1 or len(stack[0]) != 1 or not isinstance(stack[0][0], list):
        raise PddlError("expected one parenthesised (define ...)")
    return stack[0][0]


def _typed_list(items: Sequence) -> list[tuple[str, str]]:
    """``a b - t c`` as ``[(a, t), (b, t), (c, object)]``."""
    out: list[tuple[str, str]] = []
    pending: list[str] = []
    i = 0
    while i < len(items):
        item = items[i]
        if not isinstance(item, str):
            raise PddlError(f"expected a name in a typed list, got {item}")
        if item == "-":
            if i + 1 >= len(items) or not isinstance(items[i + 1], str):
                raise PddlError("a '-' must be followed by a type name")
            out += [(name, items[i + 1]) for name in pending]
            pending = []
            i += 2
            continue
        pending.append(item)
        i += 1
    return out + [(name, "object") for name in pending]


def _atom(expr: Sequence) -> Atom:
    if not expr or not all(isinstance(x, str) for x in expr):
        raise PddlError(f"expected an atom, got {expr}")
    return expr[0], tuple(expr[1:])


def _literals(expr: Sequence, what: str) -> tuple[Literal, ...]:
    """A conjunction of literals (or one literal, or ``()``)."""
    if not expr:
        return ()
    head = expr[0]
    if head == "and":
        return tuple(lit for sub in expr[1:] for lit in _literals(sub, what))
    if head == "not":
        if len(expr) != 2 or not isinstance(expr[1], list) or expr[1][:1] in (["and"], ["not"]):
            raise PddlError(f"{what}: only conjunctions of literals are supported, got {expr}")
        return ((_atom(expr[1]), False),)
    if head in ("or", "imply", "forall", "exists", "when", "increase", "="):
        raise PddlError(f"{what}: only conjunctions of literals are supported, got {expr}")
    return ((_atom(expr), True),)


def _sections(body: Sequence) -> dict[str, list]:
    return {s[0]: s[1:] for s in body if isinstance(s, list) and s and s[0].startswith(":")}


def read_domain(text: str) -> Domain:
    """Read a domain (``(define (domain name) ...)``)."""
    expr = _sexpr(text)
    if expr[:1] != ["define"] or len(expr) < 2 or expr[1][:1] != ["domain"]:
        raise PddlError("expected (define (domain ...) ...)")
    sections = _sections(expr[2:])
    allowed = {":strips", ":typing", ":negative-preconditions"}
    extra = set(sections.get(":requirements", [])) - allowed
    if extra:
        raise PddlError(f"unsupported requirements {sorted(extra)}")
    parents = dict(_typed_list(sections.get(":types", [])))
    actions = []
    for s in expr[2:]:
        if not (isinstance(s, list) and s[:1] == [":action"]):
            continue
        name, fields = s[1], {s[i]: s[i + 1] for i in range(2, len(s) - 1, 2)}
        actions.append(
            Action(
                name,
                tuple(_typed_list(fields.get(":parameters", []))),
                _literals(fields.get(":precondition", []), f"action {name}"),
                _literals(fields.get(":effect", []), f"action {name}"),
            )
        )
    return Domain(expr[1][1], parents, tuple(actions))


def read_problem(text: str) -> Problem:
    """Read a problem (``(define (problem name) (:domain ...) ...)``)."""
    expr = _sexpr(text)
    if expr[:1] != ["define"] or len(expr) < 2 or expr[1][:1] != ["problem"]:
        raise PddlError("expected (define (problem ...) ...)")
    sections = _sections(expr[2:])
    goal = sections.get(":goal", [[]])
    return Problem(
        tuple(_typed_list(sections.get(":objects", []))),
        tuple(_atom(a) for a in sections.get(":init", [])),
        _literals(goal[0] if goal else [], "goal"),
    )

"""The symbolic task planner (paper III-D): PDDL domain, generated problem, real planners."""

from __future__ import annotations

import pytest
from tarski.io import FstripsReader
from tarski.syntax import CompoundFormula, Connective

from namo_cli.planning.task import (
    PlanStep,
    PoseRef,
    Situation,
    TaskPlanningError,
    domain_path,
    plan_removal,
    plan_task,
    problem_pddl,
    solve_pddl,
)

PLANNERS = ("lapkt-brfs", "bfs")


def _removal_steps(box: str, come_from: PoseRef) -> list[PlanStep]:
    """The expected four steps that put one box away."""
    grasp, drop = PoseRef("grasp", box), PoseRef("drop", box)
    return [
        PlanStep("nav", None, come_from, grasp),
        PlanStep("load", box, None, grasp, PoseRef("place", box)),
        PlanStep("nav", box, grasp, drop),
        PlanStep("unload", box, None, drop, PoseRef("stock", box)),
    ]


def test_domain_parses_with_tarski_and_has_the_papers_three_actions() -> None:
    reader = FstripsReader(raise_on_error=True)
    reader.parse_domain(str(domain_path()))
    problem = reader.parse_instance_string(problem_pddl(Situation(("box1",))))
    assert set(problem.actions) == {"nav", "load", "unload"}
    nav = problem.actions["nav"]
    assert [p.sort.name for p in nav.parameters] == ["pose", "pose"]
    # Nav(P1, P2): pre atPos(P1), not atPos(P2), as printed in the paper
    negated = [
        f
        for f in nav.precondition.subformulas
        if isinstance(f, CompoundFormula) and f.connective == Connective.Not
    ]
    assert [str(f.subformulas[0].predicate.name) for f in negated] == ["at"]
    assert {c.symbol for c in problem.language.constants()} >= {"start", "b0-box1-grasp"}


@pytest.mark.parametrize("planner", PLANNERS)
def test_one_box_is_nav_load_nav_unload_with_the_right_poses(planner: str) -> None:
    plan = plan_removal(["box1"], planner=planner)
    assert plan.names == ("nav", "load", "nav", "unload")
    assert list(plan.steps) == _removal_steps("box1", PoseRef("start"))
    assert plan.planner == planner
    assert 0.0 < plan.planning_s < 1.0
    assert plan.pddl[0] == "(nav start b0-box1-grasp)"


@pytest.mark.parametrize("planner", PLANNERS)
def test_resume_adds_the_nav_back_to_the_path_with_an_empty_hand(planner: str) -> None:
    plan = plan_removal(["box1"], resume=True, planner=planner)
    assert plan.names == ("nav", "load", "nav", "unload", "nav")
    assert plan.steps[-1] == PlanStep("nav", None, PoseRef("drop", "box1"), PoseRef("resume"))


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize("order", [("first", "second"), ("second", "first")])
def test_two_boxes_are_removed_one_after_the_other_in_the_given_order(
    planner: str, order: tuple[str, str]
) -> None:
    a, b = order
    plan = plan_removal(order, planner=planner)
    expected = _removal_steps(a, PoseRef("start")) + _removal_steps(b, PoseRef("drop", a))
    assert list(plan.steps) == expected


@pytest.mark.parametrize("planner", PLANNERS)
def test_a_kept_box_is_never_touched(planner: str) -> None:
    plan = plan_removal(["box1"], keep=["box2"], planner=planner)
    assert plan.names == ("nav", "load", "nav", "unload")
    assert all(s.box != "box2" for s in plan.steps)
    assert all("box2" not in (str(s.from_pose), str(s.to_pose)) for s in plan.steps)


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize(
    ("kwargs", "hint"),
    [
        ({"no_grasp": ["box2"]}, "no grasp pose for ['box2']"),
        ({"no_stock": ["box2"]}, "no stock region for ['box2']"),
    ],
)
def test_an_unsolvable_removal_raises_and_says_why(planner: str, kwargs: dict, hint: str) -> None:
    with pytest.raises(TaskPlanningError, match="no task plan") as info:
        plan_removal(["box1", "box2"], planner=planner, **kwargs)
    assert hint in str(info.value)


@pytest.mark.parametrize("planner", PLANNERS)
def test_a_handwritten_unsolvable_problem_raises_from_solve_pddl(planner: str) -> None:
    # the box can be loaded but has nowhere to go: the hand never empties again
    problem = """(define (problem stuck) (:domain namo-interaction)
      (:objects start g p s - pose b - box)
      (:init (at start) (hand-empty) (box-at b p) (grasp-pose b p g))
      (:goal (and (box-at b s))))"""
    with pytest.raises(TaskPlanningError, match="no plan exists"):
        solve_pddl(problem, planner=planner)


def test_solve_pddl_refuses_disjunctive_goals() -> None:
    problem = """(define (problem disj) (:domain namo-interaction)
      (:objects start g - pose)
      (:init (at start) (hand-empty))
      (:goal (or (at g) (at start))))"""
    with pytest.raises(TaskPlanningError, match="conjunctions of literals"):
        solve_pddl(problem)


def test_both_planners_give_the_same_plan_every_time() -> None:
    situation = Situation(("a", "b", "c"), keep=("d",), resume=True)
    plans = {tuple(plan_task(situation, p).pddl) for p in PLANNERS for _ in range(3)}
    assert len(plans) == 1
    (plan,) = plans
    assert len(plan) == 3 * 4 + 1


def test_nothing_to_remove_is_an_empty_plan() -> None:
    assert plan_removal([]).steps == ()
    assert plan_removal([], resume=True).names == ("nav",)


def test_box_names_are_mapped_to_valid_unique_pddl_names_and_back() -> None:
    plan = plan_removal(["box 1", "Box-1", "ß"])
    assert {s.box for s in plan.steps if s.box} == {"box 1", "Box-1", "ß"}
    text = problem_pddl(Situation(("box 1", "Box-1", "ß")))
    assert "b0-box-1 b1-box-1 b2 - box" in text


def test_lapkt_prints_nothing_and_writes_nothing_in_the_working_directory(
    capfd: pytest.CaptureFixture[str], tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    plan_removal(["box1"], planner="lapkt-brfs")
    out, _ = capfd.readouterr()
    assert out == ""
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "kwargs",
    [
        {"remove": ("a", "a")},
        {"remove": ("a",), "keep": ("a",)},
        {"remove": ("a",), "no_grasp": frozenset({"b"})},
        {"remove": ("",)},
    ],
)
def test_malformed_situations_are_refused(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        Situation(**kwargs)


def test_unknown_planner_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown planner"):
        plan_removal(["a"], planner="pyperplan")  # type: ignore[arg-type]

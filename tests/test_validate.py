"""The tarski-based plan validator (repac_core.validate): semantics, the failure named, its limits refused."""

from __future__ import annotations

from pathlib import Path

import pytest
from support import ROOT

from repac_core.pddl import PDDLError, read_domain, read_task
from repac_core.validate import PlanFileError, parse_plan, validate, validate_files

STRIPS = ROOT / "tests" / "data" / "strips"

#: Types with subtypes, a forall over a parent type, `when`, `=`, `or`, and an atom both deleted and added.
SHOP = """
(define (domain shop)
  (:requirements :strips :typing :negative-preconditions :equality :disjunctive-preconditions
                 :universal-preconditions :existential-preconditions :conditional-effects)
  (:types part - object bolt nut - part station)
  (:constants bench - station)
  (:predicates (at ?p - part ?s - station) (sorted ?p - part) (busy ?s - station) (open ?s - station))
  (:action move
    :parameters (?p - part ?from ?to - station)
    :precondition (and (at ?p ?from) (not (= ?from ?to)) (or (open ?to) (= ?to bench)))
    :effect (and (at ?p ?to) (not (at ?p ?from)) (when (busy ?to) (not (open ?to)))))
  (:action sort-all
    :parameters (?s - station)
    :precondition (exists (?p - part) (at ?p ?s))
    :effect (forall (?p - part) (when (at ?p ?s) (sorted ?p))))
  (:action touch
    :parameters (?s - station)
    :precondition (busy ?s)
    :effect (and (not (busy ?s)) (busy ?s))))
"""

PROBLEM = """
(define (problem shop-1)
  (:domain shop)
  (:objects b1 - bolt n1 - nut dock line - station)
  (:init (at b1 dock) (at n1 dock) (open line) (busy line))
  (:goal (and (forall (?p - part) (sorted ?p)) (at b1 line) (not (open line)))))
"""


@pytest.fixture
def shop(tmp_path: Path):
    (tmp_path / "domain.pddl").write_text(SHOP)
    (tmp_path / "problem.pddl").write_text(PROBLEM)
    return read_task(tmp_path / "domain.pddl", tmp_path / "problem.pddl")


def _check(shop, text: str):
    domain, problem = shop
    return validate(domain, problem, parse_plan(text, domain, problem, "plan.txt"))


def test_a_plan_using_subtypes_forall_when_equality_and_or_is_valid(shop) -> None:
    verdict = _check(shop, "(sort-all dock)\n(move b1 dock line)\n(touch line)\n; cost = 3 (unit cost)\n")
    assert verdict.valid, verdict.message
    assert verdict.message == "plan valid: 3 step(s), the goal holds at the end"
    assert {("sorted", "b1"), ("sorted", "n1"), ("at", "b1", "line")} <= verdict.state  # forall + when fired
    assert ("open", "line") not in verdict.state  # the `when (busy ?to)` effect
    assert ("busy", "line") in verdict.state  # deleted and added by one step: true after it


def test_the_first_failing_precondition_is_named_with_its_step(shop) -> None:
    verdict = _check(shop, "(move b1 dock dock)\n")
    assert not verdict.valid and verdict.step.index == 1 and verdict.literal == "(not (= dock dock))"
    assert verdict.message == "step 1 (move b1 dock dock) (line 1): precondition (not (= dock dock)) does not hold"
    verdict = _check(shop, "(sort-all dock)\n(move n1 dock line)\n(move n1 line dock)\n")
    assert verdict.step.index == 3 and verdict.literal == "(or (open dock) (= dock bench))"
    verdict = _check(shop, "(sort-all line)\n")
    assert verdict.literal == "(exists (?p - part) (at ?p line))"


def test_a_goal_not_reached_names_the_ground_literal_inside_the_forall(shop) -> None:
    verdict = _check(shop, "(move b1 dock line)\n")
    assert not verdict.valid and verdict.step is None
    assert verdict.message == "the goal is not reached after 1 step(s): (sorted b1) does not hold"


def test_an_argument_of_the_wrong_type_makes_the_step_invalid(shop) -> None:
    verdict = _check(shop, "(sort-all b1)\n")
    assert verdict.message == "step 1 (sort-all b1) (line 1): b1 is a bolt, but ?s of sort-all must be a station"


def test_plan_files_as_planners_write_them(shop) -> None:
    domain, problem = shop
    steps = parse_plan("; a comment\n\n0: (SORT-ALL Dock)\n1.5: (move b1 dock line) [1]\n", domain, problem)
    assert [(s.index, s.line, str(s)) for s in steps] == [(1, 3, "(sort-all dock)"), (2, 4, "(move b1 dock line)")]


@pytest.mark.parametrize(("text", "problem"), [
    ("(sort-all dock)\n(fly dock)\n", "plan.txt:2: unknown action 'fly' (the domain 'shop' has: move, sort-all, touch)"),
    ("(move b1 dock)\n", "plan.txt:1: (move b1 dock): move takes 3 argument(s) (?p - part ?from - station "
                         "?to - station), got 2"),
    ("(sort-all attic)\n", "plan.txt:1: (sort-all attic): unknown object 'attic' (the problem has: b1, bench, "
                           "dock, line, n1)"),
    ("sort-all dock\n", "plan.txt:1: not a plan step: 'sort-all dock' (expected (action argument ...))"),
])
def test_a_plan_file_that_is_no_plan_of_the_domain_is_refused_naming_the_line(shop, text, problem) -> None:
    domain, task = shop
    with pytest.raises(PlanFileError) as error:
        parse_plan(text, domain, task, "plan.txt")
    assert str(error.value) == problem


def _domain_error(tmp_path: Path, text: str) -> PDDLError:
    path = tmp_path / "bad.pddl"
    path.write_text(text)
    with pytest.raises(PDDLError) as error:
        read_domain(path)
    return error.value


@pytest.mark.parametrize(("old", "new", "line", "token", "problem"), [
    ("(:predicates", "(:functions (fuel) - number)\n  (:predicates", 7, ":functions", "numeric fluents"),
    ("  (:action touch", "  (:derived (idle ?s - station) (not (busy ?s)))\n  (:action touch", 16, ":derived",
     "derived predicates"),
    ("?from ?to - station)", "?from ?to - (either station part))", 9, "either", "'either' types"),
])
def test_what_the_validator_cannot_evaluate_is_refused_naming_line_and_token(tmp_path, old, new, line, token,
                                                                             problem) -> None:
    error = _domain_error(tmp_path, SHOP.replace(old, new, 1))
    assert (error.line, error.token) == (line, token) and problem in str(error)
    assert str(error).startswith(f"{tmp_path / 'bad.pddl'}:{line}: ")


def test_malformed_pddl_names_file_line_and_token(tmp_path) -> None:
    error = _domain_error(tmp_path, SHOP.replace("(busy ?s))))", "(busy ?s)) %)"))
    assert (error.line, error.token) == (19, "%") and "malformed PDDL" in str(error)
    error = _domain_error(tmp_path, SHOP.replace("(sorted ?p))))", "(sortd ?p))))"))
    assert (error.line, error.token) == (15, "sortd") and "unknown predicate 'sortd'" in str(error)
    error = _domain_error(tmp_path, SHOP.rstrip()[:-1])
    assert error.line == 19 and "malformed PDDL" in str(error)


def test_a_problem_of_another_domain_or_with_an_unknown_object_is_refused(tmp_path) -> None:
    (tmp_path / "d.pddl").write_text(SHOP)
    (tmp_path / "p.pddl").write_text(PROBLEM.replace("(:domain shop)", "(:domain shops)"))
    with pytest.raises(PDDLError, match=r"p.pddl:3: the problem is for domain 'shops', not 'shop'"):
        read_task(tmp_path / "d.pddl", tmp_path / "p.pddl")
    (tmp_path / "p.pddl").write_text(PROBLEM.replace("(at b1 line)", "(at b2 line)"))
    with pytest.raises(PDDLError, match=r"p.pddl:6: unknown object 'b2'"):
        read_task(tmp_path / "d.pddl", tmp_path / "p.pddl")


def test_the_classic_domains_hand_written_plans(tmp_path) -> None:
    """Optimal plans written by hand for tests/data/strips, and one step too few."""
    plan = tmp_path / "bw.plan"
    plan.write_text("(unstack d c)\n(put-down d)\n(unstack c b)\n(stack c d)\n(unstack b a)\n(stack b c)\n"
                    "(pick-up a)\n(stack a b)\n(pick-up e)\n(stack e a)\n")
    blocks = STRIPS / "blocksworld"
    assert validate_files(plan, blocks / "domain.pddl", blocks / "problem.pddl").valid
    plan.write_text("(unstack d c)\n(put-down d)\n(unstack c b)\n(stack c d)\n(unstack b a)\n(stack b c)\n"
                    "(pick-up a)\n(pick-up e)\n")
    verdict = validate_files(plan, blocks / "domain.pddl", blocks / "problem.pddl")
    assert verdict.message == "step 8 (pick-up e) (line 8): precondition (handempty) does not hold"


def test_an_object_named_like_its_type_is_read(tmp_path) -> None:
    """Legal PDDL (the LEGO problems have `gripper - gripper`) that tarski alone refuses."""
    (tmp_path / "d.pddl").write_text(STRIPS.joinpath("gripper", "domain.pddl").read_text())
    problem = STRIPS.joinpath("gripper", "problem.pddl").read_text()
    (tmp_path / "p.pddl").write_text(problem.replace("left right - gripper", "gripper right - gripper")
                                     .replace("(free left)", "(free gripper)"))
    domain, task = read_task(tmp_path / "d.pddl", tmp_path / "p.pddl")
    assert task.objects["gripper"] == "gripper" and ("free", "gripper") in task.init
    steps = parse_plan("(pick ball1 rooma gripper)\n(pick ball2 rooma gripper)\n", domain, task)
    verdict = validate(domain, task, steps)
    assert verdict.message == "step 2 (pick ball2 rooma gripper) (line 2): precondition (free gripper) does not hold"

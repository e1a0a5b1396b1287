"""``repac plan``: classic STRIPS domains planned by the real Fast Downward and pyperplan, every plan
validated; invalid plans refused naming the step; bad input (exit 2) apart from planning failures (exit 3)."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import pytest
from support import ROOT

from repac_core import SkillsManager
from repac_core.cli import build_parser, main
from repac_core.validate import validate_files

STRIPS = ROOT / "tests" / "data" / "strips"
BACKENDS = ("fast_downward", "pyperplan")


@pytest.fixture(scope="module")
def manager() -> SkillsManager:
    manager = SkillsManager()
    manager.load()
    missing = set(BACKENDS) - set(manager.planners)
    if missing:
        pytest.skip(f"needs the repac-planners plugin (missing: {', '.join(sorted(missing))})")
    return manager


def repac(manager: SkillsManager, capsys, *argv: str) -> tuple[int, str, str]:
    args = build_parser(manager).parse_args(["plan", *map(str, argv)])
    code = args.handler(manager, args)
    out, err = capsys.readouterr()
    return code, out, err


def _files(name: str) -> tuple[Path, Path]:
    return STRIPS / name / "domain.pddl", STRIPS / name / "problem.pddl"


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ["gripper", "blocksworld"])
def test_a_classic_domain_is_planned_by_each_backend_and_the_plan_is_valid(manager, capsys, tmp_path, name,
                                                                           backend) -> None:
    domain, problem = _files(name)
    plan = tmp_path / "plan"
    code, out, err = repac(manager, capsys, domain, problem, "--backend", backend, "--output", plan, "--timeout", 60)
    assert code == 0, err
    lines = plan.read_text().splitlines()
    steps = [line for line in lines if not line.startswith(";")]
    assert steps and all(s.startswith("(") and s.endswith(")") for s in steps)
    assert lines[-1] == f"; cost = {len(steps)} (unit cost)"  # as Fast Downward writes its plan files
    assert out == f"wrote {plan}: {len(steps)} step(s) by {backend}\n"
    verdict = validate_files(plan, domain, problem)
    assert verdict.valid, verdict.message
    assert repac(manager, capsys, "--validate", plan, domain, problem)[:2] == (0, verdict.message + "\n")


def test_the_plan_is_printed_without_output_and_main_is_the_entry(capsys) -> None:
    domain, problem = _files("blocksworld")
    assert main(["plan", str(domain), str(problem)]) == 0
    out = capsys.readouterr().out
    assert "(stack e a)\n" in out and out.endswith(" (unit cost)\n")


def test_an_adl_domain_is_planned_by_fast_downward_and_refused_by_pyperplan_before_it_runs(manager, capsys,
                                                                                          tmp_path) -> None:
    domain, problem = _files("briefcase")
    plan = tmp_path / "plan"
    code, _, err = repac(manager, capsys, domain, problem, "--output", plan)
    assert code == 0, err
    assert validate_files(plan, domain, problem).valid
    code, out, err = repac(manager, capsys, domain, problem, "--backend", "pyperplan")
    assert code == 2 and out == ""
    assert f"{domain}: requires :conditional-effects, " in err and ":existential-preconditions" in err
    assert "which planner 'pyperplan' does not support (it supports :strips, :typing" in err


def test_a_construct_used_but_not_declared_is_named_when_the_backend_lacks_it(manager, capsys, tmp_path) -> None:
    domain, problem = _files("blocksworld")
    sneaky = tmp_path / "domain.pddl"
    sneaky.write_text(domain.read_text().replace(":precondition (holding ?x)\n",
                                                 ":precondition (and (holding ?x) (not (ontable ?x)))\n"))
    code, _, err = repac(manager, capsys, sneaky, problem, "--backend", "pyperplan")
    assert code == 2
    assert (f"{sneaky}: action put-down: precondition (not (ontable ?x)) needs :negative-preconditions, "
            "which planner 'pyperplan' does not support") in err


@pytest.mark.parametrize(("plan", "message"), [
    ("(unstack d c)\n(put-down d)\n(unstack c b)\n(stack c a)\n",
     "step 4 (stack c a) (line 4): precondition (clear a) does not hold"),
    ("(unstack d c)\n(put-down d)\n; cost = 2 (unit cost)\n",
     "the goal is not reached after 2 step(s): (on e a) does not hold"),
    ("(pick-up d)\n", "step 1 (pick-up d) (line 1): precondition (ontable d) does not hold"),
])
def test_an_invalid_plan_exits_3_naming_the_step_and_literal(manager, capsys, tmp_path, plan, message) -> None:
    domain, problem = _files("blocksworld")
    (tmp_path / "plan").write_text(plan)
    code, out, err = repac(manager, capsys, "--validate", tmp_path / "plan", domain, problem)
    assert (code, out, err) == (3, "", f"repac plan: invalid plan: {message}\n")


def test_invalid_plans_of_the_gripper_and_briefcase_domains(manager, capsys, tmp_path) -> None:
    plan = tmp_path / "plan"
    plan.write_text("(pick ball1 rooma left)\n(pick ball2 rooma left)\n")
    code, _, err = repac(manager, capsys, "--validate", plan, *_files("gripper"))
    assert code == 3 and "step 2 (pick ball2 rooma left) (line 2): precondition (free left) does not hold" in err
    plan.write_text("(move home office)\n")
    code, _, err = repac(manager, capsys, "--validate", plan, *_files("briefcase"))
    assert code == 3 and ("step 1 (move home office) (line 1): precondition (or (not (locked office)) "
                          "(exists (?o - portable) (in ?o))) does not hold") in err
    plan.write_text("(put-in paycheck home)\n(move home office)\n(move office home)\n")  # paycheck rides along
    code, _, err = repac(manager, capsys, "--validate", plan, *_files("briefcase"))
    assert code == 3 and "the goal is not reached after 3 step(s): (at paycheck office) does not hold" in err


@pytest.mark.parametrize(("plan", "message"), [
    ("(unstack d c)\n(fly d)\n", ":2: unknown action 'fly' (the domain 'blocksworld' has: pick-up, put-down, "
                                 "stack, unstack)"),
    ("(unstack d)\n", ":1: (unstack d): unstack takes 2 argument(s) (?x - block ?y - block), got 1"),
    ("(unstack d z)\n", ":1: (unstack d z): unknown object 'z' (the problem has: a, b, c, d, e)"),
])
def test_a_plan_file_naming_an_unknown_action_or_with_a_wrong_arity_is_bad_input(manager, capsys, tmp_path, plan,
                                                                                 message) -> None:
    (tmp_path / "plan").write_text(plan)
    code, _, err = repac(manager, capsys, "--validate", tmp_path / "plan", *_files("blocksworld"))
    assert (code, err) == (2, f"repac plan: error: {tmp_path / 'plan'}{message}\n")


def test_malformed_pddl_is_bad_input_naming_file_line_and_token(manager, capsys, tmp_path) -> None:
    domain, problem = _files("blocksworld")
    broken = tmp_path / "domain.pddl"
    broken.write_text(domain.read_text().replace("(handempty))\n    :effect (and (not (ontable",
                                                 "(handempty) %)\n    :effect (and (not (ontable"))
    code, _, err = repac(manager, capsys, broken, problem)
    assert code == 2 and err.startswith(f"repac plan: error: {broken}:15: malformed PDDL") and "'%'" in err
    wrong = tmp_path / "problem.pddl"
    wrong.write_text(problem.read_text().replace("(on e a)", "(on e)"))
    code, _, err = repac(manager, capsys, domain, wrong)
    assert (code, err) == (2, f"repac plan: error: {wrong}:9: on takes 2 argument(s) (at 'on')\n")
    code, _, err = repac(manager, capsys, domain, problem, "--backend", "lpg")
    assert code == 2 and "planner backend 'lpg' is not installed (installed: fast_downward, pyperplan" in err


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_unsolvable_problem_exits_3_with_its_own_message(manager, capsys, tmp_path, backend) -> None:
    domain, problem = _files("blocksworld")
    impossible = tmp_path / "problem.pddl"  # two blocks on one block
    impossible.write_text(problem.read_text().replace("(on c d)", "(on c d) (on d a)"))
    code, out, err = repac(manager, capsys, domain, impossible, "--backend", backend)
    assert (code, out) == (3, "") and err.startswith(f"repac plan: no plan: {backend}: the problem is unsolvable")


def test_a_timeout_exits_3_with_its_own_message(manager, capsys) -> None:
    code, _, err = repac(manager, capsys, *_files("gripper"), "--timeout", "0.001")
    assert code == 3 and err.startswith("repac plan: timeout: planner 'fast_downward' found no plan within 0.001 s")


def test_a_planner_process_that_crashes_exits_3_with_its_own_message(manager, capsys, monkeypatch) -> None:
    """pyperplan's real backend, whose process dies of a signal (SIGSEGV) as a crashing planner would."""
    from repac_planners import Pyperplan

    class Crashing(Pyperplan):
        def command(self, domain_file, problem_file):
            return [sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)"]

    monkeypatch.setitem(manager.planners, "crashing", dataclasses.replace(manager.planners["pyperplan"],
                                                                          name="crashing", value=Crashing))
    code, _, err = repac(manager, capsys, *_files("gripper"), "--backend", "crashing")
    assert code == 3 and err.startswith(
        "repac plan: the planner crashed: planner 'pyperplan' crashed (killed by signal 11)")


@pytest.mark.parametrize("command", ["plan", "domain"])
def test_an_output_that_is_an_input_a_folder_or_in_no_folder_is_refused_before_anything_is_written(
        capsys, tmp_path, command) -> None:
    source, problem = _files("blocksworld")
    domain = tmp_path / "domain.pddl"
    domain.write_text(source.read_text())
    front = ["plan", str(domain), str(problem)] if command == "plan" else ["domain", "generate"]
    bad = [(tmp_path / "missing" / "x.plan", "does not exist"), (tmp_path, "is a folder")]
    if command == "plan":  # its own input, spelt another way
        bad.append((tmp_path / "." / "domain.pddl", "one of the command's inputs"))
    for output, reason in bad:
        assert main([*front, "-o", str(output)]) == 2
        out, err = capsys.readouterr()
        assert err.count("\n") == 1 and str(output) in err and reason in err and "Traceback" not in err
        assert "wrote" not in out
    assert domain.read_text() == source.read_text()  # nothing stored is lost

"""Domains from skills (``repac domain generate``), their differences (``repac domain diff``) and the check
against the skills (``repac domain check``); the LEGO skills give the hand-written LEGO domain back."""

from __future__ import annotations

import argparse
import re
import shutil

import pytest
from support import ROOT

from repac_core import ObjectSpec, SkillDescription, SkillsManager
from repac_core.cli import build_parser
from repac_core.domain_diff import diff_domains
from repac_core.domain_tools import check_domain, generate_domain
from repac_core.errors import PlanningError
from repac_core.pddl import parse_domain, read_domain
from repac_core.validate import validate_files

LEGO = ROOT / "domains" / "lego"
HAND_WRITTEN = LEGO / "planning" / "domain.pddl"
CONFIG = LEGO / "stage3" / "repac.toml"  # its blackboard subtypes: the type hierarchy; its action table: the narrowing
HIERARCHY = ("--subtype", "storage_slot=location", "--subtype", "assembly_location=location",
             "--subtype", "area=location")


@pytest.fixture(scope="module")
def lego_manager() -> SkillsManager:
    manager = SkillsManager()
    manager.load()
    if not {"pick_brick", "place_brick", "assemble_brick"} <= set(manager.skills):
        pytest.skip("needs the repac-skills-lego plugin")
    return manager


def repac(manager: SkillsManager, capsys, *argv) -> tuple[int, str]:
    args = build_parser(manager).parse_args([str(a) for a in argv])
    code = args.handler(manager, args)
    return code, capsys.readouterr().out


# -- the LEGO skills give the hand-written domain ---------------------------------------------------
def test_the_lego_skills_generate_a_domain_equivalent_to_the_hand_written_one(lego_manager, capsys, tmp_path):
    generated = tmp_path / "lego.pddl"
    code, out = repac(lego_manager, capsys, "domain", "generate", "--name", "lego", "--config", CONFIG,
                      "--output", generated)  # no flags: the narrowing is the application's action table
    assert (code, out) == (0, f"wrote {generated}\n")
    assert repac(lego_manager, capsys, "domain", "diff", generated, HAND_WRITTEN) == (
        0, f"A = {generated}, B = {HAND_WRITTEN}: equivalent\n")
    text = generated.read_text()
    assert "    brick gripper location - object\n    area assembly_location storage_slot - location\n" in text
    assert "(brick-at ?brick - brick ?location - location)" in text  # not widened to object
    assert repac(lego_manager, capsys, "domain", "check", generated, "--config", CONFIG)[0] == 0


def test_without_the_hierarchy_or_the_narrowing_the_differences_are_named(lego_manager, capsys, tmp_path):
    flat = tmp_path / "flat.pddl"
    repac(lego_manager, capsys, "domain", "generate", "--output", flat)
    code, out = repac(lego_manager, capsys, "domain", "diff", flat, HAND_WRITTEN)
    assert code == 1
    assert out.splitlines() == [
        "type area: only in B (area - location)",
        "type storage_slot: only in B (storage_slot - location)",
        "type assembly_location: assembly_location - object in A, assembly_location - location in B",
        "predicate brick-at: (brick-at ?1 - brick ?2 - object) in A, (brick-at ?1 - brick ?2 - location) in B",
        "predicate fits: (fits ?1 - brick ?2 - object) in A, (fits ?1 - brick ?2 - location) in B",
        "predicate location-filled: (location-filled ?1 - object) in A, (location-filled ?1 - location) in B",
        "predicate location-free: (location-free ?1 - object) in A, (location-free ?1 - location) in B",
        "action pick_brick: parameter 2 is ?location - location in A, ?location - area in B",
        "action place_brick: parameter 2 is ?location - location in A, ?location - storage_slot in B",
        f"A = {flat}, B = {HAND_WRITTEN}: 9 difference(s)"]
    # domain check, given the application's hierarchy, no longer says 0 mismatches for it
    code, out = repac(lego_manager, capsys, "domain", "check", flat, "--config", CONFIG)
    assert code == 1 and out.splitlines()[:2] == [
        "type assembly_location: its parent is object in the domain, location in the subtypes",
        "predicate brick-at: argument 2 is a object in the domain, wider than the type its uses need (location)"]
    assert out.rstrip().endswith(f"{flat}: 5 mismatch(es) with the installed skills")
    hierarchy_only = tmp_path / "typed.pddl"
    repac(lego_manager, capsys, "domain", "generate", *HIERARCHY, "--output", hierarchy_only)
    assert repac(lego_manager, capsys, "domain", "diff", hierarchy_only, HAND_WRITTEN)[1].splitlines()[:-1] == [
        "action pick_brick: parameter 2 is ?location - location in A, ?location - area in B",
        "action place_brick: parameter 2 is ?location - location in A, ?location - storage_slot in B"]


def test_a_narrowing_must_fit_the_skill(lego_manager):
    descriptions = [lego_manager.describe(n) for n in lego_manager.skills]
    subtypes = {"storage_slot": "location", "area": "location"}
    with pytest.raises(PlanningError, match=r"narrow: pick_brick.location: gripper is not a subtype of the "
                                            r"skill's object type location"):
        generate_domain(descriptions, subtypes=subtypes, narrow={"pick_brick": {"location": "gripper"}})
    with pytest.raises(PlanningError, match=r"narrow: pick_brick.hand: not a parameter of the action"):
        generate_domain(descriptions, subtypes=subtypes, narrow={"pick_brick": {"hand": "area"}})
    with pytest.raises(PlanningError, match=r"narrow: fly: no planning action of that name"):
        generate_domain(descriptions, narrow={"fly": {"x": "area"}})
    with pytest.raises(PlanningError, match=r"cycle: area -> location -> area"):
        generate_domain(descriptions, subtypes={"area": "location", "location": "area"})


# -- diff --------------------------------------------------------------------------------------------
BASE = """(define (domain d)
  (:requirements :strips :typing :negative-preconditions :equality :conditional-effects)
  (:types place item - object crate - item)
  (:constants dock - place)
  (:predicates (at ?i - item ?p - place) (open ?p - place) (sealed ?i - item))
  (:action move
    :parameters (?i - item ?from - place ?to - place)
    :precondition (and (at ?i ?from) (open ?to) (not (= ?from ?to)))
    :effect (and (at ?i ?to) (not (at ?i ?from)) (when (sealed ?i) (not (open ?to))))))
"""

#: BASE with other names, conjuncts and effects in another order, other whitespace and a comment.
RENAMED = """; the same domain
(define (domain other-name)
  (:requirements :adl)
  (:types item place - object crate - item)
  (:constants dock - place)
  (:predicates (sealed ?x - item) (open ?y - place) (at ?thing - item ?where - place))
  (:action move
    :parameters (?thing - item ?a - place ?b - place)
    :precondition (and (not (= ?a ?b)) (open ?b) (at ?thing ?a))
    :effect (and (when (sealed ?thing) (not (open ?b))) (not (at ?thing ?a)) (at ?thing ?b))))
"""


def _diff(a: str, b: str) -> list[str]:
    return diff_domains(parse_domain(a, "a.pddl"), parse_domain(b, "b.pddl"))


def test_renaming_and_reordering_are_no_difference() -> None:
    assert _diff(BASE, RENAMED) == []


@pytest.mark.parametrize(("old", "new", "difference"), [
    ("crate - item", "crate - place", "type crate: crate - item in A, crate - place in B"),
    ("(:constants dock - place)", "(:constants dock - place quay - place)", "constant quay: only in B (quay - place)"),
    ("(sealed ?i - item)", "(sealed ?i - object)",
     "predicate sealed: (sealed ?1 - item) in A, (sealed ?1 - object) in B"),
    ("?from - place ?to", "?from - place ?to - place ?by", "action move: 3 parameter(s) in A (?i - item ?from - place "
     "?to - place), 4 in B (?i - item ?from - place ?to - place ?by - place)"),
    ("(?i - item ?from", "(?i - crate ?from", "action move: parameter 1 is ?i - item in A, ?i - crate in B"),
    (" (not (= ?from ?to)))", ")", "action move: precondition (not (= ?from ?to)) only in A"),
    ("(open ?to) (not", "(open ?from) (not", "action move: precondition (open ?to) only in A"),
    ("(not (at ?i ?from))", "", "action move: delete effect (at ?i ?from) only in A"),
    ("(when (sealed ?i) (not (open ?to)))", "(not (open ?to))",
     "action move: delete effect (when (sealed ?i) (open ?to)) only in A"),
    ("(at ?i ?to) (not", "(at ?i ?to) (sealed ?i) (not", "action move: add effect (sealed ?i) only in B"),
])
def test_each_semantic_difference_is_named(old, new, difference) -> None:
    changed = BASE.replace(old, new, 1)
    assert changed != BASE
    found = _diff(BASE, changed)
    assert difference in found, found


def test_diff_on_the_command_line_exits_0_1_or_2(lego_manager, capsys, tmp_path) -> None:
    (tmp_path / "a.pddl").write_text(BASE)
    (tmp_path / "b.pddl").write_text(RENAMED)
    (tmp_path / "c.pddl").write_text(BASE.replace("(open ?to) (not", "(open ?from) (not"))
    (tmp_path / "bad.pddl").write_text(BASE.replace("(open ?to) (not", "(opn ?to) (not"))
    assert repac(lego_manager, capsys, "domain", "diff", tmp_path / "a.pddl", tmp_path / "b.pddl")[0] == 0
    assert repac(lego_manager, capsys, "domain", "diff", tmp_path / "a.pddl", tmp_path / "c.pddl")[0] == 1
    from repac_core.cli import main

    assert main(["domain", "diff", str(tmp_path / "a.pddl"), str(tmp_path / "bad.pddl")]) == 2
    assert f"{tmp_path / 'bad.pddl'}:8: unknown predicate 'opn'" in capsys.readouterr().err


# -- check -------------------------------------------------------------------------------------------
class _Move:
    description = SkillDescription(
        "move", "move an item to an open place",
        objects=(ObjectSpec("i", "item"), ObjectSpec("from", "place"), ObjectSpec("to", "place")),
        preconditions=("(at ?i ?from)", "(open ?to)"),
        effects=("(at ?i ?to)", "(not (at ?i ?from))"))


def test_check_compares_an_equality_precondition_and_a_conditional_effect_instead_of_crashing() -> None:
    problems = check_domain(parse_domain(BASE, "d.pddl"), [_Move.description])
    assert problems == [
        "action move: precondition (not (= ?from ?to)) is in the domain but not in skill 'move'",
        "action move: effect (when (sealed ?i) (not (open ?to))) is in the domain but not in skill 'move'"]


def test_check_on_the_command_line_with_an_equality_precondition(lego_manager, capsys, tmp_path) -> None:
    domain = tmp_path / "lego.pddl"
    domain.write_text(HAND_WRITTEN.read_text().replace(
        ":precondition (and (brick-at ?brick ?location) (gripper-free ?gripper))",
        ":precondition (and (brick-at ?brick ?location) (gripper-free ?gripper) (not (= ?brick ?gripper)))"))
    code, out = repac(lego_manager, capsys, "domain", "check", domain)
    assert code == 1 and out.splitlines() == [
        "action pick_brick: precondition (not (= ?brick ?gripper)) is in the domain but not in skill 'pick_brick'",
        f"{domain}: 1 mismatch(es) with the installed skills"]


def test_the_hand_written_lego_domain_checks_with_its_hierarchy(lego_manager) -> None:
    descriptions = [lego_manager.describe(n) for n in lego_manager.skills]
    subtypes = {"storage_slot": "location", "assembly_location": "location", "area": "location"}
    assert check_domain(read_domain(HAND_WRITTEN), descriptions, subtypes) == []
    wrong = {**subtypes, "area": "object"}
    assert check_domain(read_domain(HAND_WRITTEN), descriptions, wrong) == [
        "type area: its parent is location in the domain, object in the subtypes",
        "predicate brick-at: argument 2 is a location in the domain, not the type its uses need (object)"]


# -- stage 3 on the generated domain -------------------------------------------------------------------
def _printed_plan(lines: list[str]) -> str:
    """The first plan run_stage3 prints ('  1. pick_brick brick=b location=l gripper=g'), as a plan file."""
    start = next(i for i, line in enumerate(lines) if line.startswith("  plan by "))
    steps = []
    for line in lines[start + 1:]:
        match = re.match(r"^\s+\d+\. (\S+) (.*)$", line)
        if match is None:
            break
        steps.append("(" + " ".join([match.group(1), *(kv.split("=", 1)[1] for kv in match.group(2).split())]) + ")")
    return "\n".join(steps) + "\n"


@pytest.mark.parametrize("backend", ["fast_downward", "pyperplan"])
def test_the_stage3_refill_runs_on_the_generated_domain_and_its_plan_is_valid_in_the_hand_written_one(
        lego_manager, capsys, tmp_path, backend) -> None:
    """The real cell, detection and planner; the world checked in the simulation by run_stage3."""
    stage3 = pytest.importorskip("repac_app_lego.stage3")
    missing = {"detect_bricks", "find_missing_parts"} - set(lego_manager.skills)
    if missing or "mujoco_cell" not in lego_manager.robots or backend not in lego_manager.planners:
        pytest.skip("needs repac-cell-mujoco, repac-skills-vision and repac-planners")
    data = tmp_path / "lego"
    shutil.copytree(LEGO, data)
    generated = data / "planning" / "domain.pddl"
    repac(lego_manager, capsys, "domain", "generate", "--name", "lego", "--config", CONFIG, "--output", generated)
    assert "generated by `repac domain generate`" in generated.read_text()
    lines: list[str] = []
    args = argparse.Namespace(seed=3, filled=6, extra=1, state=str(tmp_path / "stage3.sqlite"),
                              plans=str(tmp_path / "plans"), attempts=3, timeout=60.0, backend=backend,
                              data_dir=str(data), out=lines.append)
    code = stage3.run_stage3(lego_manager, args)
    text = "\n".join(lines)
    assert code == 0, text
    assert "8/8 slots hold one brick of their type" in text and text.rstrip().endswith("PASS")
    assert "achieved after 1 attempt(s)" in text  # so the problem file below is the one the printed plan solved
    plan = tmp_path / "refill.plan"
    plan.write_text(_printed_plan(lines))
    assert plan.read_text().count("(place_brick ") == 2
    problem = tmp_path / "plans" / "refill.pddl"
    for domain in (HAND_WRITTEN, generated):
        verdict = validate_files(plan, domain, problem)
        assert verdict.valid, verdict.message


@pytest.mark.parametrize(("argv", "message"), [
    (["--narrow", "pick_brick=area"], "--narrow: expected SKILL.OBJECT=TYPE, got 'pick_brick=area'"),
    (["--subtype", "area"], "--subtype: expected CHILD=PARENT, got 'area'"),
    (["--subtype", "area=location", "--narrow", "pick_brick.location=slot"],
     "narrow: pick_brick.location: slot is not a subtype of the skill's object type location"),
])
def test_bad_generate_options_are_bad_input(capsys, argv, message) -> None:
    from repac_core.cli import main

    assert main(["domain", "generate", *argv]) == 2
    assert message in capsys.readouterr().err


def test_subtypes_on_the_command_line_give_the_hierarchy(lego_manager, capsys) -> None:
    code, out = repac(lego_manager, capsys, "domain", "generate", "--subtype", "assembly_location=location")
    assert code == 0 and "    assembly_location - location\n" in out
    assert "(brick-at ?brick - brick ?location - location)" in out


# -- the action table is the planning view: names and narrower types ---------------------------------
def _config(tmp_path, actions: str):
    """The stage-3 configuration with another action table."""
    text = CONFIG.read_text()
    config = tmp_path / "repac.toml"
    config.write_text(text[:text.index("[components.planner.actions.")] + actions)
    return config


def test_narrow_on_the_command_line_overrides_the_action_table(lego_manager, capsys, tmp_path) -> None:
    wider = tmp_path / "wider.pddl"
    repac(lego_manager, capsys, "domain", "generate", "--config", CONFIG, "--narrow", "place_brick.location=location",
          "--output", wider)
    assert repac(lego_manager, capsys, "domain", "diff", wider, HAND_WRITTEN)[1].splitlines()[:-1] == [
        "action place_brick: parameter 2 is ?location - location in A, ?location - storage_slot in B"]


def test_an_action_named_otherwise_than_its_skill_is_generated_under_its_name(lego_manager, capsys, tmp_path):
    """A hyphenated action bound to pick_brick, its parameters renamed: the hand-written domain with the
    same action renamed is its equivalent, and domain check compares it with pick_brick as the table maps it."""
    config = _config(tmp_path, """[components.planner.actions.take-from-table]
skill = "pick_brick"
parameters = { b = "brick", from = "location", g = "gripper" }
types = { from = "area" }

[components.planner.actions.place_brick]
types = { location = "storage_slot" }
""")
    generated = tmp_path / "renamed.pddl"
    repac(lego_manager, capsys, "domain", "generate", "--name", "lego", "--config", config, "--output", generated)
    text = generated.read_text()
    assert "(:action take-from-table\n    :parameters (?b - brick ?from - area ?g - gripper)" in text
    assert "(brick-at ?b ?from)" in text and "(:action pick_brick" not in text
    renamed = tmp_path / "hand-renamed.pddl"
    renamed.write_text(HAND_WRITTEN.read_text().replace("(:action pick_brick", "(:action take-from-table"))
    assert repac(lego_manager, capsys, "domain", "diff", generated, renamed)[0] == 0
    code, out = repac(lego_manager, capsys, "domain", "check", generated, "--config", config)
    assert (code, "note: planning skills" in out) == (0, False)
    code, out = repac(lego_manager, capsys, "domain", "check", renamed, "--config", config)
    assert code == 1 and out.splitlines()[0] == (
        "action take-from-table: skill object 'b' is not a parameter of the action")


@pytest.mark.parametrize(("actions", "message"), [
    ('[components.planner.actions.pick_brick]\ntypes = { location = "gripper" }\n',
     "actions.pick_brick.types.location: gripper is not a subtype of the skill's object type location"),
    ('[components.planner.actions.pick_brick]\ntypes = { hand = "area" }\n',
     "actions.pick_brick.types.hand: not a parameter of the action (its parameters: brick, location, gripper)"),
    ('[components.planner.actions.grab]\nskill = "grab_brick"\n',
     "actions.grab.skill: 'grab_brick' is no installed skill that declares preconditions or effects"),
    ('[components.planner.actions.pick_brick]\ntypes = { location = 3 }\n',
     "components.planner.actions.pick_brick.types: expected a table of action parameter -> PDDL type"),
])
def test_a_bad_action_table_is_bad_input_to_generate(capsys, tmp_path, actions, message) -> None:
    from repac_core.cli import main

    assert main(["domain", "generate", "--config", str(_config(tmp_path, actions))]) == 2
    assert message in capsys.readouterr().err

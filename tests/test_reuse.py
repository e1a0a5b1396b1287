"""The skill reuse report (Fig. 6 of the paper): reused and new skills per stage."""

from __future__ import annotations

from support import Counter, manager_with

from repac_core import Call, CompositeSkill, Param, SkillDescription, StateMachine
from repac_core.cli import main
from repac_core.reuse import format_reuse, reuse_report


class CountTwice(CompositeSkill):
    description = SkillDescription("count_twice", "count twice", parameters=(Param("n", "int"),))
    flow = StateMachine("a", {"a": Call("counter", {"n": 1}, then="b"), "b": Call("counter", {"n": 2})})


class Scripted(CompositeSkill):
    description = SkillDescription("scripted", "calls count_twice from a script")
    uses = frozenset({"count_twice"})

    def script(self):
        self.call("count_twice", n=1)


def test_stages_reuse_the_skills_of_earlier_stages_including_subordinate_ones():
    manager = manager_with(Counter, CountTwice, Scripted)
    plan = lambda *skills: manager_plan(manager, skills)  # noqa: E731
    rows = reuse_report([("stage 1", [plan("counter")]), ("stage 2", [plan("count_twice")]),
                         ("stage 3", [plan("scripted", "counter")])], manager.skill_class)
    assert [(r.stage, r.reused, r.new) for r in rows] == [
        ("stage 1", (), ("counter",)),
        ("stage 2", ("counter",), ("count_twice",)),
        ("stage 3", ("count_twice", "counter"), ("scripted",)),
    ]
    text = format_reuse(rows)
    assert "stage 2         2       1    1  " + "#" * 20 + "+" * 20 + "  50% reused" in text
    assert "stage 3: reused count_twice, counter; new scripted" in text


def manager_plan(manager, skills):
    from repac_core.plan import parse_plan
    return parse_plan({"steps": [{"skill": s, "parameters": {"n": 1} if s == "count_twice" else {}} for s in skills]},
                      manager.describe)


def test_a_script_composite_declaring_uses_needs_them_installed():
    manager = manager_with(Scripted)
    assert "needs skill(s) not installed: count_twice" in manager.report.failures[0].reason


def test_the_cli_reads_plan_folders(tmp_path, capsys, monkeypatch):
    (tmp_path / "one").mkdir()
    (tmp_path / "one" / "a.yaml").write_text("steps:\n  - {skill: wait, parameters: {duration: 0}}\n")
    (tmp_path / "two.yaml").write_text("steps:\n  - {skill: wait, parameters: {duration: 0}}\n"
                                       "  - {skill: log, parameters: {message: hi}}\n")
    monkeypatch.setenv("REPAC_DISABLE_PLUGINS", "")
    assert main(["skills", "reuse", f"s1={tmp_path / 'one'}", f"s2={tmp_path / 'two.yaml'}"]) == 0
    out = capsys.readouterr().out
    assert "s2: reused wait; new log" in out

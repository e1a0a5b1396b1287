"""The observation hooks: plugins see every skill state change and every task."""

from __future__ import annotations

from support import Counter, manager_with, plugin_module

from repac_core import SkillsManager
from repac_core.app import Application
from repac_core.task import TaskStatus


def test_observers_see_skill_status_and_task_start_and_finish():
    seen = []
    manager = manager_with(
        Counter,
        repac_skill_status=lambda event: seen.append(("status", event.skill, event.to_state.value)),
        repac_task_started=lambda task: seen.append(("started", task.plan.name, task.status.value)),
        repac_task_finished=lambda task: seen.append(("finished", task.plan.name, task.status.value)),
    )
    app = Application(manager=manager)
    task = app.run(app.parse_plan({"name": "watched", "steps": [{"skill": "counter"}]}), timeout=10)
    app.close()
    assert task.status is TaskStatus.DONE
    assert seen[0] == ("started", "watched", "running")
    assert seen[-1] == ("finished", "watched", "done")
    assert [s[2] for s in seen[1:-1]] == ["STARTING", "EXECUTE", "COMPLETING", "COMPLETE", "RESETTING", "IDLE"]


def test_a_plugin_adds_a_repac_subcommand(capsys):
    from repac_core.cli import build_parser

    def handler(manager, args):
        print(f"hello {args.who}")
        return 0

    manager = manager_with(repac_register_commands=lambda register: register(
        "greet", "say hello", lambda parser: parser.add_argument("who"), handler))
    args = build_parser(manager).parse_args(["greet", "cell"])
    assert args.handler(manager, args) == 0
    assert capsys.readouterr().out == "hello cell\n"


def _two_demos() -> SkillsManager:
    """Two applications with a demo each, both with a ``--state`` option of their own."""
    def demo(name: str, default: bool):
        def hook(register):
            register(name, f"the {name} demo", lambda parser: parser.add_argument("--state", default=name),
                     lambda manager, args: print(f"{name} {args.state}") or 0, default=default)
        return plugin_module(f"app_{name}", repac_register_demos=hook)
    manager = SkillsManager([demo("first", True), demo("second", False)], installed=False)
    manager.load()
    return manager


def test_repac_demo_runs_the_default_application_or_the_one_named_by_app(capsys):
    from repac_core.cli import build_parser

    manager = _two_demos()
    for argv, expected in ((["demo"], "first first"), (["demo", "--app", "second"], "second second"),
                           (["demo", "--app=second", "--state", "x"], "second x")):
        args = build_parser(manager, argv).parse_args(argv)
        assert args.handler(manager, args) == 0
        assert capsys.readouterr().out == expected + "\n"


def test_repac_demo_refuses_an_unknown_application(capsys):
    import pytest

    from repac_core.cli import build_parser

    with pytest.raises(SystemExit):
        build_parser(_two_demos(), ["demo", "--app", "third"]).parse_args(["demo", "--app", "third"])
    assert "invalid choice: 'third' (choose from 'first', 'second')" in capsys.readouterr().err

"""The observation hooks: plugins see every skill state change and every task."""

from __future__ import annotations

from support import Counter, manager_with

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

"""A served cell through its client: descriptions, configuration, snapshots, plans, commands, events."""

from __future__ import annotations

import subprocess
import sys
import threading
from pathlib import Path

import pytest
from repac_zenoh import CellNotFound, RemoteError, connect

from repac_core import SkillsManager, State
from repac_core.plan import parse_plan
from repac_core.task import TaskStatus

PLAN = {"name": "hello", "steps": [
    {"id": "a", "skill": "log", "parameters": {"message": "hi"}},
    {"id": "b", "skill": "log", "parameters": {"message": "$a.message"}},
]}


def long_wait(duration: float = 60.0) -> dict:
    return {"name": "long", "steps": [{"id": "first", "skill": "log", "parameters": {"message": "x"}},
                                      {"id": "pause", "skill": "wait", "parameters": {"duration": duration}},
                                      {"id": "last", "skill": "log", "parameters": {"message": "y"}}]}


@pytest.fixture(scope="module")
def local():
    manager = SkillsManager()
    manager.load()
    return manager


def test_descriptions_and_configuration_are_served(client, local):
    served = {d.name: d for d in client.skills()}
    assert served["log"] == local.describe("log")
    assert client.config["stage"] == 2 and client.config["components"]["blackboard"]["path"] == "board.sqlite"
    assert client.blackboard() == [{"id": "brick1", "type": "brick",
                                    "parameters": {"color": "red", "pose": [0.1, 0.2, 0.0]}}]


def test_a_plan_runs_remotely_with_progress_and_status_events(cell, local):
    progress, events = [], []
    with connect(cell.name, connect=[cell.endpoint], timeout=10, on_progress=progress.append) as client:
        client.subscribe(events.append)
        task = client.run(PLAN, timeout=60)
        assert task.status is TaskStatus.DONE and not task.lost
        assert task.results == {"a": {"message": "hi"}, "b": {"message": "hi"}}
        assert task.done_steps == ["a", "b"]
        assert (task.id, "hello", TaskStatus.DONE) in client.status()
        local_plan = parse_plan(PLAN, local.describe)
        assert client.run(local_plan, timeout=60).status is TaskStatus.DONE  # an ActionPlan travels too
    assert [(p.step, p.status) for p in progress[:4]] == [("a", "started"), ("a", "done"),
                                                         ("b", "started"), ("b", "done")]
    assert [e.to_state for e in events[:6]] == [State.STARTING, State.EXECUTE, State.COMPLETING, State.COMPLETE,
                                                State.RESETTING, State.IDLE]


def test_hold_unhold_and_stop_reach_the_running_skill(client):
    states: dict[State, threading.Event] = {s: threading.Event() for s in (State.EXECUTE, State.HELD, State.STOPPED)}
    reached = threading.Event()

    def observe(event):
        if event.skill == "wait" and event.to_state in states:
            states[event.to_state].set()
            reached.set()
    client.subscribe(observe)
    task = client.submit(long_wait())
    assert states[State.EXECUTE].wait(60)
    states[State.EXECUTE].clear()
    task.hold()
    assert states[State.HELD].wait(60)
    task.unhold()
    assert states[State.EXECUTE].wait(60)
    client.controller.stop()  # the running task, as on a local Application
    assert task.wait(60) is TaskStatus.STOPPED
    assert task.failure.step == "pause" and task.done_steps == ["first"]


def test_command_errors_come_back_with_the_cells_message(client):
    task = client.run(PLAN, timeout=60)
    with pytest.raises(RemoteError, match=f"task {task.id} has already done"):
        task.hold()
    with pytest.raises(RemoteError, match="field 'task': no task 99999 on cell 'cell1'"):
        client.hold(99999)
    with pytest.raises(RemoteError, match="no task is running"):
        client.abort()


def test_a_cell_that_does_not_exist_is_named_within_the_timeout(cell):
    with pytest.raises(CellNotFound, match="no repac cell 'cell9' answered within 1 s"):
        connect("cell9", connect=[cell.endpoint], timeout=1)


def test_nothing_listening_is_an_error_naming_the_cell_and_endpoint(port):
    endpoint = f"tcp/127.0.0.1:{port}"
    with pytest.raises(RemoteError, match=f"cell 'cell1': cannot open a zenoh session on {endpoint}"):
        connect("cell1", connect=[endpoint], timeout=1)


def test_each_served_cell_gets_its_own_blackboard_file(serve):
    config = '[application]\nname = "pair"\nstage = 2\n[components.blackboard]\npath = "shared.sqlite"\n'
    first = serve("first", config, "--blackboard", "first.sqlite")
    second = serve("second", config, "--blackboard", "second.sqlite", folder=first.folder)
    for served in (first, second):
        with connect(served.name, connect=[served.endpoint], timeout=10) as client:
            assert client.config["components"]["blackboard"]["path"] == f"{served.name}.sqlite"
            assert client.run(PLAN, timeout=60).status is TaskStatus.DONE
    assert (first.folder / "first.sqlite").is_file() and (first.folder / "second.sqlite").is_file()



REPAC = str(Path(sys.executable).with_name("repac"))
BOARD = '[application]\nname = "basic"\nstage = 2\n[components.blackboard]\npath = "board.sqlite"\n'


def test_prepare_sets_the_cell_up_and_adds_its_own_query(serve, tmp_path):
    here = str(Path(__file__).parent)  # prepared_cell.py: on the serving process's path
    folder = tmp_path / "prep"
    folder.mkdir()
    (folder / "repac.toml").write_text(BOARD, encoding="utf-8")
    served = serve("prep", folder=folder, args=[
        sys.executable, "-c", f"import sys; sys.path.insert(0, {here!r}); from repac_core.cli import main; "
        "sys.exit(main())", "serve", "--config", "{folder}/repac.toml", "--name", "{name}",
        "--listen", "tcp/127.0.0.1:{port}", "--prepare", "prepared_cell:prepare",
        "--prepare-option", "colour=red", "--prepare-option", "size=2"])
    with connect("prep", connect=[served.endpoint], timeout=10) as client:
        assert client.query("hello", {"x": 1}) == {"options": {"colour": "red", "size": "2"}, "request": {"x": 1},
                                                   "cell": "basic"}
        assert client.blackboard() == [{"id": "prepared", "type": "marker",
                                        "parameters": {"colour": "red", "size": "2"}}]
        with pytest.raises(RemoteError, match="not JSON"):
            client._get("hello", b"{nope")


@pytest.mark.parametrize(("extra", "message"), [
    (["--prepare", "nothing"], "--prepare 'nothing': expected MODULE:FUNCTION"),
    (["--prepare", "no_such_module_here:prepare"], "cannot import 'no_such_module_here'"),
    (["--prepare", "json:no_such_function"], "module 'json' has no 'no_such_function'"),
    (["--prepare-option", "a=b"], "--prepare-option needs --prepare MODULE:FUNCTION"),
    (["--prepare", "json:dumps", "--prepare-option", "novalue"], "--prepare-option 'novalue': expected KEY=VALUE"),
])
def test_a_bad_prepare_is_refused_before_anything_is_served(tmp_path, extra, message):
    (tmp_path / "repac.toml").write_text('[application]\nname = "basic"\n', encoding="utf-8")
    done = subprocess.run([REPAC, "serve", "--config", str(tmp_path / "repac.toml"), *extra], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode != 0 and message in done.stderr, done.stderr
    assert "serving on" not in done.stdout

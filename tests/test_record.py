"""The execution record (issue 15.1): real SQLite files, real tasks of the installed skills
(repac-skills-basic), a stage-2 board, the simulated cell, and a ``kill -9`` of a real
``repac run`` mid-plan followed by ``repac trace show``."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading

import pytest
from support import manager_with
from test_faults_signals import Process
from test_object_skills import MoveBrick

from repac_core import SkillsManager, State
from repac_core.app import Application
from repac_core.blackboard import Blackboard
from repac_core.blackboard_store import read_board
from repac_core.config import parse_config
from repac_core.errors import ConfigError
from repac_core.record import RECORD_SCHEMA, RecordError, read_task, read_tasks
from repac_core.task import TaskStatus

pytestmark = pytest.mark.timeout(180)

PLAN = ("name: long\nsteps:\n  - {id: hello, skill: log, parameters: {message: hi}}\n"
        "  - {id: pause, skill: wait, parameters: {duration: 600}}\n"
        "  - {id: never, skill: log, parameters: {message: never}}\n")


@pytest.fixture(scope="module")
def manager() -> SkillsManager:
    manager = SkillsManager()
    manager.load()
    if not {"log", "wait"} <= set(manager.skills):
        pytest.skip("repac-skills-basic must be installed")
    return manager


def _repac(*args: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "repac_core.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def _plan(app, *steps):
    return app.parse_plan({"name": "p", "steps": list(steps)})


def test_every_step_its_parameters_results_and_status_events_are_recorded_in_order(manager, tmp_path):
    path = tmp_path / "record.sqlite"
    app = Application(parse_config({"record": {"path": str(path)}}), manager=manager)
    try:
        task = app.run(_plan(app, {"id": "hello", "skill": "log", "parameters": {"message": "hi"}},
                             {"id": "pause", "skill": "wait", "parameters": {"duration": 0.01}},
                             {"id": "echo", "skill": "log", "parameters": {"message": "$hello.message"}}))
        second = app.run(_plan(app, {"id": "bad", "skill": "wait", "parameters": {"duration": -1}}))
    finally:
        app.close()
    assert task.status is TaskStatus.DONE and second.status is TaskStatus.FAILED
    first, failed = read_tasks(path)
    assert (first.id, first.status, first.steps, first.pid) == (task.record_id, "done", 3, os.getpid())
    assert failed.status == "failed" and "duration must not be negative" in failed.failure
    _, events = read_task(path, first.id)
    steps = [(e.name, e.what, e.data.get("parameters", e.data.get("results"))) for e in events if e.kind == "step"]
    assert steps == [("hello", "started", {"message": "hi"}), ("hello", "done", {"message": "hi"}),
                     ("pause", "started", {"duration": 0.01}), ("pause", "done", steps[3][2]),
                     ("echo", "started", {"message": "hi"}), ("echo", "done", {"message": "hi"})]
    assert steps[3][2]["waited"] >= 0.01
    pause = [e.what for e in events if e.kind == "status" and e.name == "wait"]
    assert pause == ["IDLE -> STARTING", "STARTING -> EXECUTE", "EXECUTE -> COMPLETING",
                     "COMPLETING -> COMPLETE", "COMPLETE -> RESETTING", "RESETTING -> IDLE"]
    kinds = [(e.kind, e.name) for e in events]  # the skill's events fall between its step's lines
    assert kinds.index(("step", "pause")) < kinds.index(("status", "wait")) < len(kinds) - 1 - \
        kinds[::-1].index(("status", "wait")) < [i for i, k in enumerate(kinds) if k == ("step", "pause")][1]
    times = [e.time for e in events]
    assert times == sorted(times) and first.started <= times[0] and times[-1] <= first.finished
    _, bad = read_task(path, failed.id)
    assert [e.what for e in bad if e.kind == "step"] == ["started", "failed"]
    assert any(e.what.endswith("-> ABORTED") and "negative" in (e.data or {}).get("error", "") for e in bad)


def test_a_hold_and_a_stop_in_a_step_are_recorded(manager, tmp_path):
    path = tmp_path / "record.sqlite"
    app = Application(parse_config({"record": {"path": str(path)}}), manager=manager)
    executing = threading.Event()
    app.context.observers.append(lambda e: executing.set() if e.to_state is State.EXECUTE else None)
    try:
        task = app.submit(_plan(app, {"id": "a", "skill": "wait", "parameters": {"duration": 600}}))
        assert executing.wait(30)
        task.hold()
        assert task.wait_until(TaskStatus.HELD, timeout=30) is TaskStatus.HELD
        task.unhold()
        task.wait_until(TaskStatus.RUNNING, timeout=30)
        task.stop("enough")
        assert task.wait(30) is TaskStatus.STOPPED
    finally:
        app.close()
    recorded, events = read_task(path, task.record_id)
    seen = [(e.kind, e.what) for e in events]
    assert seen.index(("status", "EXECUTE -> HOLDING")) < seen.index(("status", "HOLDING -> HELD")) \
        < seen.index(("task", "held")) < seen.index(("status", "HELD -> UNHOLDING"))
    assert ("status", "STOPPING -> STOPPED") in seen and seen[-1] == ("step", "stopped")
    assert recorded.status == "stopped" and "enough" in recorded.failure


def test_at_stage_2_the_record_lives_in_the_blackboards_file_with_the_changes_each_step_made(tmp_path):
    path = tmp_path / "state.sqlite"
    board = Blackboard.open(path)
    board.add("brick1", "brick", pose=[0.1, 0.0, 0.0, 1, 0, 0, 0], colour="red")
    board.add("loc4", "location", pose=[0.4, 0.1, 0.0, 1, 0, 0, 0])
    board.close()
    config = parse_config({"application": {"stage": 2}, "components": {"blackboard": {"path": str(path)}}})
    app = Application(config, manager=manager_with(MoveBrick))
    try:
        task = app.run(_plan(app, {"id": "move", "skill": "move_brick",
                                   "parameters": {"brick": "brick1", "location": "loc4"}}), timeout=30)
    finally:
        app.close()
    assert task.status is TaskStatus.DONE, task.failure
    info, rows = read_board(path)  # still a sound board: the record's tables sit beside its own
    assert info.objects == 2 and {r[0] for r in rows} == {"brick1", "loc4"}
    _, events = read_task(path, task.record_id)
    board_events = [(e.name, e.what, e.data["parameters"]["at"]) for e in events if e.kind == "board"]
    assert board_events == [("brick1", "updated", "loc4")]
    order = [(e.kind, e.what) for e in events]
    assert order.index(("step", "started")) < order.index(("board", "updated")) < order.index(("step", "done"))
    listed = _repac("board", "check", str(path), cwd=tmp_path)
    assert listed.returncode == 0, listed.stderr


def test_the_stage_1_demo_on_the_simulated_cell_is_recorded(tmp_path):
    pytest.importorskip("repac_cell_mujoco")
    demo = pytest.importorskip("repac_app_lego.demo")
    from repac_cell_mujoco import MujocoCell

    manager = SkillsManager()
    manager.load()
    stage = demo.prepare(manager)
    name, plan = next(iter(stage.plans.items()))
    cell = MujocoCell({"data_dir": str(stage.data.folder)})
    path = tmp_path / "record.sqlite"
    app = Application(parse_config({"record": {"path": str(path)}}), manager=manager, robot=cell)
    try:
        task = app.run(plan)
    finally:
        app.close()
    assert task.status is TaskStatus.DONE, task.failure
    recorded, events = read_task(path, task.record_id)
    assert recorded.status == "done" and recorded.steps == len(plan.steps)
    done = [e.name for e in events if e.kind == "step" and e.what == "done"]
    assert done == [step.id for step in plan.steps]
    skills = {e.name for e in events if e.kind == "status"}
    assert {step.skill for step in plan.steps} <= skills  # composites' inner skills too
    shown = _repac("trace", "show", str(recorded.id), "--file", str(path), "--json", cwd=tmp_path)
    assert shown.returncode == 0, shown.stderr
    assert [e["name"] for e in json.loads(shown.stdout)["events"] if e["what"] == "done"] == done


def test_kill_9_of_repac_run_mid_plan_leaves_a_record_trace_show_reads(tmp_path):
    (tmp_path / "long.yaml").write_text(PLAN)
    (tmp_path / "repac.toml").write_text('[record]\npath = "run-record.sqlite"\n')
    process = Process(sys.executable, "-m", "repac_core.cli", "run", "long.yaml", cwd=tmp_path)
    process.wait_for("[2/3] pause (wait) ...")
    process.popen.send_signal(signal.SIGKILL)
    code, _, _ = process.finish()
    assert code == -signal.SIGKILL
    listed = _repac("trace", "list", cwd=tmp_path)
    assert listed.returncode == 0, listed.stderr
    assert f"task 1: plan 'long' (3 step(s), {tmp_path / 'long.yaml'})" in listed.stdout
    assert f"running (unfinished: process {process.popen.pid} ended without finishing it)" in listed.stdout
    shown = _repac("trace", "show", "1", cwd=tmp_path)
    assert shown.returncode == 0, shown.stderr
    lines = shown.stdout.splitlines()
    assert any('step hello (log) done {"message": "hi"}' in line for line in lines)
    assert any('step pause (wait) started {"duration": 600.0}' in line for line in lines)
    assert "never" not in shown.stdout  # (whether the wait got to EXECUTE before the kill is not known)
    assert lines[-1] == "  1 of 3 step(s) done: hello"
    as_json = json.loads(_repac("trace", "show", "1", "--json", cwd=tmp_path).stdout)
    assert as_json["task"]["finished"] is None and as_json["task"]["pid"] == process.popen.pid


def _newer(path):
    db = sqlite3.connect(path)
    db.execute("UPDATE repac_record_meta SET value = ? WHERE key = 'schema'", (str(RECORD_SCHEMA + 1),))
    db.commit()
    db.close()


def test_a_record_from_a_newer_repac_is_refused_in_one_message_and_left_as_it_is(manager, tmp_path):
    path = tmp_path / "record.sqlite"
    config = parse_config({"record": {"path": str(path)}})
    app = Application(config, manager=manager)
    app.run(_plan(app, {"id": "hello", "skill": "log", "parameters": {"message": "hi"}}))
    app.close()
    _newer(path)
    before = path.read_bytes()
    with pytest.raises(RecordError, match=r"written by a newer repac \(record schema 2, this repac reads 1\)"):
        Application(config, manager=manager)
    (tmp_path / "p.yaml").write_text(PLAN)
    for args in (("run", "p.yaml", "--config", "repac.toml"), ("trace", "list", "--file", str(path))):
        (tmp_path / "repac.toml").write_text(f'[record]\npath = "{path}"\n')
        result = _repac(*args, cwd=tmp_path)
        assert result.returncode == 2 and result.stdout == "", result
        assert result.stderr.count("\n") == 1 and f"{path}: execution record: written by a newer repac" \
            in result.stderr
    assert path.read_bytes() == before


def test_another_programs_database_as_the_record_is_refused_and_untouched(manager, tmp_path):
    path = tmp_path / "theirs.sqlite"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE orders (id INTEGER)")
    db.commit()
    db.close()
    before = path.read_bytes()
    with pytest.raises(RecordError, match=r"theirs.sqlite: execution record: an SQLite database of other tables"):
        Application(parse_config({"record": {"path": str(path)}}), manager=manager)
    assert path.read_bytes() == before
    shown = _repac("trace", "show", "3", "--file", str(path), cwd=tmp_path)
    assert shown.returncode == 2 and "theirs.sqlite: execution record: no execution record in this file" in shown.stderr


@pytest.mark.parametrize("table, key, problem", [
    ({"where": "x"}, "record.where", "unknown key (keys: path, enabled, checkpoints)"),
    ({"path": 3}, "record.path", "must be a file path"),
    ({"enabled": "yes"}, "record.enabled", "must be true or false"),
    ({"checkpoints": 1}, "record.checkpoints", "must be true or false"),
])
def test_bad_record_keys_name_the_key(table, key, problem):
    with pytest.raises(ConfigError) as raised:
        parse_config({"record": table}, "app.toml")
    assert "app.toml" in str(raised.value) and key in str(raised.value) and problem in str(raised.value)


def test_stage_1_keeps_no_record_unless_configured_and_enabled_false_turns_it_off(manager, tmp_path):
    assert Application(manager=manager).record is None
    config = parse_config({"record": {"path": str(tmp_path / "r.sqlite"), "enabled": False}})
    app = Application(config, manager=manager)
    assert app.record is None
    app.close()
    assert not (tmp_path / "r.sqlite").exists()
    missing = _repac("trace", "show", "1", "--file", str(tmp_path / "none.sqlite"), cwd=tmp_path)
    assert missing.returncode == 2 and "none.sqlite: execution record: no such file" in missing.stderr
    unknown = tmp_path / "one.sqlite"
    app = Application(parse_config({"record": {"path": str(unknown)}}), manager=manager)
    app.run(_plan(app, {"id": "hello", "skill": "log", "parameters": {"message": "hi"}}))
    app.close()
    wrong = _repac("trace", "show", "7", "--file", str(unknown), cwd=tmp_path)
    assert wrong.returncode == 2 and "no task 7 (recorded: tasks 1-1)" in wrong.stderr

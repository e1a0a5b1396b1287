"""The Timeline tab: a recorded task read back from its SQLite file and replayed, without a browser.

The record is a real one: ``repac demo --stage 2`` in a process of its own on the simulated
cell (gone when the tests read it), and a short plan of real skills held, unheld and stopped.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[3]
PLANS = ROOT / "domains" / "lego" / "stage2" / "plans"
pytestmark = pytest.mark.timeout(300)


@pytest.fixture(scope="module")
def manager():
    from repac_core import SkillsManager

    manager = SkillsManager()
    manager.load()
    if not {"pick_brick", "wait"} <= set(manager.skills) or "mujoco_cell" not in manager.robots:
        pytest.skip("needs the LEGO application, its skills, the cell and repac-skills-basic installed")
    return manager


@pytest.fixture(scope="module")
def stage2(manager, tmp_path_factory) -> Path:
    """The blackboard file (with its record) of a stage-2 run of two products, in a process that ended."""
    state = tmp_path_factory.mktemp("stage2") / "state.sqlite"
    run = subprocess.run([sys.executable, "-m", "repac_core.cli", "demo", "--stage", "2", "--fresh",
                          "--state", str(state), "--product", "stairs", "--product", "cross"],
                         capture_output=True, text=True, timeout=240, env={**os.environ, "MUJOCO_GL": "egl"})
    assert run.returncode == 0, run.stdout + run.stderr
    return state


def test_a_stage_2_task_reads_back_as_its_steps_skills_and_board_changes(stage2) -> None:
    from repac_core.blackboard_store import read_board

    from repac_dashboard.timeline import Timeline, recorded_tasks

    tasks = recorded_tasks(stage2)
    assert [(t.plan, t.status) for t in tasks] == [("cross", "done"), ("stairs", "done")]  # newest first
    first = Timeline.load(stage2, tasks[1].id)
    plan = yaml.safe_load((PLANS / "stairs.yaml").read_text())["steps"]
    assert [(s.index, s.id, s.skill, s.status) for s in first.steps] == \
        [(i, p["id"], p["skill"], "done") for i, p in enumerate(plan)]
    assign, pick, assemble = first.steps[:3]
    brick, slot = assign.results["brick"], assign.results["location"]
    assert pick.parameters == {"brick": brick, "location": slot, "gripper": "gripper"}  # the refs resolved
    assert len(pick.results["grasp_pose"]) == 7
    spans = [(s.start, s.end) for s in first.steps]
    assert all(a <= b for a, b in spans) and all(spans[i][1] <= spans[i + 1][0] for i in range(len(spans) - 1))
    assert first.start <= spans[0][0] and spans[-1][1] <= first.end
    picking = [c for c in first.skill_changes if c.skill == "pick_brick" and pick.start <= c.time <= pick.end]
    assert [c.after for c in picking][:2] == ["STARTING", "EXECUTE"] and picking[-1].after == "IDLE"
    assert first.interventions == []  # nobody held it
    assert first.step_at(pick.start) is pick and first.step_at(first.start - 1) is None
    assert first.skill_states_at(pick.start + (pick.end - pick.start) / 2).get("pick_brick") == "EXECUTE"
    # the board: the brick before its first recorded change (seeded outside any task), in the gripper, assembled
    before = first.board_at(first.start)
    assert not before[brick].known and before[brick].pose is None
    board_now = {object_id: parameters for object_id, _, parameters in read_board(stage2)[1]}
    untouched = [key for key, entry in before.items() if entry.known]  # nothing recorded changed them
    assert untouched and all(before[key].parameters == board_now[key] for key in untouched)
    held = first.board_at(pick.end)
    assert held[brick].parameters["location"] == "gripper" and held["gripper"].parameters["holds"] == brick
    assert held[slot].parameters["holds"] is None
    placed = first.board_at(assemble.end)[brick]
    assert placed.parameters["location"] == "assembly_location_1" and pick.end < placed.since <= assemble.end
    # task 2 starts from what task 1 left, and ends as the board file holds it now
    second = Timeline.load(stage2, tasks[0].id)
    assert second.board_at(second.start)[brick].parameters == placed.parameters
    board = board_now
    end = second.board_at(second.end)
    assert all(entry.parameters == board[key] for key, entry in end.items())
    assert set(end) == set(board)
    poses = second.poses_at(second.end)
    moved = second.steps[0].results["brick"]
    assert poses[moved] == tuple(board[moved]["pose"]) and all(len(p) == 7 for p in poses.values())


def test_holds_unholds_and_stops_are_on_the_timeline_with_their_times(manager, tmp_path) -> None:
    from repac_core import State
    from repac_core.app import Application
    from repac_core.config import parse_config
    from repac_core.task import TaskStatus

    from repac_dashboard.timeline import Timeline

    path = tmp_path / "record.sqlite"
    app = Application(parse_config({"record": {"path": str(path)}}), manager=manager)
    executing = threading.Event()
    app.context.observers.append(lambda e: executing.set() if (e.skill, e.to_state) == ("wait", State.EXECUTE)
                                 else None)
    try:
        plan = app.parse_plan({"name": "pause", "steps": [
            {"id": "hello", "skill": "log", "parameters": {"message": "hi"}},
            {"id": "pause", "skill": "wait", "parameters": {"duration": 600}}]})
        task = app.submit(plan)
        assert executing.wait(30)  # the wait skill executes: a hold now is one in a skill
        task.hold()
        assert task.wait_until(TaskStatus.HELD, timeout=30) is TaskStatus.HELD
        task.unhold()
        assert task.wait_until(TaskStatus.RUNNING, timeout=30) is TaskStatus.RUNNING
        task.stop("enough")
        assert task.wait(30) is TaskStatus.STOPPED
    finally:
        app.close()
    timeline = Timeline.load(path, task.record_id)
    seen = [(i.who, i.what) for i in timeline.interventions]
    for expected in [("wait", "hold"), ("wait", "held"), ("pause", "task held"), ("wait", "unhold"),
                     ("pause", "task running"), ("wait", "stop"), ("wait", "stopped")]:
        assert expected in seen, seen
    assert seen.index(("wait", "hold")) < seen.index(("wait", "unhold")) < seen.index(("wait", "stop"))
    times = [i.time for i in timeline.interventions]
    assert times == sorted(times) and timeline.start <= times[0] and times[-1] <= timeline.end
    assert [(s.id, s.status) for s in timeline.steps] == [("hello", "done"), ("pause", "stopped")]
    assert "enough" in timeline.task.failure and timeline.board_at(timeline.end) == {}


def test_the_timeline_view_shows_a_task_and_replays_its_poses_in_the_3d_view(manager, stage2) -> None:
    """Headless: the widgets' HTML and what the 3D view's window would draw (the scene it keeps)."""
    import umsgpack

    from repac_dashboard import CellView, TimelineView

    cell = manager.make_robot("mujoco_cell", {"data_dir": str(ROOT / "domains" / "lego")})
    view = CellView(cell, pace=0)
    timeline_view = TimelineView(stage2, view)

    def drawn(name: str) -> list[float]:
        for packed in view.window.scene():
            command = umsgpack.unpackb(packed)
            if command["type"] == "set_transform" and command["path"] == f"/meshcat/cell/{name}":
                return list(command["matrix"][12:15])
        raise AssertionError(f"{name} is not drawn")

    try:
        assert [label.split(":")[0] for label, _ in timeline_view.choose.options] == ["task 2", "task 1"]
        tl = timeline_view.select(1)
        for step in tl.steps:
            assert f"<b>{step.id}</b>" in timeline_view.steps.value
        assert "stairs" in timeline_view.summary.value and "6 of 6 steps done" in timeline_view.summary.value
        assert "no holds" in timeline_view.interventions.value and "pick_brick: IDLE -&gt; STARTING" in \
            timeline_view.skill_log.value
        brick = tl.steps[0].results["brick"]
        start = drawn(brick)
        assert start == pytest.approx(list(cell.brick_pose(brick)[:3]), abs=1e-9)
        assert "not recorded before its first change" in timeline_view.board.value
        pick = tl.steps[1]
        timeline_view.slider.value = tl.frame(pick.end)  # as the player or a drag would
        assert f"<b>{pick.id}</b> (pick_brick) ended" in timeline_view.moment.value
        assert "&quot;location&quot;: &quot;gripper&quot;" in timeline_view.board.value
        assert drawn(brick) == pytest.approx(tl.poses_at(pick.end)[brick][:3], abs=1e-9)
        assert drawn(brick)[2] > start[2] + 0.03  # lifted
        timeline_view.slider.value = timeline_view.slider.max
        assert drawn(brick) == pytest.approx(tl.poses_at(tl.end)[brick][:3], abs=1e-9)
        timeline_view.slider.value = 0  # back before the pick: the brick as the cell has it
        assert drawn(brick) == pytest.approx(start, abs=1e-9)
        timeline_view.slider.value = timeline_view.slider.max
        timeline_view.live()
        assert drawn(brick) == pytest.approx(start, abs=1e-9)
    finally:
        timeline_view.close()
        view.close()


def test_the_dashboard_has_a_timeline_tab_over_the_applications_record(manager, stage2, tmp_path) -> None:
    import shutil

    from repac_app_lego.stage2 import make_application
    from repac_app_lego.stage2_products import load_data

    from repac_dashboard import Dashboard

    state = tmp_path / "state.sqlite"
    shutil.copy(stage2, state)
    app, cell = make_application(manager, state, load_data(None))
    dash = Dashboard(app, cell=cell, view=False)
    try:
        titles = [dash.tab.get_title(i) for i in range(len(dash.tab.children))]
        assert titles[-1] == "Timeline" and dash.timeline.path == app.record.path
        dash.tab.selected_index = len(titles) - 1
        assert len(dash.timeline.choose.options) == 2 and "cross" in dash.timeline.summary.value
    finally:
        dash.close()
        app.close()

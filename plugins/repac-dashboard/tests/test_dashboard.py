"""The widgets on the real simulated cell, without a kernel (updates apply at once)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

LEGO = Path(__file__).resolve().parents[3] / "domains" / "lego"


@pytest.fixture(scope="module")
def manager():
    from repac_core import SkillsManager

    manager = SkillsManager()
    manager.load()
    if "mujoco_cell" not in manager.robots or "move_joints" not in manager.skills:
        pytest.skip("needs repac-cell-mujoco and repac-skills-motion installed")
    return manager


@pytest.fixture
def stage1(manager):
    from repac_core.app import Application

    cell = manager.make_robot("mujoco_cell", {"data_dir": str(LEGO)})
    app = Application(manager=manager, robot=cell)
    yield app, cell
    current = app.controller.current
    if current is not None and str(current.status) not in ("done", "failed", "stopped"):
        current.stop()  # never leave a held task behind: close() waits for it
    app.close()


def test_dispatcher_coalesces_and_runs_on_the_ui_thread() -> None:
    import asyncio

    from repac_dashboard import UiDispatcher

    async def main():
        ui = UiDispatcher(interval=0.01)
        seen = []
        threads = set()

        def work():
            for i in range(500):
                ui.call("k", lambda i=i: (seen.append(i), threads.add(threading.get_ident())))

        worker = threading.Thread(target=work)
        worker.start()
        worker.join()
        await asyncio.sleep(0.1)
        return seen, threads

    seen, threads = asyncio.run(main())
    assert seen[-1] == 499 and len(seen) < 50  # coalesced: the latest wins
    assert threads == {threading.get_ident()}  # applied on the loop's thread, not the worker's


def test_skills_view_lists_the_load_report(manager) -> None:
    from repac_dashboard import SkillsView

    view = SkillsView(manager)
    assert "move_linear" in view.report.value and "loaded" in view.report.value
    view.choose.value = "grip"
    assert "Description of a primitive skill" in view.description.value


def test_task_panel_hold_unhold_and_stop(stage1) -> None:
    from repac_cell_mujoco.viewer import FrameClock

    from repac_dashboard import TaskPanel

    app, cell = stage1
    # paced to real time, as the dashboard's view paces it (unpaced, the tower is done in 0.2 s:
    # a test that clicks with a person's timing would race the robot)
    clock = FrameClock(fps=25.0, pace=1.0, now=cell.time)
    cell.on_cycle = lambda: clock.due(cell.time) and clock.keep_pace(cell.time)
    panel = TaskPanel(app, plans={"tower": LEGO / "products" / "tower.yaml"})
    assert panel.buttons["plan"].layout.display == "none"  # stage 1: no planner
    task = panel.run()
    time.sleep(0.2)
    panel.buttons["hold"].click()
    for _ in range(100):
        if str(task.status) == "held" and "held" in panel.status.value:  # the panel polls every 0.2 s
            break
        time.sleep(0.05)
    assert str(task.status) == "held" and "held" in panel.status.value
    done = panel.progress.value
    time.sleep(0.3)
    assert panel.progress.value == done  # nothing moves on while held
    panel.buttons["unhold"].click()
    time.sleep(0.05)
    assert str(task.status) == "running" and panel.progress.value < panel.progress.max  # the tower takes 23 s
    panel.buttons["stop"].click()
    assert str(panel.wait(30)) == "stopped"
    assert "stopped" in panel.status.value and "stopped on request" in panel.message.value
    assert any(e.to_state.value == "STOPPED" for e in panel.events)
    panel.buttons["reset"].click()
    assert panel.task is None and "idle" in panel.status.value
    panel.close()


def test_task_panel_reports_a_bad_edit_without_running(stage1) -> None:
    from repac_dashboard import TaskPanel

    app, _ = stage1
    panel = TaskPanel(app, plans={"hello": "name: x\nsteps:\n  - skill: move_joints\n    parameters: {joints: 3}\n"})
    panel.buttons["run"].click()
    assert panel.task is None and "PlanError" in panel.message.value
    panel.close()


def test_blackboard_and_kb_views_follow_changes(manager) -> None:
    from repac_core.blackboard import Blackboard

    from repac_dashboard import BlackboardView

    board = Blackboard()
    view = BlackboardView(board)
    threading.Thread(target=lambda: board.add("brick1", "brick", colour="red")).start()
    time.sleep(0.2)
    assert "brick1" in view.table.value and "1 objects" in view.summary.value
    view.object_id.value = "brick1"
    view.parameters.value = '{"colour": "blue"}'
    view.buttons["update"].click()
    assert board.get("brick1")["colour"] == "blue" and "blue" in view.table.value
    view.parameters.value = "not json"
    view.buttons["update"].click()
    assert "Error" in view.message.value and board.get("brick1")["colour"] == "blue"
    view.close()


@pytest.mark.parametrize("transport", ["widget", "iframe"])
def test_cell_view_keeps_mirroring_after_a_reset(stage1, transport) -> None:
    """``cell.reset()`` sends simulated time back to 0; the view's frame clock (and its pacing)
    starts again instead of waiting until the cell catches up with the time before the reset."""
    from repac_dashboard import CellView

    _, cell = stage1
    view = CellView(cell, fps=25.0, pace=0, transport=transport)
    assert (view.mirror.server is not None) == (transport == "iframe")
    assert view.url.startswith("http://127.0.0.1:") if transport == "iframe" else view.url == ""
    try:
        cell.run(cell.move_joints(cell.camera_clear, 1.0))
        before_reset, simulated = view.frames, cell.time
        assert before_reset >= 0.9 * 25.0 * simulated
        cell.reset()
        cell.run(cell.move_joints(cell.camera_clear, 1.0))
        assert view.frames - before_reset >= 0.9 * 25.0 * cell.time
    finally:
        view.close()


def test_the_widget_view_carries_the_scene_and_its_moves_without_a_server(stage1) -> None:
    """The default transport: no meshcat server; the window keeps the scene for views that connect, and
    the robot thread's transforms reach the widget coalesced (the browser side: test_browser.py)."""
    import re
    import threading

    import umsgpack
    from repac_core.errors import RepacError

    from repac_dashboard import CellView, MeshcatWidget

    _, cell = stage1
    BODY = re.compile(r"/meshcat/cell/[^/]+")  # a body's own transform (its geoms' offsets are below it)
    view = CellView(cell, fps=25.0, pace=0)
    batches: list[list[bytes]] = []
    arrived = threading.Condition()
    send = view.widget.send_commands

    def watched(packed: list[bytes]) -> None:  # what goes to the page, then on as before
        with arrived:
            batches.append(list(packed))
            arrived.notify_all()
        send(packed)

    view.widget.send_commands = watched
    try:
        assert isinstance(view.widget, MeshcatWidget) and view.mirror.server is None and view.url == ""
        assert "MeshCat" in view.widget._viewer_js[:2000]  # meshcat's viewer bundle rides with the widget
        scene = [umsgpack.unpackb(p) for p in view.window.scene()]
        bodies = {view.mirror._body_path(b) for b in view.mirror._moving}
        drawn = {c["path"].split("/")[3] for c in scene
                 if c["type"] == "set_object" and c["path"].startswith("/meshcat/cell/")}
        assert bodies <= drawn and len(bodies) > 10
        # a view connects: it gets the whole scene
        view.widget._message(view.widget, {"kind": "ready"}, [])
        assert view.widget.views == 1 and len(batches[-1]) == len(scene)
        before = view.window.commands
        cell.run(cell.move_joints(cell.camera_clear, 1.0))
        moves = view.window.commands - before
        final = {c["path"].split("/")[3]: c["matrix"][12:15] for c in map(umsgpack.unpackb, view.window.scene())
                 if c["type"] == "set_transform" and BODY.fullmatch(c["path"])}
        assert set(final) == bodies  # the last frame the mirror drew, as the window keeps it

        def page_is_at_the_final_poses() -> bool:
            last: dict[str, list[float]] = {}
            for batch in batches:
                for command in map(umsgpack.unpackb, batch):
                    if command["type"] == "set_transform" and BODY.fullmatch(command["path"]):
                        last[command["path"].split("/")[3]] = command["matrix"][12:15]
            return all(last.get(name) == xyz for name, xyz in final.items())

        with arrived:
            assert arrived.wait_for(page_is_at_the_final_poses, timeout=30)
        sent = sum(len(b) for b in batches[1:])
        assert moves > 25 * len(bodies) * 0.9 and sent < moves  # coalesced: the latest pose per body wins
        assert "MeshCat.Viewer" in view.static_html()
        with pytest.raises(RepacError, match="transport 'vnc'"):
            CellView(cell, transport="vnc")
    finally:
        view.close()

"""A mission sent to a stage-3 cell in another process: planned there (Fast Downward), run there,
its blackboard commits published, its report returned."""

from __future__ import annotations

import threading

import pytest
from repac_zenoh import RemoteError, connect

REFILL = {"name": "refill", "goal": "(forall (?s - slot) (slot-filled ?s))"}


def test_a_remote_mission_is_planned_run_and_reported(serve, symbolic):
    served = serve("cellA", args=symbolic)
    commits, progress, lines = [], [], []
    filled = threading.Event()
    with connect("cellA", connect=[served.endpoint], timeout=10, on_progress=progress.append) as cell:
        def on_commit(changes):
            commits.append(changes)
            if sum(1 for c in commits for change in c if change["id"].startswith("brick")) >= 4:
                filled.set()
        cell.subscribe_blackboard(on_commit)
        report = cell.run_mission(REFILL, on_event=lines.append, timeout=300)
        assert report.achieved, report.summary()
        assert "achieved after 1 attempt(s)" in report.summary()
        assert len(report.tasks) == 1 and lines and lines[0].startswith("attempt 1: planned 4 step(s)")
        assert [p.skill for p in progress if p.status == "done"] == ["pick_brick", "place_brick"] * 2
        board = {o["id"]: o["parameters"] for o in cell.blackboard()}
        assert board["brick_0"]["location"] == "slot_0" and board["brick_1"]["location"] == "slot_1"
        assert filled.wait(60), commits
        moved = [change for c in commits for change in c if change["id"] == "brick_0"]
        assert moved[-1]["after"]["parameters"]["location"] == "slot_0"
        assert moved[0]["before"]["parameters"]["location"] == "table"


def test_a_bad_mission_is_refused_with_the_planners_message(serve, symbolic):
    served = serve("cellB", args=symbolic)
    with connect("cellB", connect=[served.endpoint], timeout=10) as cell:
        before = cell.blackboard()
        with pytest.raises(RemoteError, match="goal"):
            cell.run_mission({"name": "odd", "goal": "(no-such-predicate table)"}, timeout=60)
        assert cell.blackboard() == before


def test_repac_remote_mission_prints_the_report(serve, symbolic, tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    served = serve("cellC", args=symbolic)
    mission = tmp_path / "refill.yaml"
    mission.write_text('goal: "(forall (?s - slot) (slot-filled ?s))"\n', encoding="utf-8")
    repac = str(Path(sys.executable).with_name("repac"))
    done = subprocess.run([repac, "remote", "cellC", "--connect", served.endpoint, "mission", str(mission)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "mission 'refill': achieved after 1 attempt(s)" in done.stdout
    assert "-- attempt 1: planned 4 step(s)" in done.stdout
    assert done.stdout.count("(place_brick) done") == 2


def test_an_unreachable_goal_exits_3_remotely_as_locally(serve, symbolic, tmp_path):
    """``repac remote CELL mission``: planning failed is exit 3, as ``repac mission`` on the cell."""
    import subprocess
    import sys
    from pathlib import Path

    served = serve("cellD", args=symbolic)
    mission = tmp_path / "never.yaml"
    mission.write_text('goal: "(and (slot-filled slot_0) (not (slot-filled slot_0)))"\n', encoding="utf-8")
    repac = str(Path(sys.executable).with_name("repac"))
    done = subprocess.run([repac, "remote", "cellD", "--connect", served.endpoint, "mission", str(mission)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 3, done.stdout + done.stderr
    assert "mission 'never': no plan" in done.stderr, done.stderr

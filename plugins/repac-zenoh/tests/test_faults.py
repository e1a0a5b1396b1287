"""kill -9 of a cell in the middle of a task: the client hears of it (liveliness), knows what was done;
the restarted process rejoins under the same name."""

from __future__ import annotations

import subprocess
import sys
import threading
from pathlib import Path

from repac_zenoh import connect

from repac_core import State
from repac_core.task import TaskStatus

REPAC = str(Path(sys.executable).with_name("repac"))
PLAN = {"name": "long", "steps": [{"id": "first", "skill": "log", "parameters": {"message": "x"}},
                                  {"id": "pause", "skill": "wait", "parameters": {"duration": 600}},
                                  {"id": "last", "skill": "log", "parameters": {"message": "y"}}]}


def test_a_killed_cell_is_reported_lost_with_the_steps_done_and_rejoins(serve):
    served = serve("cell1")
    lost, joined, waiting = threading.Event(), threading.Event(), threading.Event()
    with connect("cell1", connect=[served.endpoint], timeout=10) as client:
        client.on_liveliness(lambda alive: (joined if alive else lost).set())
        client.subscribe(lambda e: waiting.set() if (e.skill, e.to_state) == ("wait", State.EXECUTE) else None)
        task = client.submit(PLAN)
        assert waiting.wait(60)
        served.kill()
        assert lost.wait(30) and not client.alive
        task.wait(30)
        assert task.lost and task.status is TaskStatus.RUNNING
        assert task.done_steps == ["first"] and task.steps[task.current_step] == "pause"

        joined.clear()  # the token seen at connect time may have been reported to us meanwhile
        served.start()  # the same name on the same endpoint
        assert joined.wait(60) and client.alive
        again = client.run({"steps": [{"id": "a", "skill": "log", "parameters": {"message": "back"}}]}, timeout=60)
        assert again.status is TaskStatus.DONE and not again.lost


def test_repac_remote_run_says_which_steps_were_done_when_the_cell_dies(serve, tmp_path):
    served = serve("cell1")
    plan = tmp_path / "long.yaml"
    plan.write_text("name: long\nsteps:\n  - {id: first, skill: log, parameters: {message: x}}\n"
                    "  - {id: pause, skill: wait, parameters: {duration: 600}}\n", encoding="utf-8")
    remote = subprocess.Popen([REPAC, "remote", "cell1", "--connect", served.endpoint, "run", str(plan)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for line in remote.stdout:  # the CLI's own progress lines tell us where the plan is
            if "pause (wait) started" in line:
                break
        served.kill()
        out, err = remote.communicate(timeout=60)
    finally:
        if remote.poll() is None:
            remote.kill()
            remote.communicate()
    assert remote.returncode == 1  # the task did not end done (a failed task); stderr says lost
    assert "cell 'cell1' lost during task 1 (step 2/2 'pause'); steps done: first" in err


def test_sigterm_stops_the_running_task_and_withdraws_the_cell(serve):
    served = serve("cell1")
    gone, waiting = threading.Event(), threading.Event()
    with connect("cell1", connect=[served.endpoint], timeout=10) as client:
        client.subscribe(lambda e: waiting.set() if (e.skill, e.to_state) == ("wait", State.EXECUTE) else None)
        client.on_liveliness(lambda alive: None if alive else gone.set())
        client.submit(PLAN)
        assert waiting.wait(60)
        served.proc.terminate()
        assert served.proc.wait(60) == 0  # not stuck behind the 600 s wait
        assert gone.wait(30)
    assert "cell 'cell1' closed" in served.proc.stdout.read()

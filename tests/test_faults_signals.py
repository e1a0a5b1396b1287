"""Ctrl-C and SIGTERM on ``repac run`` (issue 11.4), in real processes: the running skill goes
STOPPING -> STOPPED through the state table, the task ends "stopped" and says why, and the
exit code is 130 (SIGINT) or 143 (SIGTERM); a second Ctrl-C aborts. Each test waits for the
step's "started" line (or a state change the process prints) before it sends a signal."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading

import pytest
from support import ROOT, stage3_config

PLANNING = ROOT / "tests" / "data" / "planning"
DRIVER = ROOT / "tests" / "drivers" / "repac_with_test_skills.py"


class Process:
    """A ``repac`` process whose stdout lines are collected as they come."""

    def __init__(self, *command: str, cwd, **more_env: str) -> None:
        env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONUNBUFFERED": "1", **more_env}
        self.popen = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                      cwd=cwd, env=env)
        self.lines: list[str] = []
        self.ended = False
        self._new = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.popen.stdout:
            with self._new:
                self.lines.append(line.rstrip("\n"))
                self._new.notify_all()
        with self._new:
            self.ended = True
            self._new.notify_all()

    def wait_for(self, text: str, timeout: float = 120) -> None:
        """Until a line of stdout holds ``text`` (the process's observable state)."""
        with self._new:
            self._new.wait_for(lambda: self.ended or any(text in line for line in self.lines), timeout)
            if not any(text in line for line in self.lines):
                self.popen.kill()
                raise AssertionError(f"no line with {text!r} in {self.lines}")

    def finish(self, timeout: float = 120) -> tuple[int, str, str]:
        """Exit code, stdout and stderr once the process has ended."""
        try:
            code = self.popen.wait(timeout)
            self._reader.join(timeout)
            err = self.popen.stderr.read()
        finally:
            self.popen.kill()
            self.popen.stdout.close()
            self.popen.stderr.close()
        return code, "\n".join(self.lines), err


@pytest.fixture
def plan(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text("name: long\nsteps:\n  - {id: hello, skill: log, parameters: {message: hi}}\n"
                    "  - {id: pause, skill: wait, parameters: {duration: 600}}\n"
                    "  - {id: never, skill: log, parameters: {message: never}}\n")
    return path


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_the_running_step_and_exits_128_plus_its_number(plan, tmp_path, signum, code):
    process = Process(sys.executable, "-m", "repac_core.cli", "run", str(plan), cwd=tmp_path)
    process.wait_for("[2/3] pause (wait) ...")
    process.popen.send_signal(signum)
    returncode, out, err = process.finish()
    name = signal.Signals(signum).name
    assert returncode == code, (out, err)
    assert "[2/3] pause (wait) stopped in" in out and "never" not in out
    assert f"repac run: {name}: stopping the running task" in err
    assert f"plan 'long' stopped: step 'pause' (skill 'wait') ended STOPPED: stopped on request ({name})" in err


def test_a_second_ctrl_c_aborts_a_stop_that_takes_long(tmp_path):
    plan = tmp_path / "slow.yaml"
    plan.write_text("name: slow\nsteps:\n  - {id: work, skill: slow_stop}\n")
    process = Process(sys.executable, str(DRIVER), "run", str(plan), cwd=tmp_path)
    process.wait_for("status slow_stop: STARTING -> EXECUTE")
    process.popen.send_signal(signal.SIGINT)
    process.wait_for("status slow_stop: EXECUTE -> STOPPING")
    process.popen.send_signal(signal.SIGINT)
    returncode, out, err = process.finish()
    assert returncode == 130, (out, err)
    assert "status slow_stop: STOPPING -> ABORTING" in out and "status slow_stop: ABORTING -> ABORTED" in out
    assert "repac run: SIGINT: stopping the running task; again to abort" in err
    assert "repac run: SIGINT: aborting the running task" in err
    assert "plan 'slow' failed: step 'work' (skill 'slow_stop') ended ABORTED: task aborted (SIGINT)" in err


def test_a_second_sigterm_aborts_too(tmp_path):
    plan = tmp_path / "slow.yaml"
    plan.write_text("name: slow\nsteps:\n  - {id: work, skill: slow_stop}\n")
    process = Process(sys.executable, str(DRIVER), "run", str(plan), cwd=tmp_path)
    process.wait_for("status slow_stop: STARTING -> EXECUTE")
    process.popen.send_signal(signal.SIGTERM)
    process.wait_for("status slow_stop: EXECUTE -> STOPPING")
    process.popen.send_signal(signal.SIGTERM)
    returncode, out, err = process.finish()
    assert returncode == 143, (out, err)
    assert "ended ABORTED: task aborted (SIGTERM)" in err


def test_ctrl_c_on_a_mission_stops_the_running_step_and_exits_130(tmp_path):
    config = stage3_config(tmp_path, tmp_path / "board.sqlite", PLANNING / "domain.pddl", PLANNING / "symbols.yaml",
                           'backend = "pyperplan"')
    mission = tmp_path / "refill.yaml"
    mission.write_text('name: refill\ngoal: "(forall (?s - slot) (slot-filled ?s))"\n')
    no_lego = {"REPAC_DISABLE_PLUGINS": "skills_lego,skills_vision"}
    seeded = subprocess.run([sys.executable, str(DRIVER), "seed", str(config)], cwd=tmp_path, capture_output=True,
                            text=True, env={**os.environ, **no_lego}, timeout=300)
    assert seeded.returncode == 0, seeded.stderr
    process = Process(sys.executable, str(DRIVER), "mission", str(mission), "--config", str(config), cwd=tmp_path,
                      **no_lego)
    process.wait_for("status pick_brick: STARTING -> EXECUTE")
    process.popen.send_signal(signal.SIGINT)
    returncode, out, err = process.finish()
    assert returncode == 130, (out, err)
    assert "status pick_brick: EXECUTE -> STOPPING" in out and "status pick_brick: STOPPING -> STOPPED" in out
    assert "repac mission: SIGINT: stopping the running task" in err
    assert "mission 'refill': NOT achieved after 1 attempt(s)" in out and "; stopped" in out

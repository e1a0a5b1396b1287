"""Ctrl-C and SIGTERM on ``repac demo`` (issue 11.4), in a real process: the running plan is
stopped through the state table, no further product starts, and the exit code is 130 / 143.
The demo runs paced to real time (``--pace 1``) and the signal is sent once the first brick's
line is printed (the process's observable state): the product's task is then placing its next
brick for seconds, however busy the machine is (unpaced, the rest of stage 1 takes well under
a second of wall time and a slow signal could miss it)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading

import pytest


def _demo(tmp_path, signum: int) -> tuple[int, str, str]:
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONUNBUFFERED": "1"}
    argv = [sys.executable, "-m", "repac_core.cli", "demo", "--stage", "1", "--pace", "1"]
    popen = subprocess.Popen(argv, cwd=tmp_path,
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: list[str] = []
    first_brick = threading.Event()

    def read() -> None:
        for line in popen.stdout:
            lines.append(line)
            if "brick 1/" in line and "placed" in line:
                first_brick.set()
        first_brick.set()  # the output ended: the test then fails on what it finds

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert first_brick.wait(300), "the demo printed no placed brick"
        popen.send_signal(signum)
        code = popen.wait(300)
        reader.join(60)
        return code, "".join(lines), popen.stderr.read()
    finally:
        popen.kill()
        popen.stdout.close()
        popen.stderr.close()


@pytest.mark.parametrize("signum, expected", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_the_demo_through_the_state_table(tmp_path, signum, expected):
    code, out, err = _demo(tmp_path, signum)
    name = signal.Signals(signum).name
    assert code == expected, (out, err)
    assert f"repac demo: {name}: " in err
    # normally the product's task is stopped mid-brick; on a stalled machine the signal may land
    # between two products, and then the next one is refused
    assert ("stopped on request" in err and "(skill" in out) or f"interrupted by {name}" in err, (out, err)
    assert "pyramid: brick 4/4" not in out and "bricks within" not in out, "the demo ran on after the signal"

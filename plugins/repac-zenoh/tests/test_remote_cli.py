"""``repac remote CELL ...`` as a user types it, against a served cell process."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from repac_zenoh import connect

REPAC = str(Path(sys.executable).with_name("repac"))


def remote(cell, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([REPAC, "remote", cell.name, "--connect", cell.endpoint, *args],
                          capture_output=True, text=True, timeout=120)


def test_run_status_skills_and_command_errors(cell, tmp_path):
    plan = tmp_path / "greet.yaml"
    plan.write_text("steps:\n  - {id: a, skill: log, parameters: {message: hi}}\n", encoding="utf-8")
    ran = remote(cell, "run", str(plan))
    assert ran.returncode == 0, ran.stderr
    assert "[cell1] [1/1] a (log) done" in ran.stdout and "plan 'greet' done on cell 'cell1'" in ran.stdout
    status = remote(cell, "status")
    assert "done     greet" in status.stdout
    assert "log" in remote(cell, "skills").stdout
    refused = remote(cell, "hold", "4242")
    assert refused.returncode == 2 and "field 'task': no task 4242 on cell 'cell1'" in refused.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("steps:\n  - {id: a, skill: fly}\n", encoding="utf-8")
    checked = remote(cell, "run", str(bad))
    assert checked.returncode == 2 and f"{bad}" in checked.stderr and "unknown skill 'fly'" in checked.stderr


def test_a_missing_cell_is_named(cell):
    missing = subprocess.run([REPAC, "remote", "nobody", "--connect", cell.endpoint, "--timeout", "1", "status"],
                             capture_output=True, text=True, timeout=120)
    assert missing.returncode == 2 and "no repac cell 'nobody' answered within 1 s" in missing.stderr


def test_status_follow_prints_events_as_they_come(cell):
    follow = subprocess.Popen([REPAC, "remote", cell.name, "--connect", cell.endpoint, "status", "--follow"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for line in follow.stdout:
            if line.startswith("following cell 'cell1'"):
                break
        with connect(cell.name, connect=[cell.endpoint], timeout=10) as client:
            client.run({"name": "watched", "steps": [{"id": "z", "skill": "log", "parameters": {"message": "m"}}]},
                       timeout=60)
        seen = []
        for line in follow.stdout:
            seen.append(line)
            text = "".join(seen)  # status events and progress come on two subscriptions, in any order
            if "log: RESETTING -> IDLE" in text and "z (log) done" in text:
                break
    finally:
        follow.terminate()
        follow.communicate(timeout=60)
    assert any("log: STARTING -> EXECUTE" in line for line in seen), seen
    assert any("z (log) started" in line for line in seen), seen

"""``repac remote CELL ...`` as a user types it, against a served cell process."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest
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


def test_a_missing_plan_or_mission_file_is_named_before_any_connection(tmp_path):
    """Nothing listens on the default endpoint here: the file is refused first, at once."""
    for action, kind in (("run", "plan"), ("mission", "mission")):
        done = subprocess.run([REPAC, "remote", "cell1", action, "pilar.yaml"], cwd=tmp_path,
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 2, done.stderr
        assert f"{kind} file pilar.yaml: cannot read it (No such file or directory)" in done.stderr, done.stderr
        assert "invalid action plan" not in done.stderr
    (tmp_path / "list.yaml").write_text("- a\n", encoding="utf-8")
    done = subprocess.run([REPAC, "remote", "cell1", "mission", "list.yaml"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "mission file list.yaml: must hold a mapping (name, goal)" in done.stderr


@pytest.mark.parametrize(("argv", "message"), [
    (["serve", "--listen", "tcp/127.0.0.1"], "--listen 'tcp/127.0.0.1': expected HOST:PORT after the protocol"),
    (["serve", "--listen", "127.0.0.1:7447"], "--listen '127.0.0.1:7447': expected PROTOCOL/ADDRESS"),
    (["remote", "cell1", "--connect", "tcp/127.0.0.1", "status"],
     "--connect 'tcp/127.0.0.1': expected HOST:PORT after the protocol"),
    (["remote", "cell1", "--connect", "tcp/127.0.0.1:99999", "status"], "port 99999 is not 0 to 65535"),
    (["remote", "cell1", "--connect", "tpc/127.0.0.1:7447", "status"], "unknown protocol 'tpc'"),
])
def test_a_malformed_endpoint_is_refused_at_once_naming_the_option(tmp_path, argv, message):
    done = subprocess.run([REPAC, *argv], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert "Timeout" not in done.stderr and "serving on" not in done.stdout


def test_serving_on_a_port_in_use_says_so(tmp_path):
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        endpoint = f"tcp/127.0.0.1:{holder.getsockname()[1]}"
        done = subprocess.run([REPAC, "serve", "--listen", endpoint], cwd=tmp_path, capture_output=True, text=True,
                              timeout=120)
    assert done.returncode == 2, done.stderr
    assert f"cannot listen on {endpoint}: the port is already in use" in done.stderr, done.stderr
    assert "credentials" not in done.stderr and "serving on" not in done.stdout


def test_repac_zenoh_endpoint_replaces_the_default_endpoint(cell):
    """``$REPAC_ZENOH_ENDPOINT``: the cell's own port for every command, no --connect (the tutorial's way)."""
    import os

    env = {**os.environ, "REPAC_ZENOH_ENDPOINT": cell.endpoint}
    status = subprocess.run([REPAC, "remote", cell.name, "skills"], capture_output=True, text=True, timeout=120,
                            env=env)
    assert status.returncode == 0 and "log" in status.stdout, status.stderr
    env["REPAC_ZENOH_ENDPOINT"] = "tcp/127.0.0.1"
    bad = subprocess.run([REPAC, "remote", cell.name, "skills"], capture_output=True, text=True, timeout=120, env=env)
    assert bad.returncode == 2 and "REPAC_ZENOH_ENDPOINT 'tcp/127.0.0.1': expected HOST:PORT" in bad.stderr

"""``repac demo --cells 2`` in real processes: two served LEGO cells (MuJoCo each, zenoh on
loopback), one refill mission planned over both by Fast Downward, judged in both simulations;
the cell processes end with the demo, on success and on Ctrl-C / SIGTERM."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading

import pytest

pytest.importorskip("repac_zenoh")

ARGV = [sys.executable, "-m", "repac_core.cli", "demo", "--cells", "2", "--refill", "2"]
ENV = {**os.environ, "MUJOCO_GL": "egl", "PYTHONUNBUFFERED": "1"}


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def _pids(output: str) -> list[int]:
    started = next(line for line in output.splitlines() if "started cell1" in line)
    return [int(p) for p in re.findall(r"pid (\d+)", started)]


def test_two_cells_refill_both_storages_in_one_mission(tmp_path):
    done = subprocess.run(ARGV, cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=900)
    out = done.stdout
    assert done.returncode == 0, out + done.stderr
    assert "8 step(s) planned by fast_downward" in out
    assert "mission achieved on 2 cell(s)" in out
    assert out.count("8/8 slots hold one brick of their type") == 2  # judged in each cell's own simulation
    assert re.search(r"\(pick_brick cell1\.\S+ cell1\.table cell1\.gripper\) on cell1", out)
    assert re.search(r"\(place_brick cell2\.\S+ cell2\.storage_\S+ cell2\.gripper\) on cell2", out)
    concurrent, sequential, ratio = map(float, re.search(
        r"makespan: ([\d.]+) s simulated on 2 cells side by side; .*: ([\d.]+) s; ratio ([\d.]+)", out).groups())
    assert concurrent < sequential and ratio == pytest.approx(concurrent / sequential, abs=0.01)
    assert "cells: PASS" in out
    assert all(_gone(pid) for pid in _pids(out))
    folder = re.search(r"files in (\S+)\)", out).group(1)
    assert f"files in {folder} removed" in out and not os.path.exists(folder)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_demo_stops_every_cell_process(tmp_path, signum):
    popen = subprocess.Popen(ARGV, cwd=tmp_path, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    lines: list[str] = []
    started = threading.Event()

    def read() -> None:
        for line in popen.stdout:
            lines.append(line)
            if "started cell1" in line:
                started.set()
        started.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    pids: list[int] = []
    try:
        assert started.wait(300), "".join(lines)
        pids = _pids("".join(lines))
        for pid in pids:  # frozen: the demo is certainly still waiting for them when the signal comes
            os.kill(pid, signal.SIGSTOP)
        popen.send_signal(signum)
        code = popen.wait(300)
        reader.join(60)
    finally:
        if popen.poll() is None:
            popen.kill()
            popen.wait(60)
        for pid in pids:
            if not _gone(pid):
                os.kill(pid, signal.SIGKILL)
    err = popen.stderr.read()
    popen.stdout.close()
    popen.stderr.close()
    assert code == 128 + signum, "".join(lines) + err
    assert f"{signal.Signals(signum).name}: every cell process stopped" in err
    assert all(_gone(pid) for pid in pids)
    folder = re.search(r"files in (\S+)\)", "".join(lines)).group(1)
    assert not os.path.exists(folder), folder


@pytest.mark.parametrize(("option", "message"), [
    ("refill=99", "refill=99: between 1 and 8 (the storage has 8 slots)"),
    ("refill=two", "refill='two': expected a whole number"),
    ("colour=red", "--prepare-option colour: unknown (options: seed, refill, data_dir)"),
])
def test_a_bad_refill_cell_option_is_refused_before_the_cell_serves(tmp_path, option, message):
    from repac_app_lego.served_cell import cell_config

    (tmp_path / "repac.toml").write_text(cell_config("cell1", tmp_path), encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "repac_core", "serve", "--config", str(tmp_path / "repac.toml"),
                           "--listen", "tcp/127.0.0.1:0", "--prepare", "repac_app_lego.served_cell:prepare",
                           "--prepare-option", option], cwd=tmp_path, env=ENV, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode != 0 and message in done.stderr, done.stderr
    assert "serving on" not in done.stdout


@pytest.mark.parametrize(("argv", "message"), [
    (["--cells", "2", "--refill", "99"], "repac demo: --refill 99: between 1 and 8 (the storage has 8 slots)"),
    (["--cells", "1", "--refill", "0"], "repac demo: --refill 0: between 1 and 8"),
    (["--refill", "3"], "repac demo: --refill needs --cells"),
    (["--keep"], "repac demo: --keep needs --cells"),
])
def test_the_demos_own_options_are_checked_before_any_cell_starts(tmp_path, argv, message):
    done = subprocess.run([*ARGV[:4], *argv], cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2 and done.stderr.strip().startswith(message), done.stdout + done.stderr
    assert "starting" not in done.stdout and "ready" not in done.stdout


def test_a_cell_that_dies_at_start_shows_its_own_error(tmp_path):
    """A cell process that ends before serving (here: its prepare function refuses refill=99) is
    reported with its own error output, not as a session timeout and never as ready."""
    from repac_core.errors import RepacError

    from repac_app_lego.cells_demo import served_cells

    with pytest.raises(RepacError) as caught, served_cells(1, 0, 99, tmp_path):
        pytest.fail("a cell that could not prepare was reported serving")
    text = str(caught.value)
    assert "cell 'cell1' ended with exit 2 before serving" in text, text
    assert "--prepare-option refill=99: between 1 and 8 (the storage has 8 slots)" in text, text

"""Real ``repac serve`` processes on loopback, one free port each, and clients of them."""

from __future__ import annotations

import os
import selectors
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

REPAC = str(Path(sys.executable).with_name("repac"))
SYMBOLIC = [sys.executable, str(Path(__file__).with_name("symbolic_cell.py")), "{port}", "{name}",
            "{folder}/board.sqlite"]
START_TIMEOUT = 120.0  # a busy 2-core machine loads every plugin slowly


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class Served:
    """One ``repac serve`` process; ``endpoint`` is where it listens."""

    def __init__(self, folder: Path, name: str, config: str, *extra: str, port: int | None = None,
                 args: list[str] | None = None) -> None:
        self.folder, self.name = folder, name
        self.port = port or free_port()
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        if args is not None:  # another serving program (a cell script of these tests)
            self.args = [arg.format(port=self.port, name=name, folder=folder) for arg in args]
        else:
            (folder / "repac.toml").write_text(config, encoding="utf-8")
            self.args = [REPAC, "serve", "--config", str(folder / "repac.toml"), "--name", name, *extra]
            if "--zenoh-config" not in extra:
                self.args += ["--listen", self.endpoint]
        self.start()

    def start(self) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(self.args, cwd=self.folder, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True, env=env)
        self.output = self._wait_for("serving on")

    def _wait_for(self, text: str) -> str:
        """Read the process's output until ``text`` (bounded): the cell's own word that it is up."""
        seen, deadline = [], time.monotonic() + START_TIMEOUT
        with selectors.DefaultSelector() as selector:
            selector.register(self.proc.stdout, selectors.EVENT_READ)
            while time.monotonic() < deadline:
                if not selector.select(deadline - time.monotonic()):
                    break
                line = self.proc.stdout.readline()
                if not line:
                    break
                seen.append(line)
                if text in line:
                    return "".join(seen)
        self.stop()
        raise AssertionError(f"repac serve did not say {text!r}:\n{''.join(seen)}")

    def kill(self) -> None:
        """kill -9: no goodbye, the liveliness token vanishes with the process's links."""
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(30)
        self.proc.stdout.close()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(30)
        if not self.proc.stdout.closed:
            self.proc.stdout.close()


STAGE1 = '[application]\nname = "basic"\n'
STAGE2 = '[application]\nname = "basic"\nstage = 2\n[components.blackboard]\npath = "board.sqlite"\n'


@pytest.fixture(scope="module")
def cell(tmp_path_factory) -> Iterator[Served]:
    """A stage-2 cell (blackboard with one object) with the basic skills, shared by a module's tests."""
    from repac_core.blackboard import Blackboard

    folder = tmp_path_factory.mktemp("cell")
    board = Blackboard.open(folder / "board.sqlite")
    board.add("brick1", "brick", color="red", pose=[0.1, 0.2, 0.0])
    board.close()
    served = Served(folder, "cell1", STAGE2)
    yield served
    served.stop()


@pytest.fixture
def client(cell):
    from repac_zenoh import connect

    remote = connect(cell.name, connect=[cell.endpoint], timeout=10)
    yield remote
    remote.close()


@pytest.fixture
def symbolic() -> list[str]:
    """The command line of a stage-3 cell with no robot (``symbolic_cell.py``), for ``serve(args=...)``."""
    return SYMBOLIC


@pytest.fixture
def port() -> int:
    """A free TCP port on loopback."""
    return free_port()


@pytest.fixture
def serve(tmp_path) -> Iterator:
    """``serve(name, config, *extra, port=None)``: start a cell process; all are stopped at the end."""
    started: list[Served] = []

    def start(name: str, config: str = STAGE1, *extra: str, port: int | None = None,
              folder: Path | None = None, args: list[str] | None = None) -> Served:
        where = folder or tmp_path / f"{name}-{len(started)}"
        where.mkdir(exist_ok=True)
        served = Served(where, name, config, *extra, port=port, args=args)
        started.append(served)
        return served
    yield start
    for served in started:
        served.stop()

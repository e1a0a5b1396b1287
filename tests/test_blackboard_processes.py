"""The blackboard across real processes: one writer per file (the next gets an error naming
the holder's pid, and no lock outlives a ``kill -9``), kills that land inside a transaction
(confirmed by the child, not guessed by a timer), and ``repac board check`` / ``backup``."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import textwrap

import pytest

from repac_core.blackboard import Blackboard
from repac_core.blackboard_store import remove_board
from repac_core.board_cli import check_line
from repac_core.errors import BoardInUseError
from repac_core.object_binding import make_blackboard_service

pytestmark = pytest.mark.timeout(300)

_HOLDER = textwrap.dedent("""
    import sys
    from repac_core.blackboard import Blackboard
    board = Blackboard.open(sys.argv[1])
    if "counter" not in board:
        board.add("counter", "counter", value=0)
    print("holding", flush=True)
    sys.stdin.readline()  # until the test says so, or kills it
    board.update("counter", value=board.get("counter")["value"] + 1)
    board.close()
    print("closed", flush=True)
""")


def _python(script: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", script, *args], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _expect(child: subprocess.Popen, line: str) -> None:
    got = child.stdout.readline().strip()
    if got != line:
        child.kill()
        raise AssertionError(f"child said {got!r}, not {line!r}; stderr: {child.communicate(timeout=30)[1]}")


def _end(child: subprocess.Popen) -> None:
    child.communicate(timeout=60)


def _repac(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "repac_core.cli", *args], capture_output=True, text=True,
                          timeout=240)


def test_a_second_writer_gets_an_error_naming_the_file_and_the_holders_pid(tmp_path):
    path = tmp_path / "state.sqlite"
    holder = _python(_HOLDER, str(path))
    _expect(holder, "holding")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    message = rf"{path}: the blackboard is in use by process {holder.pid}; one writer per file"
    with pytest.raises(BoardInUseError, match=message) as caught:
        Blackboard.open(path)
    assert caught.value.pid == holder.pid
    with pytest.raises(BoardInUseError, match=message):  # through the core's blackboard component
        make_blackboard_service({"path": str(path)})
    with pytest.raises(BoardInUseError, match=message):  # nor a fresh start under its feet
        remove_board(path)
    with pytest.raises(BoardInUseError, match=message):
        Blackboard().save(path)
    assert Blackboard.load(path).get("counter")["value"] == 0, "a snapshot reads beside the writer"
    assert hashlib.sha256(path.read_bytes()).hexdigest() == digest
    holder.stdin.write("go\n")
    holder.stdin.flush()
    _expect(holder, "closed")
    _end(holder)
    board = Blackboard.open(path)  # free again once the holder closed
    assert board.get("counter")["value"] == 1
    with pytest.raises(BoardInUseError, match=rf"in use by process {os.getpid()}"):
        Blackboard.open(path)  # a second board of this process is refused too
    board.close()


def test_a_lock_never_outlives_a_killed_writer(tmp_path):
    path = tmp_path / "state.sqlite"
    holder = _python(_HOLDER, str(path))
    _expect(holder, "holding")
    assert check_line(path)[1].endswith(f"written now by process {holder.pid}")
    os.kill(holder.pid, signal.SIGKILL)
    _end(holder)
    board = Blackboard.open(path)  # at once: the OS dropped the dead process's lock
    assert board.get("counter")["value"] == 0
    board.close()
    assert "written now" not in check_line(path)[1]


_COUNTER = textwrap.dedent("""
    import sys
    from repac_core.blackboard import Blackboard
    from repac_core.errors import BoardInUseError
    print("started", flush=True)
    sys.stdin.readline()  # both start counting at once
    try:
        board = Blackboard.open(sys.argv[1])
    except BoardInUseError as error:
        print(f"refused: {error.pid}", flush=True)
        sys.exit(3)
    for _ in range(500):
        board.update("counter", value=board.get("counter")["value"] + 1)
    board.close()
    print("done", flush=True)
""")


def test_two_processes_counting_on_one_file_never_lose_an_update(tmp_path):
    path = tmp_path / "state.sqlite"
    board = Blackboard.open(path)
    board.add("counter", "counter", value=0)
    board.close()
    children = [_python(_COUNTER, str(path)) for _ in range(2)]
    for child in children:
        _expect(child, "started")
    for child in children:
        child.stdin.write("go\n")
        child.stdin.flush()
    said = [child.stdout.readline().strip() for child in children]
    for child in children:
        _end(child)
    done = said.count("done")
    refused = [int(s.split()[1]) for s in said if s.startswith("refused")]
    assert done + len(refused) == 2, said
    assert all(pid in (c.pid for c in children) for pid in refused), "the refusal names the other child"
    assert Blackboard.load(path).get("counter")["value"] == 500 * done, "every committed update is there"


_KILLED = textwrap.dedent("""
    import sqlite3, sys
    from repac_core.blackboard import Blackboard
    path, mode, count, pause, nth = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], int(sys.argv[5])
    armed, seen = [False], [0]

    def trace(sql):  # SQLite calls it as each statement starts
        if armed[0] and sql.startswith(pause):
            seen[0] += 1
            if seen[0] == nth:
                print("inside", flush=True)
                sys.stdin.readline()  # held inside the SQLite transaction until killed

    real_connect = sqlite3.connect

    def connect(*args, **kwargs):
        db = real_connect(*args, **kwargs)
        db.set_trace_callback(trace)
        return db

    sqlite3.connect = connect
    board = Blackboard.open(path) if mode == "write-through" else Blackboard()
    with board.transaction() as tx:
        for i in range(count):
            tx.add(f"brick{i}", "brick", generation=0, pose=[i, 0.0, 0.0, 1, 0, 0, 0], note="x" * 200)
    for generation in (1, 2):
        armed[0] = generation == 2
        if generation == 2:
            print("saved 1", flush=True)
        with board.transaction() as tx:
            for i in range(count):
                tx.update(f"brick{i}", generation=generation)
        if mode == "save":
            board.save(path)
    print("not killed", flush=True)
""")

KILL_POINTS = [("save", "DELETE FROM objects", 1), ("save", "INSERT INTO objects", 4000),
               ("save", "COMMIT", 1), ("write-through", "UPDATE objects", 4000),
               ("write-through", "COMMIT", 1)]


@pytest.mark.parametrize("mode, pause, nth", KILL_POINTS, ids=[f"{m}-{p.split()[0]}" for m, p, _ in KILL_POINTS])
def test_kill_9_inside_a_transaction_leaves_the_last_committed_blackboard(tmp_path, mode, pause, nth):
    path, count = tmp_path / "state.sqlite", 8000
    child = _python(_KILLED, str(path), mode, str(count), pause, str(nth))
    _expect(child, "saved 1")
    _expect(child, "inside")  # the child is inside the SQLite transaction now, and stays there
    os.kill(child.pid, signal.SIGKILL)
    _end(child)
    board = Blackboard.load(path)
    assert len(board) == count, "a complete board, not a partial one"
    assert {o["generation"] for o in board} == {1}, "exactly the last committed generation"
    assert check_line(path)[0]
    Blackboard.open(path).close()  # and writable at once


def test_repac_board_check_says_ok_or_bad_in_one_line(tmp_path):
    path = tmp_path / "state.sqlite"
    board = Blackboard.open(path)
    board.add("brick1", "brick", pose=[0, 0, 0])
    board.close()
    result = _repac("board", "check", str(path))
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f"{path}: ok: repac blackboard schema 2, 1 object(s), {path.stat().st_size:,} bytes"
    notes = tmp_path / "notes.sqlite"
    notes.write_text("not a board")
    result = _repac("board", "check", str(notes))
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.strip() == f"{notes}: bad: not an SQLite file"


def test_repac_board_backup_includes_what_the_wal_holds(tmp_path):
    path, dest = tmp_path / "state.sqlite", tmp_path / "backup.sqlite"
    board = Blackboard.open(path)
    for i in range(50):
        board.add(f"brick{i}", "brick", index=i)
    assert (tmp_path / "state.sqlite-wal").stat().st_size > 0, "the writes are in the WAL, not checkpointed"
    main_only = tmp_path / "main-only.sqlite"
    main_only.write_bytes(path.read_bytes())
    assert len(Blackboard.load(main_only)) < 50, "a copy of the main file alone misses them"
    result = _repac("board", "backup", str(path), str(dest))  # beside the writer, which stays open
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f"{path}: backed up to {dest}: 50 object(s), schema 2"
    assert Blackboard.load(dest).to_json() == board.to_json()
    board.update("brick0", index=-1)
    result = _repac("board", "backup", str(path), str(dest))
    assert result.returncode == 2 and f"{dest}: already exists; a backup never replaces a file" in result.stderr
    assert Blackboard.load(dest).get("brick0")["index"] == 0, "the first backup is untouched"
    board.close()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == [], "no partial file left"


@pytest.mark.parametrize("fresh", [False, True], ids=["continue", "fresh"])
def test_a_second_demo_on_a_state_in_use_is_refused_and_moves_nothing(tmp_path, fresh):
    state = tmp_path / "state.sqlite"
    board = Blackboard.open(state)  # the first run's board, still open
    board.add("marker", "note", text="the first run's")
    digest = hashlib.sha256(state.read_bytes()).hexdigest()
    result = _repac("demo", "--stage", "2", "--state", str(state), *(["--fresh"] if fresh else []))
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert f"{state}: the blackboard is in use by process {os.getpid()}" in result.stderr
    assert "Traceback" not in result.stderr
    assert hashlib.sha256(state.read_bytes()).hexdigest() == digest and state.exists()
    board.update("marker", text="still writing")
    assert Blackboard.load(state).get("marker")["text"] == "still writing"
    board.close()

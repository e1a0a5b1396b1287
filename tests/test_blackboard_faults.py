"""The blackboard under refusal and hostile files: every refused transaction leaves the
board usable at once (in memory and on a real SQLite file), and a file that is not a
sound repac blackboard gets one message naming it and keeps its bytes."""

from __future__ import annotations

import hashlib
import random
import sqlite3
import threading

import numpy as np
import pytest

from repac_core.blackboard import Blackboard
from repac_core.blackboard_store import read_board, row_crc
from repac_core.board_cli import check_line
from repac_core.errors import BlackboardError, BoardFileError, UnknownObjectError

pytestmark = pytest.mark.timeout(60)


def _seed(board: Blackboard) -> None:
    with board.transaction() as tx:
        tx.add("brick1", "brick", brick_type="2x2", pose=[0.1, 0.2, 0.0, 1, 0, 0, 0])
        tx.add("brick2", "brick", brick_type="2x4", pose=[0.3, 0.2, 0.0, 1, 0, 0, 0])
        tx.add("slot1", "location", holds=None)


@pytest.fixture(params=["memory", "file"])
def board(request, tmp_path):
    board = Blackboard() if request.param == "memory" else Blackboard.open(tmp_path / "state.sqlite")
    _seed(board)
    yield board
    board.close()


def _not_json(board):
    with board.transaction() as tx:
        tx.update("brick1", assembled=True)
        tx.update("brick2", pose=np.zeros(7))  # a numpy array is not JSON data


def _duplicate_id(board):
    with board.transaction() as tx:
        tx.update("brick1", assembled=True)
        tx.add("brick2", "brick")


def _unknown_object(board):
    with board.transaction() as tx:
        tx.update("brick1", assembled=True)
        tx.remove("brick9")


def _exception_in_the_block(board):
    with board.transaction() as tx:
        tx.update("brick1", assembled=True)
        raise RuntimeError("the skill gave up half-way")


def _interrupt_in_the_block(board):
    with board.transaction() as tx:
        tx.remove("brick1")
        raise KeyboardInterrupt


REFUSALS = [(_not_json, BlackboardError, "parameters must be JSON data: ndarray"),
            (_duplicate_id, BlackboardError, "'brick2' is already on the blackboard"),
            (_unknown_object, UnknownObjectError, "unknown object 'brick9'"),
            (_exception_in_the_block, RuntimeError, "half-way"),
            (_interrupt_in_the_block, KeyboardInterrupt, None)]


def _in_another_thread(function):
    """Run ``function`` on another thread; fail (not hang) if it does not finish."""
    result, thread = [], threading.Thread(target=lambda: result.append(function()), daemon=True)
    thread.start()
    thread.join(timeout=10)
    assert not thread.is_alive(), "the board is still locked: a query from another thread hangs"
    return result[0]


def _usable_at_once(board: Blackboard, before: str) -> None:
    assert board.to_json() == before, "the refused transaction changed something"
    assert [o.id for o in _in_another_thread(lambda: board.query("brick"))] == ["brick1", "brick2"]
    _in_another_thread(lambda: board.update("slot1", holds="brick1"))  # a writer on another thread
    with board.transaction() as tx:  # and a second transaction on this one
        tx.update("brick1", assembled=True)
    assert board.get("brick1")["assembled"] is True and board.get("slot1")["holds"] == "brick1"
    if board.path is not None:
        on_disk = Blackboard.load(board.path)
        assert on_disk.to_json() == board.to_json(), "memory and file disagree"


@pytest.mark.parametrize("refuse, error, message", REFUSALS, ids=[r[0].__name__[1:] for r in REFUSALS])
def test_a_refused_transaction_leaves_the_board_usable_at_once(board, refuse, error, message):
    heard = []
    board.subscribe(heard.append)
    before = board.to_json()
    with pytest.raises(error, match=message):
        refuse(board)
    assert heard == []
    _usable_at_once(board, before)
    assert len(heard) == 2, "the later commits were heard, the refused one was not"


def test_a_write_refused_by_sqlite_as_locked_leaves_the_board_usable(tmp_path):
    path = tmp_path / "state.sqlite"
    board = Blackboard.open(path, busy_timeout=0.05)
    _seed(board)
    before = board.to_json()
    outsider = sqlite3.connect(path, isolation_level=None)
    outsider.execute("BEGIN IMMEDIATE")  # an outside tool holds SQLite's write lock
    try:
        with pytest.raises(BlackboardError, match=r"state.sqlite: write failed, nothing changed \(database is locked\)"):
            board.update("brick1", assembled=True)
    finally:
        outsider.execute("ROLLBACK")
        outsider.close()
    _usable_at_once(board, before)
    board.close()


def test_a_duplicate_row_written_behind_the_boards_back_is_refused_not_lost(tmp_path):
    path = tmp_path / "state.sqlite"
    board = Blackboard.open(path)
    _seed(board)
    before = board.to_json()
    with sqlite3.connect(path) as outsider:  # bypasses the board (and its lock): only a raw tool can
        outsider.execute("INSERT INTO objects VALUES ('brick3', 'brick', '{}', 99, ?)",
                         (row_crc("brick3", "brick", "{}", 99),))
    outsider.close()
    with pytest.raises(BlackboardError, match=r"write failed, nothing changed \(UNIQUE constraint failed"):
        with board.transaction() as tx:
            tx.update("brick1", assembled=True)
            tx.add("brick3", "brick", brick_type="2x2")
    assert board.to_json() == before
    assert Blackboard.load(path).get("brick3").parameters == {}, "the outside row is kept"
    assert Blackboard.load(path).get("brick1").get("assembled") is None, "nothing of the refused one"
    board.remove("slot1")  # the board goes on
    assert "slot1" not in Blackboard.load(path)
    board.close()


def test_a_subscriber_that_raises_does_not_undo_the_commit_nor_lock_the_board(board):
    def angry(changes):
        raise ValueError("subscriber broke")

    unsubscribe = board.subscribe(angry)
    with pytest.raises(ValueError, match="subscriber broke"):
        board.update("brick1", assembled=True)
    assert _in_another_thread(lambda: board.get("brick1"))["assembled"] is True
    unsubscribe()
    seen = []
    board.subscribe(lambda changes: seen.append(len(board.query("brick"))))  # a subscriber may read the board
    _in_another_thread(lambda: board.update("brick2", assembled=True))
    assert board.get("brick2")["assembled"] is True and seen == [2]


def test_a_subscriber_may_write_to_the_board(board):
    board.subscribe(lambda changes: board.update("slot1", holds=changes[0].id) if changes[0].id != "slot1" else None)
    board.update("brick1", assembled=True)
    assert board.get("slot1")["holds"] == "brick1"


# -- files that are not repac blackboards ------------------------------------------------------

def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _good_board(path, count=40):
    board = Blackboard.open(path)
    with board.transaction() as tx:
        for i in range(count):
            tx.add(f"brick{i}", "brick", brick_type="2x2" if i % 2 else "2x4",
                   pose=[i * 0.01, 0.2, 0.0, 1, 0, 0, 0], colour="red", assembled=i % 3 == 0)
    snapshot = board.to_json()
    board.close()  # checkpointed: the whole board is in the main file
    return snapshot


def _foreign_db(path):
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE invoices (id INTEGER, total REAL)")
        db.execute("INSERT INTO invoices VALUES (1, 9.5)")
    db.close()


def _foreign_wal_db(path):
    db = sqlite3.connect(path, isolation_level=None)
    db.execute("PRAGMA journal_mode=WAL")
    db.execute("CREATE TABLE notes (text TEXT)")
    db.close()


def _no_tables(path):
    db = sqlite3.connect(path, isolation_level=None)
    db.execute("PRAGMA user_version = 7")  # a valid SQLite file with a header and no table
    db.close()


def _emptied(path):
    _good_board(path)
    path.write_bytes(b"")


def _newer_schema(path):
    _good_board(path)
    with sqlite3.connect(path) as db:
        db.execute("UPDATE repac_meta SET value = '9' WHERE key = 'schema'")
    db.close()


def _changed_digit(path):
    _good_board(path)
    data = path.read_bytes()
    at = data.index(b"0.05")  # brick5's x: SQLite sees nothing wrong, the checksum does
    path.write_bytes(data[:at] + b"0.06" + data[at + 4:])


BAD_FILES = [(lambda p: p.write_bytes(b""), "the file is empty \\(0 bytes\\)"),
             (_emptied, "the file is empty \\(0 bytes\\)"),
             (lambda p: p.write_text("notes, not a database\n" * 50), "not an SQLite file"),
             (_foreign_db, "an SQLite database of other tables \\(invoices\\)"),
             (_foreign_wal_db, "an SQLite database of other tables \\(notes\\)"),
             (_no_tables, "an SQLite database of other tables \\(none\\)"),
             (_newer_schema, "blackboard schema 9, this repac reads 1 and 2"),
             (_changed_digit, "damaged: object 'brick5' fails its checksum")]


@pytest.mark.parametrize("make, problem", BAD_FILES,
                         ids=["empty", "emptied", "text", "foreign", "foreign-wal", "no-tables", "newer",
                              "changed-digit"])
def test_a_file_that_is_not_a_blackboard_gets_one_message_and_keeps_its_bytes(tmp_path, make, problem):
    path = tmp_path / "state.sqlite"
    make(path)
    digest, present = _digest(path), {p.name for p in tmp_path.iterdir()}
    expected = f"{path}: not a repac blackboard file: {problem} \\(the file was not changed\\)"
    with pytest.raises(BoardFileError, match=expected):
        Blackboard.open(path)
    with pytest.raises(BoardFileError, match=expected):
        Blackboard.load(path)
    board = Blackboard()
    _seed(board)
    with pytest.raises(BoardFileError, match=expected):
        board.save(path)  # a snapshot never replaces what is not a blackboard
    ok, line = check_line(path)
    assert not ok and line.startswith(f"{path}: bad: ") and "\n" not in line
    assert _digest(path) == digest, "the file was changed"
    made = {p.name for p in tmp_path.iterdir()} - present
    assert made <= {"state.sqlite-wal", "state.sqlite-shm"}, f"made beside it: {made}"  # SQLite's, for a WAL file


def test_a_missing_folder_and_a_folder_as_file_are_named(tmp_path):
    with pytest.raises(BlackboardError, match="does not exist"):
        Blackboard.open(tmp_path / "no" / "such.sqlite")
    (tmp_path / "dir.sqlite").mkdir()
    with pytest.raises(BoardFileError, match="dir.sqlite: not a repac blackboard file: a folder, not a file"):
        Blackboard.open(tmp_path / "dir.sqlite")


def test_a_new_board_file_is_made_whole_and_an_old_schema_is_upgraded(tmp_path):
    path = tmp_path / "state.sqlite"
    board = Blackboard.open(path)
    assert read_board(path)[0].schema == 2 and len(board) == 0
    board.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["state.sqlite", "state.sqlite.lock"]
    old = tmp_path / "old.sqlite"  # a board as repac wrote it before the checksums
    with sqlite3.connect(old) as db:
        db.executescript("CREATE TABLE repac_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);"
                         "CREATE TABLE objects (id TEXT PRIMARY KEY, type TEXT NOT NULL, parameters TEXT NOT NULL,"
                         " seq INTEGER NOT NULL); INSERT INTO repac_meta VALUES ('schema', '1');"
                         "INSERT INTO objects VALUES ('brick1', 'brick', '{\"pose\": [1, 2]}', 1);")
    db.close()
    assert Blackboard.load(old).get("brick1")["pose"] == (1, 2)  # read as it is
    board = Blackboard.open(old)  # upgraded by its writer
    board.update("brick1", assembled=True)
    board.close()
    info, rows = read_board(old)
    assert info.schema == 2 and rows == [("brick1", "brick", {"pose": [1, 2], "assembled": True})]


def _corrupt(data: bytes, rng: random.Random) -> bytes:
    """One random corruption: flipped bytes, a run of noise, a cut, or a zeroed page."""
    data = bytearray(data)
    kind = rng.choice(["flip", "noise", "cut", "page"])
    if kind == "flip":
        for _ in range(rng.randint(1, 8)):
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
    elif kind == "noise":
        start = rng.randrange(len(data))
        data[start:start + rng.randint(16, 512)] = rng.randbytes(rng.randint(16, 512))
    elif kind == "cut":
        del data[rng.randrange(1, len(data)):]
    else:
        page = rng.randrange(len(data) // 4096) * 4096
        data[page:page + 4096] = bytes(4096)
    return bytes(data)


@pytest.mark.parametrize("seed", [11, 3, 125])
def test_30_random_corruptions_each_get_one_message_or_change_nothing(tmp_path, seed):
    good = tmp_path / "good.sqlite"
    snapshot = _good_board(good)
    original = good.read_bytes()
    rng = random.Random(seed)
    refused = 0
    for attempt in range(30):
        path = tmp_path / f"corrupt{attempt}.sqlite"
        data = _corrupt(original, rng)
        path.write_bytes(data)
        outcomes = []
        for use in (Blackboard.open, Blackboard.load):
            try:
                board = use(path)
            except BoardFileError as error:
                assert str(error).startswith(f"{path}: not a repac blackboard file: "), error
                assert str(error).isprintable(), f"attempt {attempt}: not one printable line: {error!r}"
                outcomes.append("refused")
            else:  # the damage fell where nothing lives (free space in a page): the same board
                assert board.to_json() == snapshot, f"attempt {attempt}: a silently different board"
                board.close()
                outcomes.append("same")
            assert path.read_bytes() == data, f"attempt {attempt}: the damaged file was written to"
        ok, line = check_line(path)
        assert outcomes in (["refused"] * 2, ["same"] * 2) and ok == (outcomes[0] == "same"), (attempt, line)
        refused += outcomes[0] == "refused"
    assert refused >= 15, f"only {refused} of 30 corruptions were seen: the test corrupts too little"


def test_a_subscriber_may_query_while_another_thread_commits(board):
    """Thread A's subscriber queries while B is inside a commit: neither waits on the other's lock."""
    b_inside, counted = threading.Event(), []

    def writer_b():
        with board.transaction() as tx:
            b_inside.set()  # B holds the board lock from here to its commit
            tx.update("brick2", assembled=True)

    b = threading.Thread(target=writer_b, daemon=True)

    def on_change(changes):
        if threading.current_thread().name == "A" and not counted:
            b.start()
            assert b_inside.wait(10)
            counted.append(len(board.query("brick")))

    board.subscribe(on_change)
    a = threading.Thread(target=lambda: board.update("brick1", assembled=True), name="A", daemon=True)
    a.start()
    a.join(10)
    b.join(10)
    assert not a.is_alive() and not b.is_alive(), "deadlock: a subscriber's query against a committing thread"
    assert counted == [2] and board.get("brick2")["assembled"] is True


def test_subscribers_hear_commits_from_many_threads_in_commit_order(board):
    heard = []
    board.subscribe(lambda changes: heard.append(changes[0].after["n"]))
    lock = threading.Lock()
    counter = [0]

    def writer():
        for _ in range(200):
            with board.transaction() as tx:
                with lock:
                    counter[0] += 1
                    tx.update("brick1", n=counter[0])

    threads = [threading.Thread(target=writer, daemon=True) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(30)
    assert not any(t.is_alive() for t in threads)
    assert heard == list(range(1, 801)), "every commit heard once, in commit order"

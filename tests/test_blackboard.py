"""The skills blackboard: objects, queries, atomic transactions, notifications, SQLite files."""

from __future__ import annotations

import sqlite3

import pytest

from repac_core.blackboard import Blackboard, ChangeKind
from repac_core.errors import BlackboardError, UnknownObjectError


@pytest.fixture
def board():
    board = Blackboard()
    board.add("brick1", "brick", brick_type="2x2", colour="red", pose=[0.1, 0.2, 0.0, 1, 0, 0, 0])
    board.add("brick2", "brick", brick_type="2x4", colour="red", pose=[0.3, 0.2, 0.0, 1, 0, 0, 0])
    board.add("slot1", "location", brick_type="2x2")
    return board


def test_objects_are_found_by_id_type_and_parameters(board):
    assert board.get("brick1")["colour"] == "red"
    assert [o.id for o in board.query("brick")] == ["brick1", "brick2"]
    assert [o.id for o in board.query("brick", brick_type="2x4")] == ["brick2"]
    assert [o.id for o in board.query(brick_type="2x2")] == ["brick1", "slot1"]
    assert [o.id for o in board.query("brick", where=lambda o: o["pose"][0] > 0.2)] == ["brick2"]
    assert board.query("brick", assembled=True) == []
    assert board.get("brick1")["pose"] == (0.1, 0.2, 0.0, 1, 0, 0, 0)


def test_stored_objects_cannot_be_changed_behind_the_boards_back(board):
    pose = [1, 2, 3]
    board.add("brick3", "brick", pose=pose)
    pose[0] = 99
    assert board.get("brick3")["pose"] == (1, 2, 3)
    with pytest.raises(TypeError):
        board.get("brick3").parameters["pose"] = 0


def test_unknown_objects_are_named(board):
    with pytest.raises(UnknownObjectError, match=r"unknown object 'brick9' \(on the blackboard: brick1, brick2, slot1\)"):
        board.get("brick9")
    with pytest.raises(UnknownObjectError):
        board.update("brick9", colour="blue")
    with pytest.raises(BlackboardError, match="'brick1' is already on the blackboard"):
        board.add("brick1", "brick")


def test_subscribers_hear_each_transaction_once_after_it_applied(board):
    heard = []
    board.subscribe(lambda changes: heard.append([(c.kind, c.id, len(board)) for c in changes]))
    with board.transaction() as tx:
        tx.add("brick3", "brick", brick_type="2x2")
        tx.update("brick1", assembled=True)
        tx.remove("brick2")
    assert heard == [[(ChangeKind.ADDED, "brick3", 3), (ChangeKind.UPDATED, "brick1", 3),
                      (ChangeKind.REMOVED, "brick2", 3)]]
    board.update("brick3", colour="blue")
    assert heard[-1] == [(ChangeKind.UPDATED, "brick3", 3)]


def test_a_failing_transaction_changes_nothing_and_tells_nobody(board):
    heard = []
    board.subscribe(heard.append)
    before = board.to_json()
    with pytest.raises(UnknownObjectError):
        with board.transaction() as tx:
            tx.update("brick1", assembled=True)
            tx.remove("brick2")
            tx.update("brick9", assembled=True)
    assert board.to_json() == before and heard == []
    with pytest.raises(BlackboardError, match="parameters must be JSON data"):
        board.add("thing", "tool", handle=object())


def test_a_file_backed_board_writes_through_and_continues_where_it_stopped(tmp_path):
    path = tmp_path / "state.sqlite"
    board = Blackboard.open(path)
    board.add("brick1", "brick", pose=[0, 0, 0, 1, 0, 0, 0])
    board.update("brick1", assembled=True)
    board.add("brick2", "brick")
    board.remove("brick2")
    # no save, no close: what was committed is on disk (a snapshot reads beside the writer)
    expected = [{"id": "brick1", "type": "brick", "parameters": {"pose": [0, 0, 0, 1, 0, 0, 0], "assembled": True}}]
    assert [o.to_dict() for o in Blackboard.load(path)] == expected
    board.close()
    again = Blackboard.open(path)
    assert [o.to_dict() for o in again] == expected
    again.update("brick1", assembled=False)
    assert Blackboard.load(path).get("brick1")["assembled"] is False
    again.save(path)  # a snapshot onto its own file: what it holds already
    again.close()
    assert [o.to_dict() for o in Blackboard.load(path)] == [{**expected[0], "parameters": {
        **expected[0]["parameters"], "assembled": False}}]


def test_save_and_load_a_snapshot(board, tmp_path):
    board.save(tmp_path / "snap.sqlite")
    loaded = Blackboard.load(tmp_path / "snap.sqlite")
    assert loaded.to_json() == board.to_json()
    assert [o.id for o in loaded.query("brick")] == ["brick1", "brick2"]


def test_json_export_and_import_for_people(board):
    copy = Blackboard()
    copy.import_json(board.to_json())
    assert copy.to_json() == board.to_json()
    with pytest.raises(BlackboardError, match=r"bricks.json: objects\[1\]: .*'brick1' is already"):
        Blackboard().import_json('{"objects": [{"id": "brick1", "type": "brick"}, {"id": "brick1", "type": "brick"}]}',
                                 source="bricks.json")
    with pytest.raises(BlackboardError, match="bricks.json: not a blackboard JSON document"):
        Blackboard().import_json("[1, 2]", source="bricks.json")


def test_files_that_are_not_blackboards_are_refused_by_name(tmp_path):
    garbage = tmp_path / "garbage.sqlite"
    garbage.write_bytes(b"this is not a database" * 100)
    with pytest.raises(BlackboardError, match="garbage.sqlite: not a repac blackboard file"):
        Blackboard.open(garbage)
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as db:
        db.execute("CREATE TABLE invoices (id INTEGER)")
    with pytest.raises(BlackboardError, match=r"other.sqlite: not a repac blackboard file: an SQLite database of other tables \(invoices\)"):
        Blackboard.open(other)
    with pytest.raises(BlackboardError, match="missing.sqlite: no blackboard file"):
        Blackboard.load(tmp_path / "missing.sqlite")
    with pytest.raises(BlackboardError, match="does not exist"):
        Blackboard.open(tmp_path / "no" / "such" / "dir.sqlite")

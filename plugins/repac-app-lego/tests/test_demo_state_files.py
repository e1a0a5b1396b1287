"""``repac demo`` never loses a file: not a blackboard, or a board a crash left unfinished;
and bad options are refused (exit 2) before anything moves."""

from __future__ import annotations

import tempfile
import types
from pathlib import Path

import pytest
from repac_core.blackboard_store import SqliteStore
from repac_core.cli import main as repac_main
from repac_core.record import Recorder

DATA = Path(__file__).resolve().parents[3] / "domains" / "lego"

NOTES = "my notes\n"


@pytest.fixture
def here(tmp_path, monkeypatch) -> Path:
    monkeypatch.chdir(tmp_path)
    return tmp_path


def crashed_board(path: Path) -> Path:
    """A real board file whose record ends with a task that never finished (as a kill leaves it)."""
    SqliteStore(path).close()
    recorder = Recorder(path, in_board=True)
    source = DATA / "stage2" / "plans" / "cross.yaml"
    plan = types.SimpleNamespace(name="cross", source=str(source), steps=[None] * 3)
    recorder.task_started(types.SimpleNamespace(plan=plan, status="running", started=None, resumes=None))
    recorder.close()
    return path


@pytest.mark.parametrize("argv", [
    ["demo", "--stage", "2", "--product", "cross"],  # the default file
    ["demo", "--stage", "2", "--state", "repac-state.sqlite", "--fresh"],
    ["demo", "--stage", "3", "--state", "repac-state.sqlite"],
    ["demo", "--stage", "3", "--state", "repac-state.sqlite", "--fresh"],
])
def test_a_file_that_is_not_a_blackboard_is_refused_and_left_as_it_is(here, capsys, argv) -> None:
    notes = here / "repac-state.sqlite"
    notes.write_text(NOTES)
    assert repac_main([*argv, "--data-dir", str(DATA)]) == 2
    assert notes.read_text() == NOTES
    err = capsys.readouterr().err
    assert "not a repac blackboard file" in err and err.count("\n") == 1, err


@pytest.mark.parametrize("stage", ["2", "3"])
def test_a_board_a_crash_left_unfinished_is_not_wiped_without_asking(here, capsys, stage) -> None:
    board = crashed_board(here / "b.sqlite")
    before = board.read_bytes()
    assert repac_main(["demo", "--stage", stage, "--state", str(board), "--data-dir", str(DATA)]) == 2
    err = capsys.readouterr().err
    assert "left unfinished" in err and "--resume" in err and "--fresh" in err, err
    assert board.read_bytes() == before


def test_replay_into_a_missing_folder_or_onto_a_folder_is_refused_before_anything_moves(here, capsys) -> None:
    for replay in (here / "nowhere" / "s2.html", here):
        assert repac_main(["demo", "--stage", "2", "--replay", str(replay), "--data-dir", str(DATA)]) == 2
        assert "--replay" in capsys.readouterr().err
    assert not (here / "repac-state.sqlite").exists()  # the board never moved on


@pytest.mark.parametrize(("option", "words"), [
    (["--backend", "fd"], ["--backend 'fd'", "fast_downward"]),
    (["--attempts", "0"], ["--attempts", "at least 1"]),
    (["--seed", "-1"], ["--seed", "at least 0"]),
    (["--plans", "nowhere/dir"], ["--plans", "does not exist"]),
])
def test_stage3_options_are_checked_before_anything_moves(here, capsys, option, words) -> None:
    assert repac_main(["demo", "--stage", "3", *option, "--data-dir", str(DATA)]) == 2
    captured = capsys.readouterr()
    assert all(w in captured.err for w in words), captured.err
    assert "stage 3 on the simulated" not in captured.out
    assert not (here / "repac-stage3.sqlite").exists()
    assert not (here / "nowhere").exists()


def test_stage3_resume_with_nothing_unfinished_says_so_before_its_header(here, capsys) -> None:
    SqliteStore(here / "s3.sqlite").close()  # a board with no record: nothing to resume
    assert repac_main(["demo", "--stage", "3", "--state", "s3.sqlite", "--resume", "--data-dir", str(DATA)]) == 2
    captured = capsys.readouterr()
    assert "nothing to resume" in captured.err and "<stage 3>" not in captured.err
    assert "resumed" not in captured.out


def test_bad_stage2_input_exits_2(here, capsys) -> None:
    assert repac_main(["demo", "--stage", "2", "--resume", "--data-dir", str(DATA)]) == 2
    assert "nothing to resume" in capsys.readouterr().err
    assert repac_main(["demo", "--stage", "2", "--product", "crss", "--data-dir", str(DATA)]) == 2
    assert "unknown product 'crss'" in capsys.readouterr().err


def test_stage3_removes_the_temp_folder_it_made_for_the_pddl_files(here, capsys, monkeypatch) -> None:
    temp = here / "tmp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    code = repac_main(["demo", "--stage", "3", "--seed", "3", "--filled", "6", "--data-dir", str(DATA)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "PDDL problem written to" in out and "removed; keep them with --plans DIR" in out
    assert list(temp.iterdir()) == []

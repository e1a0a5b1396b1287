"""Stage 2 end to end: customised products from the buffer storage, on the real cell, with
the blackboard saved in a real SQLite file and continued by the next run."""

from __future__ import annotations

import argparse

from repac_core.blackboard import Blackboard

from repac_app_lego.stage2 import POSITION_TOLERANCE, ROTATION_TOLERANCE, run_stage2


def stage2(manager, state, *products, fresh=False):
    lines: list[str] = []
    args = argparse.Namespace(state=str(state), product=list(products) or None, fresh=fresh,
                              data_dir=None, out=lines.append)
    return run_stage2(manager, args), "\n".join(lines)


def stored(state) -> set[str]:
    board = Blackboard.load(state)
    return {o["holds"] for o in board.query("storage_slot") if o["holds"]}


def assembled(state) -> dict[str, str]:
    """brick -> the assembly location it is on."""
    board = Blackboard.load(state)
    return {o["holds"]: o.id for o in board.query("assembly_location") if o["holds"]}


def test_a_customised_product_end_to_end_within_tolerance(manager, data, state):
    code, out = stage2(manager, state, "cross")
    assert code == 0, out
    assert "2/2 bricks within 1.5 mm and 3 deg" in out
    board = Blackboard.load(state)
    for location in ("assembly_location_3", "assembly_location_4"):
        brick = board.get(board.get(location)["holds"])
        assert brick["assembled"] is True and brick["location"] == location
    rows = [line.split() for line in out.splitlines() if line.startswith("cross ")]
    assert len(rows) == 2
    for row in rows:
        assert float(row[7]) <= POSITION_TOLERANCE * 1e3 and float(row[9]) <= ROTATION_TOLERANCE


def test_two_runs_in_a_row_continue_from_the_saved_blackboard(manager, state, capsys):
    code, first = stage2(manager, state)
    assert code == 0, first
    assert "stage 2 on the simulated LEGO cell: stairs, cross" in first and "new, seeded" in first
    after_first, built_first = stored(state), assembled(state)
    assert len(built_first) == 4 and len(after_first) == 4

    code, second = stage2(manager, state)
    assert code == 0, second
    assert "stage 2 on the simulated LEGO cell: pillar, tee" in second and "continued" in second
    after_second, built_second = stored(state), assembled(state)
    assert len(after_second) < len(after_first)  # fewer parts left
    assert after_second == after_first - set(built_second)
    newly = set(built_second) - set(built_first)
    assert len(newly) == 4 and not newly & set(built_first)  # nothing assembled twice
    assert {b: built_second[b] for b in built_first} == built_first  # the first products stay
    assert "8/8" not in second and "4/4 bricks within 1.5 mm and 3 deg" in second

    saved = Blackboard.load(state).to_json()
    code, third = stage2(manager, state)  # every product built, the storage empty
    assert code == 1 and third == ""
    assert "nothing left to build" in capsys.readouterr().err
    assert Blackboard.load(state).to_json() == saved

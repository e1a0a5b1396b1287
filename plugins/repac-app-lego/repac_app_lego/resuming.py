"""``--resume`` of the stage runs: go on with the task a crash left unfinished.

The execution record lives in the blackboard's file (stage 2 and 3). The run finds
the last unfinished task of one of its plans there (:func:`unfinished_task`), the
point to go on from (:func:`repac_core.resume.find_resume_point`: never a
completed step twice) and puts the world back: the simulated cell restores the
checkpoint saved with the record (so a brick held between two steps is held
again); a cell without one is set up from the blackboard, and a brick the
blackboard says was held cannot be: the resume refuses, saying so.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from repac_core import RepacError
from repac_core.record import TaskRecord, read_tasks
from repac_core.resume import ResumePoint, restore_world

from .stage2_products import GRIPPER


class ResumeError(RepacError):
    """A stage run cannot be resumed; says why. Nothing moved and nothing was written."""


def unfinished_task(record: Path, sources: Iterable[str | Path]) -> TaskRecord:
    """The last recorded task, if it is an unfinished one of a plan in ``sources``; else why not."""
    wanted = {str(Path(s).resolve()) for s in sources}
    tasks = [t for t in read_tasks(record) if t.source in wanted] if record.exists() else []
    if not tasks:
        raise ResumeError(f"{record}: no recorded task of this stage: nothing to resume")
    last = tasks[-1]
    if not last.unfinished:
        raise ResumeError(f"{record}: the last task of this stage (task {last.id}, plan {last.plan!r}) ended "
                          f"{last.status}: nothing to resume (run it without --resume)")
    return last


def put_world_back(cell: Any, board: Any, point: ResumePoint, restore_scene: Any) -> str:
    """The world of the resume point: the checkpoint, else the blackboard's scene (and then no
    held brick); returns what was done."""
    done = restore_world(cell, point)
    if point.checkpoint is not None and done.startswith("world restored"):
        return done
    gripper = board.find(GRIPPER) if hasattr(board, "find") else None
    held = gripper.get("holds") if gripper is not None else None
    if held is not None:
        raise ResumeError(f"cannot continue task {point.task.id}: brick {held} was held by the gripper when the "
                          f"process died (the blackboard says so), and without a world checkpoint the cell "
                          f"restarts with it on the table, not in the gripper ({done}); "
                          "start afresh with --fresh")
    restore_scene()
    return done + " (bricks put where the blackboard says)"

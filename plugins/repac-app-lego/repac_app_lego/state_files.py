"""What a stage run may do with its blackboard file before anything moves.

A stage-2 or stage-3 run either continues the board in its file, starts over, or
goes on with a crashed task (``--resume``). Nothing stored is lost silently: a file
that is not a repac blackboard is refused and never written nor deleted (the core's
check, :func:`repac_core.blackboard_store.read_board`), and a board whose execution
record ends with an unfinished task (a crash) is neither continued nor wiped unless
the user says which: ``--resume`` or ``--fresh``.
"""

from __future__ import annotations

from pathlib import Path

from repac_core import RepacError
from repac_core.blackboard_store import read_board, remove_board
from repac_core.record import check_file, read_tasks


class StateFileError(RepacError):
    """The run's blackboard file cannot be used as asked; nothing was written or deleted."""


def start_state(path: Path, *, resume: bool, fresh: bool, start_over: bool) -> str:
    """Check ``path`` and delete it if the run starts over; returns what was done, for the output.

    ``fresh``: the user asked to start over (``--fresh``); ``start_over``: the run starts a
    new board by default (deleting an earlier one, unless a crash left a task unfinished).
    Raises :class:`StateFileError` (or the core's ``BoardFileError``) before anything changes.
    """
    if resume and fresh:
        raise StateFileError("--resume goes on with the run a crash left unfinished; --fresh would delete it: "
                             "give one of them")
    if not (path.exists() or path.is_symlink()):
        if resume:
            raise StateFileError(f"--resume: {path}: no such blackboard file: nothing to resume")
        return "new, seeded from the layout"
    read_board(path)  # refuses what is not a sound repac blackboard: it is left as it is
    if resume:
        return "resumed"
    task = _unfinished(path)
    if task is not None and not fresh:
        raise StateFileError(f"{path}: task {task} was left unfinished (the run crashed or was killed); go on "
                             "with it: --resume, or delete the board and start over: --fresh (nothing was changed)")
    if fresh or start_over:
        remove_board(path)
        return "new, seeded from the layout (the earlier board in this file was deleted)"
    return "continued"


def _unfinished(path: Path) -> str | None:
    """The last recorded task, if a crash left it unfinished (``"N (plan NAME)"``); else None."""
    if check_file(path, board=True) is None:
        return None
    tasks = read_tasks(path)
    if not tasks or not tasks[-1].unfinished:
        return None
    return f"{tasks[-1].id} (plan {tasks[-1].plan!r})"

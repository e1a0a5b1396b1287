"""The ``-o/--output FILE`` of the CLI's commands: checked before any work, so that a plan or
domain never overwrites one of the command's own inputs, and a path that cannot be written is
one clear error (exit 2) instead of a traceback after minutes of planning."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from .errors import RepacError


def check_output(output: str | os.PathLike[str] | None, inputs: Iterable[str | os.PathLike[str] | None] = ()) -> None:
    """Refuse ``output`` if it is one of ``inputs`` (the same file once resolved), a folder, or in a
    folder that does not exist or cannot be written; ``None`` (print instead) passes."""
    if output is None:
        return
    path = Path(output)
    target = path.resolve()
    for given in inputs:
        if given is not None and Path(given).resolve() == target:
            raise RepacError(f"--output {path}: is one of the command's inputs ({given}); "
                             "writing it would overwrite it: give another file")
    if path.is_dir():
        raise RepacError(f"--output {path}: is a folder, not a file")
    folder = target.parent
    if not folder.is_dir():
        raise RepacError(f"--output {path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise RepacError(f"--output {path}: cannot be written (permission denied)")


def write_output(output: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to the checked ``output``; a failure that slipped past the check is still one error."""
    try:
        Path(output).write_text(text, encoding="utf-8")
    except OSError as error:
        raise RepacError(f"--output {output}: cannot be written: {error.strerror or error}") from None

"""``repac board check FILE`` and ``repac board backup FILE DEST``: blackboard files from the shell.

Both only read the board (no lock: they run beside the process that writes it).
The blackboard code is imported when a command runs, not when the parser is built,
so a stage-1 application never loads it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def add_board_commands(commands: Any) -> None:
    """Add the ``board`` subcommand to the ``repac`` parser's subcommands."""
    board = commands.add_parser("board", help="check or back up a blackboard file (SQLite)")
    board_commands = board.add_subparsers(dest="board_command", required=True)
    check = board_commands.add_parser("check", help="integrity, schema and object count; exit 0 ok, 2 bad")
    check.add_argument("file", help="the blackboard file")
    check.set_defaults(handler=_check)
    backup = board_commands.add_parser("backup", help="a consistent copy, with what the WAL holds")
    backup.add_argument("file", help="the blackboard file")
    backup.add_argument("dest", help="the new file to write (never replaced)")
    backup.set_defaults(handler=_backup)


def check_line(path: Path) -> tuple[bool, str]:
    """One line saying whether ``path`` is a sound blackboard, and what it holds."""
    from .blackboard_store import read_board
    from .board_lock import holder
    from .errors import BoardFileError

    try:
        info = read_board(path)[0]
    except BoardFileError as error:
        return False, f"{path}: bad: {error.problem}"
    pid = holder(path)
    writer = f", written now by process {pid}" if pid else ""
    return True, (f"{path}: ok: repac blackboard schema {info.schema}, {info.objects} object(s), "
                  f"{info.bytes:,} bytes{writer}")


def _check(manager: Any, args: argparse.Namespace) -> int:
    ok, line = check_line(Path(args.file))
    print(line, file=sys.stdout if ok else sys.stderr)
    return 0 if ok else 2


def _backup(manager: Any, args: argparse.Namespace) -> int:
    from .blackboard_store import backup_board

    info = backup_board(Path(args.file), Path(args.dest))
    print(f"{args.file}: backed up to {info.path}: {info.objects} object(s), schema {info.schema}")
    return 0

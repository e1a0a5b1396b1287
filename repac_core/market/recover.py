"""Putting an index back in order after a publish that was cut short (a crash, a kill -9).

Publishing renames its files into place wheel first and catalogue last, so the
catalogue is the commit point: a file under ``simple/`` that the catalogue does not
name is the leftover of a publish that never completed. Before every publish, under
the index's lock, such leftovers are moved aside to ``.interrupted/`` (nothing is
deleted: a dot folder is never served), half-written temporary files are removed,
and the pages are written again from the catalogue. The re-run of the interrupted
publish then completes it; the index is the old one until it does.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

from .catalogue import Catalogue
from .index import SIMPLE

Say = Callable[[str], None]
ASIDE = ".interrupted"


def leftovers(root: Path, catalogue: Catalogue) -> tuple[list[Path], list[Path]]:
    """Files of an interrupted publish: (wheels and metadata no release names, temporary files)."""
    named = {Path(root, r.wheel_path) for rs in catalogue.projects.values() for r in rs}
    named |= {Path(f"{p}.metadata") for p in named}
    orphans, temporary = [], []
    simple = root / SIMPLE
    for path in sorted(simple.glob("*/*")) + sorted(simple.glob("*")):
        if path.is_file() and path.name.startswith(".") and path.name.endswith(".tmp"):
            temporary.append(path)
        elif path.is_file() and path.suffix in (".whl", ".metadata") and path not in named:
            orphans.append(path)
    temporary += [p for p in root.glob(".*.tmp") if p.is_file()]
    return orphans, temporary


def recover(root: Path, catalogue: Catalogue, say: Say) -> set[str]:
    """Move an interrupted publish's files aside; returns the projects whose pages need rewriting."""
    orphans, temporary = leftovers(root, catalogue)
    for path in temporary:
        path.unlink(missing_ok=True)
    if not orphans:
        return set()
    aside = root / ASIDE / datetime.now(UTC).strftime("%Y%m%dT%H%M%S%f")
    projects = set()
    for path in orphans:
        target = aside / path.relative_to(root)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(path, target)
        projects.add(path.parent.name)
        say(f"{path.relative_to(root)}: left by an interrupted publish (the catalogue does not name it): "
            f"moved to {target.relative_to(root)}")
    return projects

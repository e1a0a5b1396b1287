"""Which names a marketplace package may take, and which file names an index may hold.

Publishing runs anyone's package through pip on a robot machine, so a package
named like the core or a packaging tool would replace it there. Those names are
*reserved*: published only with ``--allow-reserved`` (how the core itself reaches
the marketplace), and never replaced by an install that did not name them.
"""

from __future__ import annotations

import re

from packaging.utils import InvalidWheelFilename, canonicalize_name, parse_wheel_filename

from .errors import IntegrityError

CORE = "repac"
#: The core, the tools that install packages, and the core's own dependencies.
RESERVED = frozenset({CORE, "pip", "setuptools", "wheel", "packaging", "pluggy", "pyyaml",
                      "build", "virtualenv", "distribute", "pkg-resources", "setuptools-scm"})
_PROJECT = re.compile(r"^([A-Z0-9]|[A-Z0-9][A-Z0-9._-]*[A-Z0-9])$", re.IGNORECASE)  # PEP 508 names


def is_reserved(name: str) -> bool:
    """True for the names only ``--allow-reserved`` publishes (compared PEP 503-normalised)."""
    return canonicalize_name(name) in RESERVED


def check_project_name(name: str, where: str) -> None:
    """A distribution name as PEP 508 allows it (no path, space or control character)."""
    if not _PROJECT.match(name):
        raise IntegrityError(f"{where}: {name!r} is not a valid distribution name")


def check_wheel_name(wheel: str, project: str, version: str, where: str) -> None:
    """``wheel`` is a bare wheel file name of ``project`` ``version``: never a path.

    Install reads ``simple/<project>/<wheel>`` from the index, so a ``../`` or a
    separator here would read (or a crafted name serve) a file outside the index.
    """
    from packaging.version import Version

    if (not wheel or wheel != wheel.strip() or any(c in wheel for c in "/\\\0:")
            or wheel.startswith(".") or not wheel.endswith(".whl")):
        raise IntegrityError(f"{where}: wheel {wheel!r} is not a bare wheel file name")
    try:
        name, found, *_ = parse_wheel_filename(wheel)
    except InvalidWheelFilename as error:
        raise IntegrityError(f"{where}: wheel {wheel!r}: {error}") from error
    if name != canonicalize_name(project) or found != Version(version):
        raise IntegrityError(f"{where}: the catalogue names the wheel {wheel}, which is another package")

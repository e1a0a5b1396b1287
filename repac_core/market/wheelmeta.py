"""A wheel's own core metadata (``*.dist-info/METADATA``), read through ``packaging``.

The catalogue repeats what the metadata says so that browsing needs one file; an
install trusts the metadata (what pip will act on) and refuses when the two disagree,
so editing the catalogue alone cannot change what gets installed.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

from packaging.metadata import InvalidMetadata, Metadata
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from .errors import IntegrityError


@dataclass(frozen=True)
class WheelMetadata:
    """The fields of a wheel's METADATA that publishing and installing use."""

    name: str
    version: str
    summary: str
    requires_python: str
    requires_dist: tuple[Requirement, ...]
    raw: bytes

    @property
    def project(self) -> str:
        return canonicalize_name(self.name)


def parse_metadata(data: bytes, where: str) -> WheelMetadata:
    """``data`` (a METADATA file) parsed and checked; errors name ``where`` and the field."""
    try:
        meta = Metadata.from_email(data, validate=False)
        name, version = meta.name, str(meta.version)
        requires = tuple(meta.requires_dist or ())
        requires_python = str(meta.requires_python or "")
        summary = meta.summary or ""
    except (InvalidMetadata, ValueError, KeyError) as error:
        raise IntegrityError(f"{where}: the wheel's metadata is invalid: {_why(error)}") from error
    return WheelMetadata(name, version, summary, requires_python, requires, data)


def _why(error: Exception) -> str:
    field = getattr(error, "field", None)
    return f"{field}: {error}" if field else str(error)


def read_wheel_metadata(wheel: Path) -> bytes:
    """The bytes of the wheel's one ``*.dist-info/METADATA``."""
    try:
        with zipfile.ZipFile(wheel) as archive:
            names = [n for n in archive.namelist() if n.count("/") == 1 and n.endswith(".dist-info/METADATA")]
            if len(names) != 1:
                raise IntegrityError(f"{wheel.name}: the wheel has no (or more than one) .dist-info/METADATA")
            return archive.read(names[0])
    except zipfile.BadZipFile as error:
        raise IntegrityError(f"{wheel.name}: not a wheel (zip) file: {error}") from error


def requirement_texts(requires: tuple[Requirement, ...] | list[str] | tuple[str, ...]) -> list[str]:
    """Requirements in one canonical spelling, sorted, to compare two lists of them."""
    return sorted(str(r if isinstance(r, Requirement) else Requirement(r)) for r in requires)

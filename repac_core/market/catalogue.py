"""The catalogue: every published release and its skills' descriptions, as JSON data.

Browsing reads only this file: descriptions are rebuilt with
:meth:`SkillDescription.from_dict`, which checks data and imports no skill code.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from packaging.utils import canonicalize_name
from packaging.version import InvalidVersion, Version

from ..description import SkillDescription
from ..errors import DescriptionError
from ..plugins import PluginInfo, check_core_version
from .errors import IntegrityError
from .index import CATALOGUE, Index
from .names import check_project_name, check_wheel_name

FORMAT = "repac-catalogue/1"
MAX_BYTES = 32 << 20
"""The largest catalogue read (32 MiB; a catalogue of 1,000 releases is about 10 MiB)."""
_SHA256 = re.compile(r"[0-9a-fA-F]{64}")
_RELEASE_KEYS = ("name", "version", "summary", "wheel", "sha256", "size", "requires_core",
                 "requires_python", "requires_dist", "skills", "provides", "published", "readme")
README_CHARS = 20_000
"""The most of a package's README (its wheel's long description) a release keeps: every plugin's
README here whole (the longest is 18 kB), while a catalogue of 1,000 releases with a README this long
each (about 30 MB) stays under :data:`MAX_BYTES`."""


@dataclass(frozen=True)
class Release:
    """One published version of a skill package."""

    name: str
    version: str
    summary: str
    wheel: str
    sha256: str
    size: int
    requires_core: str = ""
    requires_python: str = ""
    requires_dist: tuple[str, ...] = ()
    skills: tuple[SkillDescription, ...] = ()
    provides: Mapping[str, tuple[str, ...]] = field(default_factory=dict)  # robots, planners, ...
    published: str = ""
    readme: str = ""  # the wheel's long description, printable and capped (see publish.readme_of)

    @property
    def project(self) -> str:
        """The PEP 503 normalised name (the folder under ``simple/``)."""
        return canonicalize_name(self.name)

    @property
    def capabilities(self) -> frozenset[str]:
        """Every robot capability the release's skills need."""
        return frozenset().union(*(s.capabilities for s in self.skills))

    @property
    def wheel_path(self) -> str:
        return f"simple/{self.project}/{self.wheel}"

    def __str__(self) -> str:
        return f"{self.name} {self.version}"

    def core_problem(self) -> str | None:
        """Why the installed core cannot run this release, or None."""
        return check_core_version(PluginInfo(self.name, self.name, self.version, self.requires_core))

    def capability_problem(self, robot_capabilities: Iterable[str] | None) -> str | None:
        """Why a robot with ``robot_capabilities`` cannot run every skill, or None (or unknown)."""
        if robot_capabilities is None:
            return None
        have = frozenset(robot_capabilities)
        lacking = {s.name: sorted(s.capabilities - have) for s in self.skills if s.capabilities - have}
        if not lacking:
            return None
        parts = [f"{skill} needs {', '.join(caps)}" for skill, caps in sorted(lacking.items())]
        return f"the robot lacks capabilities: {'; '.join(parts)} (robot has: {', '.join(sorted(have)) or 'none'})"

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name, "version": self.version, "summary": self.summary,
            "wheel": self.wheel, "sha256": self.sha256, "size": self.size,
            "requires_core": self.requires_core, "requires_python": self.requires_python,
            "requires_dist": list(self.requires_dist),
            "capabilities": sorted(self.capabilities),
            "skills": [s.to_dict() for s in self.skills],
            "provides": {k: list(v) for k, v in sorted(self.provides.items())},
            "published": self.published,
            "readme": self.readme,
        }

    @classmethod
    def from_dict(cls, data: Any, where: str) -> Release:
        if not isinstance(data, Mapping):
            raise IntegrityError(f"{where}: expected an object, got {type(data).__name__}")
        missing = [k for k in ("name", "version", "wheel", "sha256") if not isinstance(data.get(k), str)]
        if missing:
            raise IntegrityError(f"{where}: missing or not a string: {', '.join(missing)}")
        check_project_name(data["name"], where)
        try:
            Version(data["version"])
        except InvalidVersion as error:
            raise IntegrityError(f"{where}: version {data['version']!r}: {error}") from error
        where = f"{where} ({data['name']} {data['version']})"
        check_wheel_name(data["wheel"], data["name"], data["version"], where)
        skills = []
        for index, raw in enumerate(_list(data, "skills", where)):
            try:
                skills.append(SkillDescription.from_dict(raw))
            except DescriptionError as error:
                raise IntegrityError(f"{where}: skills[{index}]: {error}") from error
        provides = data.get("provides") or {}
        if not isinstance(provides, Mapping) or not all(isinstance(v, list) for v in provides.values()):
            raise IntegrityError(f"{where}: provides: expected an object of lists")
        size = data.get("size", 0)
        if not isinstance(size, int) or size < 0 or not _SHA256.fullmatch(data["sha256"]):
            raise IntegrityError(f"{where}: size or sha256 malformed")
        return cls(data["name"], data["version"], str(data.get("summary", "")), data["wheel"],
                   data["sha256"].lower(), size, str(data.get("requires_core", "")),
                   str(data.get("requires_python", "")), _requirements(data, where),
                   tuple(skills), {k: tuple(map(str, v)) for k, v in provides.items()},
                   str(data.get("published", "")), str(data.get("readme", "")))


def _requirements(data: Mapping[str, Any], where: str) -> tuple[str, ...]:
    """``requires_dist``, each a valid PEP 508 requirement (browsing parses them)."""
    from packaging.requirements import InvalidRequirement, Requirement

    texts = tuple(map(str, _list(data, "requires_dist", where)))
    for text in texts:
        try:
            Requirement(text)
        except InvalidRequirement as error:
            raise IntegrityError(f"{where}: requires_dist {text!r}: {error}") from error
    return texts


def _list(data: Mapping[str, Any], key: str, where: str) -> list[Any]:
    value = data.get(key, [])
    if not isinstance(value, list):
        raise IntegrityError(f"{where}: {key}: expected a list")
    return value


class Catalogue:
    """Every release in an index, by project; versions oldest first."""

    def __init__(self, releases: Iterable[Release] = (), source: str = "<catalogue>") -> None:
        self.source = source
        self.projects: dict[str, list[Release]] = {}
        for release in releases:
            self.add(release)

    # -- reading ------------------------------------------------------------------
    @classmethod
    def load(cls, index: Index) -> Catalogue:
        """Read the index's catalogue; a missing catalogue in an existing folder is an empty one."""
        index.check()
        if not index.remote and not (index.path / CATALOGUE).exists():
            return cls(source=index.url(CATALOGUE))
        return cls.parse(index.read(CATALOGUE, limit=MAX_BYTES, what="the catalogue"), index.url(CATALOGUE))

    @classmethod
    def parse(cls, data: bytes | str, source: str) -> Catalogue:
        try:
            raw = json.loads(data)
        except (ValueError, UnicodeDecodeError) as error:
            raise IntegrityError(f"{source}: the catalogue is corrupt (not JSON: {error}); "
                                 "republish or restore it from a backup") from error
        if not isinstance(raw, dict) or raw.get("format") != FORMAT or not isinstance(raw.get("packages"), dict):
            raise IntegrityError(f"{source}: the catalogue is corrupt: expected an object with "
                                 f"format {FORMAT!r} and 'packages'")
        releases = []
        for project, entry in raw["packages"].items():
            if not isinstance(entry, dict) or not isinstance(entry.get("releases"), list):
                raise IntegrityError(f"{source}: packages.{project}: expected an object with 'releases'")
            for index, item in enumerate(entry["releases"]):
                release = Release.from_dict(item, f"{source}: packages.{project}.releases[{index}]")
                if release.project != project:
                    raise IntegrityError(f"{source}: packages.{project}: holds a release of {release.name}")
                releases.append(release)
        return cls(releases, source)

    def to_json(self) -> bytes:
        packages = {p: {"name": rs[-1].name, "releases": [r.to_dict() for r in rs]}
                    for p, rs in sorted(self.projects.items())}
        return (json.dumps({"format": FORMAT, "packages": packages}, indent=2, sort_keys=False) + "\n").encode()

    # -- changing -----------------------------------------------------------------
    def add(self, release: Release) -> None:
        releases = self.projects.setdefault(release.project, [])
        releases.append(release)
        releases.sort(key=lambda r: Version(r.version))

    # -- looking up -----------------------------------------------------------------
    def releases(self, name: str) -> list[Release]:
        return list(self.projects.get(canonicalize_name(name), ()))

    def find(self, name: str, version: str) -> Release | None:
        wanted = Version(version)
        return next((r for r in self.releases(name) if Version(r.version) == wanted), None)

    def latest(self) -> list[Release]:
        """The newest release of each project."""
        return [rs[-1] for _, rs in sorted(self.projects.items())]

    def skill_releases(self, skill: str) -> list[Release]:
        """Every release (of any project) that offers the skill, oldest first."""
        return [r for rs in self.projects.values() for r in rs if any(s.name == skill for s in r.skills)]

    def search(self, text: str) -> list[tuple[Release, SkillDescription | None]]:
        """Skills whose name or description holds ``text`` (newest release of each project),
        and packages whose name or summary does (with None for the skill)."""
        needle = text.lower()
        hits: list[tuple[Release, SkillDescription | None]] = []
        for release in self.latest():
            skills = [s for s in release.skills if needle in s.name.lower() or needle in s.description.lower()]
            hits += [(release, s) for s in skills]
            if not skills and (needle in release.name.lower() or needle in release.summary.lower()):
                hits.append((release, None))
        return hits

    def __len__(self) -> int:
        return sum(len(rs) for rs in self.projects.values())

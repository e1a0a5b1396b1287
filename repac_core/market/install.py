"""``repac market install``: check, download, verify, then pip-install local wheel files.

Nothing reaches pip before every check has passed and every wheel's sha256 matches
the index. Marketplace packages (the one asked for, and those its wheels require,
extras and markers included) are handed to pip as verified local files pinned by
hash in one call, with constraints that keep every other marketplace name and every
reserved name where it is, so pip can never take a same-named package from another
index, whatever its configuration adds; ordinary dependencies come from pip's
configured indexes.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from packaging.specifiers import InvalidSpecifier, SpecifierSet
from packaging.utils import canonicalize_name
from packaging.version import InvalidVersion, Version

from ..manager import SkillsManager
from .catalogue import Catalogue, Release
from .errors import CompatibilityError, IntegrityError, MarketError
from .index import SIMPLE, Index, IndexedFile, check_hash, sha256_of
from .names import RESERVED
from .resolve import Resolution, installed_version, resolve
from .text import printable
from .wheelmeta import WheelMetadata, parse_metadata, read_wheel_metadata, requirement_texts

Say = Callable[[str], None]
PIP_TIMEOUT = 900


def parse_spec(spec: str) -> tuple[str, str | None]:
    """``NAME`` or ``NAME==VERSION`` (NAME: a package or a skill)."""
    name, sep, version = spec.partition("==")
    name, version = name.strip(), version.strip()
    if not name or (sep and not version):
        raise MarketError(f"expected NAME or NAME==VERSION, got {spec!r}")
    if version:
        try:
            Version(version)
        except InvalidVersion as error:
            raise MarketError(f"{spec!r}: {version!r} is not a version") from error
    return name, version or None


def choose(catalogue: Catalogue, spec: str) -> Release:
    """The release ``spec`` names: a package or a skill, the given version or the newest
    one the installed core can run."""
    name, version = parse_spec(spec)
    releases = catalogue.releases(name)
    if not releases:
        projects = sorted({r.project for r in catalogue.skill_releases(name)})
        if len(projects) > 1:
            raise MarketError(f"skill {name!r} is offered by several packages ({', '.join(projects)}): name one")
        if not projects:
            raise MarketError(f"{name!r} is neither a package nor a skill in the marketplace {catalogue.source}")
        releases = catalogue.releases(projects[0])
    if version:
        found = catalogue.find(releases[0].name, version)
        if found is None:
            versions = ", ".join(r.version for r in releases)
            raise MarketError(f"{releases[0].name} has no version {version} in the marketplace (versions: {versions})")
        return found
    for release in reversed(releases):
        if release.core_problem() is None:
            return release
    newest = releases[-1]
    raise CompatibilityError(f"no version of {newest.name} fits the installed core: {newest}: {newest.core_problem()}")


def problems(releases: Iterable[Release], manager: SkillsManager,
             robot_capabilities: Iterable[str] | None = None) -> list[str]:
    """Why the releases cannot be installed here: core version, robot capabilities, skill clashes."""
    found: list[str] = []
    for release in releases:
        core = release.core_problem()
        if core:
            found.append(f"{release}: {core}")
        capabilities = release.capability_problem(robot_capabilities)
        if capabilities:
            found.append(f"{release}: {capabilities}")
        for skill in release.skills:
            entry = manager.skills.get(skill.name)
            if entry is not None and canonicalize_name(entry.plugin.distribution) != release.project:
                found.append(f"{release}: skill {skill.name!r} is already installed from {entry.plugin}")
    return found


class _Verified:
    """Each release's page entry and metadata, read from the index once and checked."""

    def __init__(self, index: Index) -> None:
        self.index = index
        self._pages: dict[str, dict[str, IndexedFile]] = {}
        self._metadata: dict[str, WheelMetadata] = {}

    def entry(self, release: Release) -> IndexedFile:
        if release.project not in self._pages:
            self._pages[release.project] = self.index.project_files(release.project)
        listed = self._pages[release.project].get(release.wheel)
        if listed is None:
            raise IntegrityError(f"{self.index.url(SIMPLE + '/' + release.project + '/')}: does not list "
                                 f"{release.wheel}")
        check_hash(listed.sha256, release.sha256, f"{release.wheel}: the catalogue and the index page disagree;")
        return listed

    def metadata(self, release: Release) -> WheelMetadata:
        """The wheel's METADATA (PEP 658 file, hash from the page), checked against the catalogue."""
        if release.wheel in self._metadata:
            return self._metadata[release.wheel]
        listed = self.entry(release)
        relative = release.wheel_path + ".metadata"
        if listed.metadata_sha256 is None:
            raise IntegrityError(f"{self.index.url(relative)}: the index page gives no metadata hash for "
                                 f"{release.wheel}")
        data = self.index.read(relative, what="the wheel's metadata")
        check_hash(listed.metadata_sha256, sha256_of(data), self.index.url(relative))
        found = parse_metadata(data, self.index.url(relative))
        _agree(release, found, self.index.url(relative))
        self._metadata[release.wheel] = found
        return found


def _agree(release: Release, found: WheelMetadata, where: str) -> None:
    """The catalogue says what the wheel's metadata says, or the index was edited in part."""
    try:
        SpecifierSet(release.requires_python)
    except InvalidSpecifier as error:
        raise IntegrityError(f"{where}: the catalogue's requires_python {release.requires_python!r}: {error}") \
            from error
    pairs = [("name", release.project, found.project), ("version", str(Version(release.version)), found.version),
             ("requires_dist", requirement_texts(release.requires_dist), requirement_texts(found.requires_dist)),
             ("requires_python", str(SpecifierSet(release.requires_python)), str(SpecifierSet(found.requires_python)))]
    for name, catalogue, wheel in pairs:  # each side in packaging's canonical spelling
        if catalogue != wheel:
            raise IntegrityError(f"{where}: the catalogue and the wheel's metadata disagree on {name} "
                                 f"(catalogue: {catalogue}, wheel: {wheel}); not installed")


def download(index: Index, releases: Sequence[Release], target: Path, say: Say = print,
             verified: _Verified | None = None) -> list[Path]:
    """Fetch each wheel into ``target`` (never more than the catalogue's size) and check its sha256
    against the index page and catalogue, and its METADATA against the published metadata."""
    verified = verified or _Verified(index)
    files = []
    for release in releases:
        listed = verified.entry(release)
        path = target / release.wheel
        say(f"downloading {release.wheel} ({release.size / 1024:.0f} KiB) from {index}")
        actual = index.download(release.wheel_path, path, limit=release.size,
                                what=f"the wheel (the catalogue says {release.size} bytes)")
        check_hash(listed.sha256, actual, index.url(release.wheel_path))
        if read_wheel_metadata(path) != verified.metadata(release).raw:
            raise IntegrityError(f"{index.url(release.wheel_path)}: its METADATA differs from the published "
                                 f"{release.wheel}.metadata; not installed")
        files.append(path)
    return files


def _constraints(catalogue: Catalogue, resolution: Resolution, named: set[str]) -> list[str]:
    """Pins that keep pip from taking a marketplace name, or replacing a reserved one, elsewhere.

    Installed reserved distributions and the kept marketplace packages stay at their
    versions; a marketplace name this install does not take from the marketplace
    cannot be installed at all (``<0`` allows no version): pip then refuses instead
    of finding it on another index.
    """
    taking = {r.project for r in resolution.releases}
    lines = []
    for project in sorted((set(catalogue.projects) | RESERVED) - taking - named):
        version = installed_version(project)
        if version is not None:
            lines.append(f"{project}=={version}")
        elif project in catalogue.projects:
            lines.append(f"{project}<0")
    return lines


def pip_install(files: Sequence[tuple[Release, Path]], constraints: Sequence[str] = (), say: Say = print,
                python: str = sys.executable) -> None:
    """One pip call with the verified local wheels (pinned by hash); raises with pip's words on failure."""
    requirements = [f"{r.name} @ {p.resolve().as_uri()}#sha256={r.sha256}" for r, p in files]
    with tempfile.TemporaryDirectory(prefix="repac-pip-") as tmp:
        pins = Path(tmp, "constraints.txt")
        pins.write_text("".join(line + "\n" for line in constraints), encoding="utf-8")
        command = [python, "-m", "pip", "install", "--disable-pip-version-check", "--no-input",
                   "-c", str(pins), *requirements]
        say(f"installing with pip: {' '.join(p.name for _, p in files)}")
        try:
            result = subprocess.run(command, capture_output=True, text=True, timeout=PIP_TIMEOUT)
        except subprocess.TimeoutExpired as error:
            raise MarketError(f"pip did not finish within {PIP_TIMEOUT} s; nothing was installed") from error
    if result.returncode != 0:
        tail = "\n    ".join((result.stdout + result.stderr).strip().splitlines()[-15:])
        raise MarketError(f"pip refused the installation (exit {result.returncode}); pip installs all or nothing:"
                          f"\n    {tail}")


def _named(catalogue: Catalogue, specs: Sequence[str]) -> set[str]:
    """The projects the user named as packages (a skill's name names no package)."""
    return {canonicalize_name(name) for name, _ in map(parse_spec, specs) if catalogue.releases(name)}


def install(specs: Sequence[str], index: Index, manager: SkillsManager | None = None,
            robot_capabilities: Iterable[str] | None = None, say: Say = print,
            dry_run: bool = False) -> list[Release]:
    """Install packages (or the packages of skills) from the marketplace; returns what was installed."""
    if manager is None:
        manager = SkillsManager()
        manager.load()
    catalogue = Catalogue.load(index)
    wanted = [choose(catalogue, spec) for spec in specs]
    named = _named(catalogue, specs)
    verified = _Verified(index)
    resolution = resolve(catalogue, wanted, verified.metadata, named)
    releases = resolution.releases
    found = problems(releases, manager, robot_capabilities)
    if found:
        raise CompatibilityError("not installed:\n  " + "\n  ".join(found))
    for note in resolution.notes:
        say(note)
    for release in releases:
        skills = ", ".join(s.name for s in release.skills) or "no skills"
        say(printable(f"{release}: {skills} (needs repac{release.requires_core or ' any'})"))
    if dry_run or not releases:
        return releases
    with tempfile.TemporaryDirectory(prefix="repac-install-") as tmp:
        files = download(index, releases, Path(tmp), say, verified)
        pip_install(list(zip(releases, files)), _constraints(catalogue, resolution, named), say)
    check_installed(releases)
    return releases


def check_installed(releases: Sequence[Release]) -> SkillsManager:
    """A fresh skills manager must now find every installed skill (no file edited).

    A package this process had imported before (an upgrade) keeps its old modules
    here; its skills are then checked in a new interpreter, as the next start sees them.
    """
    importlib.invalidate_caches()
    manager = SkillsManager()
    report = manager.load()
    missing = [(r, s.name) for r in releases for s in r.skills if s.name not in manager.skills]
    if missing:
        elsewhere = _skills_in_new_process()
        reasons = {row.name: row.reason for row in report.failures}
        still = [(r, s) for r, s in missing if s not in elsewhere]
        if still:
            details = "; ".join(f"{s} ({r}): {reasons.get(s, 'not registered')}" for r, s in still)
            raise MarketError(f"installed, but the skills manager does not load: {details}")
    return manager


def _skills_in_new_process(python: str = sys.executable) -> set[str]:
    script = "from repac_core import SkillsManager\nm = SkillsManager(); m.load()\nprint('\\n'.join(m.skills))\n"
    try:
        result = subprocess.run([python, "-c", script], capture_output=True, text=True, timeout=PIP_TIMEOUT)
    except subprocess.TimeoutExpired:
        return set()
    return set(result.stdout.split()) if result.returncode == 0 else set()


def robot_capabilities_of(manager: SkillsManager, config_path: str | None) -> tuple[Any, str]:
    """The configured robot's capabilities when they are known without building it, and a note."""
    from ..config import DEFAULT_FILE, load_config

    path = config_path or (DEFAULT_FILE if Path(DEFAULT_FILE).exists() else None)
    if path is None:
        return None, "no robot configured (no repac.toml): robot capabilities not checked"
    config = load_config(path)
    if not config.robot:
        return None, f"{path}: no [robot]: robot capabilities not checked"
    entry = manager.robots.get(config.robot)
    declared = getattr(entry.value, "capabilities", None) if entry else None
    if declared is None:
        return None, (f"robot {config.robot!r} does not declare its capabilities before it is built: "
                      "not checked (pass --capabilities to check them)")
    return frozenset(declared), f"robot {config.robot!r}: {', '.join(sorted(declared))}"

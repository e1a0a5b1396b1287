"""``repac market install``: check, download, verify, then pip-install local wheel files.

Nothing reaches pip before every check has passed and every wheel's sha256 matches
the index. Marketplace packages (the one asked for, and those of its dependencies
that are in the marketplace) are handed to pip as verified local files in one
call, so pip can never take a same-named package from another index; ordinary
dependencies come from the normal package index.
"""

from __future__ import annotations

import importlib
import importlib.metadata as metadata
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from packaging.requirements import InvalidRequirement, Requirement
from packaging.utils import canonicalize_name, parse_wheel_filename
from packaging.version import InvalidVersion, Version

from ..manager import SkillsManager
from .catalogue import Catalogue, Release
from .errors import CompatibilityError, IntegrityError, MarketError
from .index import Index, check_hash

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


def _installed_version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def resolve(catalogue: Catalogue, wanted: Sequence[Release]) -> list[Release]:
    """``wanted`` and, recursively, the marketplace packages they depend on (not yet installed
    at a fitting version); refuses a dependency the marketplace has but cannot satisfy."""
    chosen: dict[str, Release] = {r.project: r for r in wanted}
    queue = list(wanted)
    while queue:
        release = queue.pop(0)
        for text in release.requires_dist:
            try:
                requirement = Requirement(text)
            except InvalidRequirement as error:
                raise IntegrityError(f"{release}: Requires-Dist {text!r} is malformed: {error}") from error
            if requirement.marker is not None and not requirement.marker.evaluate({"extra": ""}):
                continue
            project = canonicalize_name(requirement.name)
            if project not in catalogue.projects:
                continue  # an ordinary dependency: pip takes it from the normal index
            if project in chosen:
                if not requirement.specifier.contains(chosen[project].version, prereleases=True):
                    raise CompatibilityError(f"{release} needs {requirement}, but {chosen[project]} is "
                                             "the version being installed")
                continue
            installed = _installed_version(project)
            if installed and requirement.specifier.contains(installed, prereleases=True):
                continue
            fitting = [r for r in catalogue.releases(project)
                       if requirement.specifier.contains(r.version, prereleases=True) and r.core_problem() is None]
            if not fitting:
                versions = ", ".join(r.version for r in catalogue.releases(project))
                raise CompatibilityError(f"{release} needs {requirement}; the marketplace has {project} {versions}, "
                                         "none fits (marketplace packages are never taken from another index)")
            chosen[project] = fitting[-1]
            queue.append(fitting[-1])
    return list(chosen.values())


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


def download(index: Index, releases: Sequence[Release], target: Path, say: Say = print) -> list[Path]:
    """Fetch each wheel into ``target`` and check its sha256 against the index page and catalogue."""
    files = []
    for release in releases:
        name, version, *_ = parse_wheel_filename(release.wheel)
        if name != release.project or version != Version(release.version):
            raise IntegrityError(f"{release}: the catalogue names the wheel {release.wheel}, which is another package")
        listed = index.project_hashes(release.project).get(release.wheel)
        if listed is None:
            raise IntegrityError(f"{index.url('simple/' + release.project + '/')}: does not list {release.wheel}")
        check_hash(listed, release.sha256, f"{release.wheel}: the catalogue and the index page disagree;")
        path = target / release.wheel
        size = f"{release.size / 1024:.0f} KiB"
        say(f"downloading {release.wheel} ({size}) from {index}")
        actual = index.download(release.wheel_path, path)
        check_hash(listed, actual, index.url(release.wheel_path))
        files.append(path)
    return files


def pip_install(files: Sequence[Path], say: Say = print, python: str = sys.executable) -> None:
    """One pip call with the verified local wheels; raises with pip's own words on failure."""
    command = [python, "-m", "pip", "install", "--disable-pip-version-check", "--no-input", *map(str, files)]
    say(f"installing with pip: {' '.join(p.name for p in files)}")
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=PIP_TIMEOUT)
    except subprocess.TimeoutExpired as error:
        raise MarketError(f"pip did not finish within {PIP_TIMEOUT} s; nothing was installed") from error
    if result.returncode != 0:
        tail = "\n    ".join((result.stdout + result.stderr).strip().splitlines()[-15:])
        raise MarketError(f"pip refused the installation (exit {result.returncode}); pip installs all or nothing:"
                          f"\n    {tail}")


def install(specs: Sequence[str], index: Index, manager: SkillsManager | None = None,
            robot_capabilities: Iterable[str] | None = None, say: Say = print,
            dry_run: bool = False) -> list[Release]:
    """Install packages (or the packages of skills) from the marketplace; returns what was installed."""
    if manager is None:
        manager = SkillsManager()
        manager.load()
    catalogue = Catalogue.load(index)
    wanted = [choose(catalogue, spec) for spec in specs]
    releases = resolve(catalogue, wanted)
    found = problems(releases, manager, robot_capabilities)
    if found:
        raise CompatibilityError("not installed:\n  " + "\n  ".join(found))
    for release in releases:
        skills = ", ".join(s.name for s in release.skills) or "no skills"
        say(f"{release}: {skills} (needs repac{release.requires_core or ' any'})")
    if dry_run:
        return releases
    with tempfile.TemporaryDirectory(prefix="repac-install-") as tmp:
        files = download(index, releases, Path(tmp), say)
        pip_install(files, say)
    check_installed(releases)
    return releases


def check_installed(releases: Sequence[Release]) -> SkillsManager:
    """A fresh skills manager must now find every installed skill (no file edited)."""
    importlib.invalidate_caches()
    manager = SkillsManager()
    report = manager.load()
    missing = [(r, s.name) for r in releases for s in r.skills if s.name not in manager.skills]
    if missing:
        reasons = {row.name: row.reason for row in report.failures}
        details = "; ".join(f"{s} ({r}): {reasons.get(s, 'not registered')}" for r, s in missing)
        raise MarketError(f"installed, but the skills manager does not load: {details}")
    return manager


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

"""Which marketplace packages an install takes, from the wheels' own metadata.

Every ``Requires-Dist`` of every package taken is read from its wheel's METADATA
(through ``packaging``: extras and environment markers included), so a dependency
on ``other[extra]`` pulls in what that extra needs from the marketplace too, and
nothing the marketplace has is left for pip to find on another index.

An installed distribution is kept when it fits; it is replaced only when it came
from the marketplace (its PEP 610 ``direct_url.json`` records the sha256 of a
catalogue wheel) and is not a reserved name, or when the user named the package.
"""

from __future__ import annotations

import importlib.metadata as metadata
import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from .catalogue import Catalogue, Release
from .errors import CompatibilityError
from .names import CORE, is_reserved
from .wheelmeta import WheelMetadata

MetadataOf = Callable[[Release], WheelMetadata]


@dataclass
class Resolution:
    """What to install from the marketplace, what installed stays, and what to tell the user."""

    releases: list[Release] = field(default_factory=list)
    kept: dict[str, str] = field(default_factory=dict)  # project -> installed version
    ordinary: list[Requirement] = field(default_factory=list)  # taken by pip from its indexes
    notes: list[str] = field(default_factory=list)


def installed_version(project: str) -> str | None:
    try:
        return metadata.version(project)
    except metadata.PackageNotFoundError:
        return None


def from_marketplace(project: str, catalogue: Catalogue) -> bool:
    """Whether the installed ``project`` is a wheel of the catalogue, as pip recorded it (PEP 610)."""
    try:
        text = metadata.distribution(project).read_text("direct_url.json")
    except metadata.PackageNotFoundError:
        return False
    try:
        info = json.loads(text or "{}").get("archive_info") or {}
    except (ValueError, AttributeError):
        return False
    hashes = dict(info.get("hashes") or {})
    if isinstance(info.get("hash"), str) and "=" in info["hash"]:
        algorithm, _, value = info["hash"].partition("=")
        hashes.setdefault(algorithm, value)
    digest = str(hashes.get("sha256", "")).lower()
    return bool(digest) and any(r.sha256 == digest for r in catalogue.releases(project))


def _applies(requirement: Requirement, extras: Iterable[str], environment: dict[str, str]) -> bool:
    if requirement.marker is None:
        return "" in extras
    return any(requirement.marker.evaluate({**environment, "extra": extra}) for extra in extras)


class _Resolver:
    def __init__(self, catalogue: Catalogue, metadata_of: MetadataOf, named: set[str]) -> None:
        self.catalogue, self.metadata_of, self.named = catalogue, metadata_of, named
        self.environment = {k: str(v) for k, v in default_environment().items()}
        self.result = Resolution()
        self.chosen: dict[str, Release] = {}
        self.extras: dict[str, set[str]] = {}
        self.queue: list[tuple[str, frozenset[str]]] = []

    def want(self, release: Release) -> None:
        project = release.project
        installed = installed_version(project)
        if installed is not None and project not in self.named:
            if installed == release.version or not self._replaceable(project):
                self._keep_or_refuse(project, installed, f"{release.name}=={release.version}", release)
                return
        self._choose(release)

    def _replaceable(self, project: str) -> bool:
        return not is_reserved(project) and from_marketplace(project, self.catalogue)

    def _choose(self, release: Release) -> None:
        self.chosen[release.project] = release
        self.extras[release.project] = {""}
        self.queue.append((release.project, frozenset({""})))

    def _keep_or_refuse(self, project: str, installed: str, needed: str, release: Release | None) -> None:
        requirement = Requirement(needed)
        if requirement.specifier.contains(installed, prereleases=True):
            self.result.kept[project] = installed
            if not from_marketplace(project, self.catalogue):
                self.result.notes.append(f"{project} {installed} is installed from elsewhere (not by repac market "
                                         "install): kept; the marketplace's is not installed")
            self.extras.setdefault(project, set())
            return
        why = "a reserved name" if is_reserved(project) else "it did not come from the marketplace"
        wanted = f" {release.version}" if release else f" ({requirement.specifier})"
        raise CompatibilityError(
            f"installing {project}{wanted} would replace the installed {project} {installed} ({why}): not "
            f"installed; to replace it, name the package: repac market install {project}"
            + (f"=={release.version}" if release else ""))

    def run(self) -> Resolution:
        while self.queue:
            project, extras = self.queue.pop(0)
            for requirement in self._requires(project):
                if _applies(requirement, extras, self.environment):
                    self._need(project, requirement)
        self.result.releases = list(self.chosen.values())
        return self.result

    def _requires(self, project: str) -> Sequence[Requirement]:
        if project in self.chosen:
            return self.metadata_of(self.chosen[project]).requires_dist
        requires = metadata.requires(project) or []  # a kept distribution: its installed metadata
        return [Requirement(text) for text in requires]

    def _need(self, by: str, requirement: Requirement) -> None:
        project = canonicalize_name(requirement.name)
        if project == CORE:
            return  # the running core: each release's core_problem() says whether it fits
        who = self.chosen.get(by) or f"{by} {self.result.kept.get(by, '')}".strip()
        if project not in self.catalogue.projects:
            self._ordinary(who, project, requirement)
            return
        if project in self.chosen or project in self.result.kept:
            version = self.chosen[project].version if project in self.chosen else self.result.kept[project]
            if not requirement.specifier.contains(version, prereleases=True):
                raise CompatibilityError(f"{who} needs {requirement}, but {project} {version} is the version "
                                         "being installed (or kept)")
        else:
            self._take(who, project, requirement)
        new = set(requirement.extras) - self.extras.get(project, set())
        if new:
            self.extras.setdefault(project, set()).update(new)
            self.queue.append((project, frozenset(new)))

    def _ordinary(self, who: object, project: str, requirement: Requirement) -> None:
        installed = installed_version(project)
        if is_reserved(project) and installed is not None and project not in self.named \
                and not requirement.specifier.contains(installed, prereleases=True):
            raise CompatibilityError(f"{who} needs {requirement}: that would replace the installed {project} "
                                     f"{installed} (a reserved name): not installed")
        self.result.ordinary.append(requirement)

    def _take(self, who: object, project: str, requirement: Requirement) -> None:
        installed = installed_version(project)
        if installed is not None and (requirement.specifier.contains(installed, prereleases=True)
                                      or not self._replaceable(project)):
            self._keep_or_refuse(project, installed, str(Requirement(f"{project}{requirement.specifier}")), None)
            return
        fitting = [r for r in self.catalogue.releases(project)
                   if requirement.specifier.contains(r.version, prereleases=True) and r.core_problem() is None]
        if not fitting:
            versions = ", ".join(r.version for r in self.catalogue.releases(project))
            raise CompatibilityError(f"{who} needs {requirement}; the marketplace has {project} {versions}, "
                                     "none fits (marketplace packages are never taken from another index)")
        self._choose(fitting[-1])


def resolve(catalogue: Catalogue, wanted: Sequence[Release], metadata_of: MetadataOf,
            named: Iterable[str] = ()) -> Resolution:
    """``wanted`` and, recursively, the marketplace packages their wheels require.

    ``named``: the projects the user named (only those may replace a distribution that
    did not come from the marketplace, or one of a reserved name).
    """
    resolver = _Resolver(catalogue, metadata_of, {canonicalize_name(n) for n in named})
    for release in wanted:
        resolver.want(release)
    return resolver.run()

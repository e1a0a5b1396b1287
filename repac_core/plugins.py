"""Finding and loading plugins: the ``repac`` entry-point group and pluggy.

Each entry point is loaded on its own, so an import error or a hook with a wrong
signature is reported against that plugin's distribution while the rest load.
"""

from __future__ import annotations

import functools
import importlib.metadata as metadata
import operator
import os
import re
import types
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import pluggy

from . import hookspecs

ENTRY_POINT_GROUP = "repac"
DISABLE_ENV = "REPAC_DISABLE_PLUGINS"
"""Comma-separated entry-point names that are not loaded (for tests and trouble)."""


@dataclass(frozen=True)
class PluginInfo:
    """Where a plugin comes from: entry-point name, distribution and version."""

    name: str
    distribution: str
    version: str
    requires_core: str = ""  # the repac requirement the distribution declares

    def __str__(self) -> str:
        return f"{self.distribution} {self.version}"


@dataclass(frozen=True)
class PluginFailure:
    """A plugin that could not be loaded, and why."""

    plugin: PluginInfo
    reason: str


#: What pluggy can take as a hook implementation when it is a module attribute.
_HOOKABLE = (types.FunctionType, types.MethodType, staticmethod, classmethod)


class _PluginManager(pluggy.PluginManager):
    def parse_hookimpl_opts(self, plugin: object, name: str) -> pluggy.HookimplOpts | None:
        # pluggy looks at every attribute of a plugin with inspect.getattr_static (some us each);
        # most names in a plugin module are its imports, which can never be hooks.
        if isinstance(plugin, types.ModuleType) and not isinstance(plugin.__dict__.get(name), _HOOKABLE):
            return None
        return super().parse_hookimpl_opts(plugin, name)


def make_plugin_manager() -> pluggy.PluginManager:
    """A fresh plugin manager knowing repac's hookspecs (no plugins loaded yet)."""
    manager = _PluginManager("repac")
    manager.add_hookspecs(hookspecs)
    return manager


_NAME = re.compile(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)")
_PLAIN_SPECIFIER = re.compile(r"\s*\(?\s*([<>=!~0-9., ]*?)\s*\)?\s*")


def _core_requirement(requires: Iterable[str]) -> str:
    """The specifier of the ``repac`` requirement that applies here ("" when there is none).

    Parsed by ``packaging`` (extras, markers, every PEP 508 form) once a line names
    repac; a line that is only ``repac`` and a version list is read without it, and
    other distributions' lines only have their name looked at, so start-up does not
    import packaging for the usual plugin.
    """
    for text in requires:
        name = _NAME.match(text)
        if name is None or re.sub(r"[-_.]+", "-", name[1]).lower() != "repac":
            continue
        plain = _PLAIN_SPECIFIER.fullmatch(text, name.end())
        if plain is not None:
            return plain[1].replace(" ", "")
        specifier = _parsed_core_requirement(text)
        if specifier is not None:
            return specifier
    return ""


def _parsed_core_requirement(text: str) -> str | None:
    """The specifier of a ``repac[...] ...; marker`` line, or None when its marker excludes it here
    (an optional extra's requirement, another Python or platform)."""
    from packaging.requirements import InvalidRequirement, Requirement

    try:
        requirement = Requirement(text)
    except InvalidRequirement as error:
        return f"invalid: {text!r}: {str(error).splitlines()[0]}"
    if requirement.marker is not None and not requirement.marker.evaluate({"extra": ""}):
        return None
    return str(requirement.specifier)


def discover(group: str = ENTRY_POINT_GROUP) -> Iterable[tuple[metadata.EntryPoint, PluginInfo]]:
    """Every entry point of ``group`` with the distribution that declares it."""
    disabled = {n.strip() for n in os.environ.get(DISABLE_ENV, "").split(",") if n.strip()}
    # entry_points() reads only each distribution's entry_points.txt, and keeps the first
    # copy of a distribution found twice; METADATA (slow to parse) is read once, and only
    # for the distributions that have a plugin.
    found = [(ep, _plugin_info(ep)) for ep in metadata.entry_points(group=group) if ep.name not in disabled]
    # Sorted by distribution name, so that which of two clashing plugins wins never
    # depends on the order the file system lists them in.
    found.sort(key=lambda item: item[1].distribution.lower())
    return found


def _plugin_info(ep: metadata.EntryPoint) -> PluginInfo:
    dist = ep.dist
    if dist is None:  # an entry point always comes from a distribution here (metadata.entry_points)
        raise ValueError(f"entry point {ep.name!r} belongs to no distribution")
    name, version, requires = _headers(dist)
    if requires is None:  # none declared, or an egg-info that keeps them in requires.txt
        requires = list(dist.requires or ())
    return PluginInfo(ep.name, name or "?", version or "", _core_requirement(requires))


def _headers(dist: metadata.Distribution) -> tuple[str | None, str | None, list[str] | None]:
    """Name, Version and Requires-Dist from the header of the core metadata.

    ``dist.metadata`` runs the whole file through the email parser (some 40 us a
    distribution); these three fields are single-line headers, read here line by line.
    """
    text = dist.read_text("METADATA") or dist.read_text("PKG-INFO") or ""
    name = version = requires = None
    for line in text.splitlines():
        if not line:  # the end of the header
            break
        key, _, value = line.partition(":")
        key, value = key.lower(), value.strip()
        if key == "name":
            name = value
        elif key == "version":
            version = value
        elif key == "requires-dist":
            requires = [*(requires or ()), value]
    return name, version, requires


def load_plugins(manager: pluggy.PluginManager, builtins: Iterable[ModuleType] = (),
                 group: str = ENTRY_POINT_GROUP) -> tuple[dict[str, PluginInfo], list[PluginFailure]]:
    """Register the built-in modules and every installed plugin, each in isolation."""
    loaded: dict[str, PluginInfo] = {}
    failures: list[PluginFailure] = []
    for module in builtins:
        manager.register(module, name=f"builtin:{module.__name__}")
        loaded[f"builtin:{module.__name__}"] = BUILTIN
    for ep, info in discover(group):
        reason = _load_one(manager, ep, info)
        if reason:
            failures.append(PluginFailure(info, reason))
        else:
            loaded[_plugin_name(info)] = info
    return loaded, failures


def _plugin_name(info: PluginInfo) -> str:
    return f"{info.distribution}:{info.name}"


def _load_one(manager: pluggy.PluginManager, ep: metadata.EntryPoint, info: PluginInfo) -> str | None:
    problem = check_core_version(info)
    if problem:
        return problem
    try:
        plugin = ep.load()
    except Exception as error:  # noqa: BLE001 - any import failure is the plugin's
        return f"cannot import {ep.value!r}: {type(error).__name__}: {error}"
    try:
        manager.register(plugin, name=_plugin_name(info))
    except pluggy.PluginValidationError as error:
        return f"bad hook: {error}"
    except ValueError as error:  # the same module registered twice
        return str(error)
    return None


def core_version() -> str:
    """The installed version of the ``repac`` distribution ("" when run from a bare checkout)."""
    try:
        return metadata.version("repac")
    except metadata.PackageNotFoundError:
        return ""


BUILTIN = PluginInfo("builtin", "repac", core_version())


def check_core_version(info: PluginInfo) -> str | None:
    """Why the installed core does not satisfy the plugin's requirement, or None."""
    if not info.requires_core:
        return None
    return _core_problem(info.requires_core, BUILTIN.version)


_RELEASE = re.compile(r"\d+(\.\d+)*")
_PLAIN_CLAUSE = re.compile(r"\s*(>=|<=|==|!=|<|>)\s*(\d+(?:\.\d+)*)\s*")
_COMPARE = {">=": operator.ge, "<=": operator.le, "==": operator.eq, "!=": operator.ne,
            "<": operator.lt, ">": operator.gt}


def _plain_release_allows(requirement: str, version: str) -> bool | None:
    """Whether a plain release satisfies plain-release clauses, or None for packaging to decide.

    For such clauses, and a version without pre-, post-, dev- or local parts, PEP 440
    comparison is comparison of the zero-padded release tuples; this spares start-up
    the import of packaging.specifiers (about 4 ms).
    """
    matched = [_PLAIN_CLAUSE.fullmatch(c) for c in requirement.split(",")]
    clauses = [c for c in matched if c is not None]
    if not _RELEASE.fullmatch(version) or len(clauses) != len(matched):
        return None
    width = max(len(c[2].split(".")) for c in clauses) + len(version.split("."))
    have = _release(version, width)
    return all(_COMPARE[c[1]](have, _release(c[2], width)) for c in clauses)


def _release(text: str, width: int) -> tuple[int, ...]:
    parts = [int(p) for p in text.split(".")]
    return tuple(parts + [0] * (width - len(parts)))


@functools.cache
def _core_problem(requirement: str, version: str) -> str | None:
    allowed = _plain_release_allows(requirement, version) if version else None
    if allowed is not None:
        return None if allowed else f"needs repac{requirement}, installed is {version}"
    from packaging.specifiers import InvalidSpecifier, SpecifierSet

    if requirement.startswith("invalid: "):
        return f"invalid repac requirement {requirement[len('invalid: '):]}"
    try:
        specifier = SpecifierSet(requirement)
    except InvalidSpecifier:
        return f"invalid repac requirement {requirement!r}"
    if version and not specifier.contains(version, prereleases=True):
        return f"needs repac{requirement}, installed is {version}"
    return None


def call_each(manager: pluggy.PluginManager, hook_name: str,
              make_register: Callable[[str], Callable[..., Any]]) -> list[tuple[str, Exception]]:
    """Call a registration hook plugin by plugin, each with its own ``register``.

    Returns the plugins whose hook raised, with the error, so that the caller can
    report them; the other plugins' registrations stand.
    """
    failed: list[tuple[str, Exception]] = []
    for impl in getattr(manager.hook, hook_name).get_hookimpls():  # in registration order
        try:
            impl.function(register=make_register(impl.plugin_name))
        except Exception as error:  # noqa: BLE001 - reported against the plugin
            failed.append((impl.plugin_name, error))
    return failed

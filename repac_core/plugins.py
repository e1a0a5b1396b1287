"""Finding and loading plugins: the ``repac`` entry-point group and pluggy.

Each entry point is loaded on its own, so an import error or a hook with a wrong
signature is reported against that plugin's distribution while the rest load.
"""

from __future__ import annotations

import importlib.metadata as metadata
import os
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


def make_plugin_manager() -> pluggy.PluginManager:
    """A fresh plugin manager knowing repac's hookspecs (no plugins loaded yet)."""
    manager = pluggy.PluginManager("repac")
    manager.add_hookspecs(hookspecs)
    return manager


def _core_requirement(dist: metadata.Distribution) -> str:
    for requirement in dist.requires or ():
        head = requirement.split(";")[0].strip()
        name = head.split("[")[0]
        for sep in "<>=!~ (":
            name = name.split(sep)[0]
        if name.strip().lower() == "repac":
            return head[len(name):].strip().strip("()")
    return ""


def discover(group: str = ENTRY_POINT_GROUP) -> Iterable[tuple[metadata.EntryPoint, PluginInfo]]:
    """Every entry point of ``group`` with the distribution that declares it."""
    disabled = {n.strip() for n in os.environ.get(DISABLE_ENV, "").split(",") if n.strip()}
    seen: set[str] = set()
    # Sorted by distribution name, so that which of two clashing plugins wins never
    # depends on the order the file system lists them in.
    for dist in sorted(metadata.distributions(), key=lambda d: (d.metadata["Name"] or "").lower()):
        dist_name = dist.metadata["Name"] or "?"
        for ep in dist.entry_points:
            if ep.group != group or ep.name in disabled or (dist_name, ep.name) in seen:
                continue
            seen.add((dist_name, ep.name))
            yield ep, PluginInfo(ep.name, dist_name, dist.version, _core_requirement(dist))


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
    from packaging.specifiers import InvalidSpecifier, SpecifierSet

    version = core_version()
    try:
        specifier = SpecifierSet(info.requires_core)
    except InvalidSpecifier:
        return f"invalid repac requirement {info.requires_core!r}"
    if version and not specifier.contains(version, prereleases=True):
        return f"needs repac{info.requires_core}, installed is {version}"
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

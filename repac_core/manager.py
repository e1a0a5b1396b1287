"""The skills manager: loads plugins, validates what they register, reports.

At start-up every installed plugin registers its skills, robots, flow styles,
planners and services. Each contribution is checked as it arrives; a bad one is
reported with the plugin's distribution, version and reason, and everything else
still loads.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import pluggy

from . import builtin
from .composite import CompositeSkill, Flow
from .config import unknown_key
from .context import SkillContext
from .description import SkillDescription
from .errors import DescriptionError, PluginError, RepacError, UnknownSkillError
from .events import StatusEvent
from .plugins import BUILTIN, PluginInfo, call_each, load_plugins, make_plugin_manager
from .skill import PrimitiveSkill, Skill

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ReportRow:
    """One line of the load report."""

    kind: str  # "skill", "robot", "flow style", "planner", "service" or "plugin"
    name: str
    distribution: str
    version: str
    status: str  # "loaded" or "failed"
    reason: str = ""


@dataclass
class LoadReport:
    """What loaded and what did not, and why."""

    rows: list[ReportRow] = field(default_factory=list)

    @property
    def failures(self) -> list[ReportRow]:
        return [r for r in self.rows if r.status != "loaded"]

    @property
    def ok(self) -> bool:
        return not self.failures

    def format(self) -> str:
        """The report as an aligned text table (``repac skills list``)."""
        header = ("KIND", "NAME", "DISTRIBUTION", "VERSION", "STATUS", "REASON")
        lines = [header] + [(r.kind, r.name, r.distribution, r.version, r.status, r.reason)
                            for r in self.rows]
        widths = [max(len(line[i]) for line in lines) for i in range(5)]
        return "\n".join("  ".join(c.ljust(w) for c, w in zip(line[:5], widths)) + "  " + line[5]
                         for line in lines).rstrip()


@dataclass(frozen=True)
class Registered:
    """Something a plugin registered, stamped with the plugin it came from."""

    name: str
    value: Any
    plugin: PluginInfo


@dataclass(frozen=True)
class Built:
    """What a component factory may use: the components built before it, and the manager."""

    services: dict[str, Any]
    manager: SkillsManager


class SkillsManager:
    """Holds every registered skill, robot, flow style, planner and service.

    ``installed=False`` loads no entry points: only the built-ins and the modules
    passed as ``plugins`` (how skill authors test their own skills in isolation).
    """

    def __init__(self, plugins: Iterable[Any] = (), *, installed: bool = True) -> None:
        self.plugin_manager: pluggy.PluginManager = make_plugin_manager()
        self.report = LoadReport()
        self.skills: dict[str, Registered] = {}
        self.robots: dict[str, Registered] = {}
        self.flow_styles: dict[str, Registered] = {}
        self.planners: dict[str, Registered] = {}
        self.services: dict[str, Registered] = {}
        self._extra = list(plugins)
        self._installed = installed

    # -- loading -----------------------------------------------------------------
    def load(self) -> LoadReport:
        """Load the plugins and let each register; returns (and keeps) the report."""
        builtins: list[ModuleType] = [builtin]
        if self._installed:
            plugins, failures = load_plugins(self.plugin_manager, builtins)
        else:
            plugins, failures = load_plugins(self.plugin_manager, builtins, group="repac.none")
        for index, extra in enumerate(self._extra):
            name = getattr(extra, "__name__", f"plugin{index}")
            self.plugin_manager.register(extra, name=f"extra:{name}")
            plugins[f"extra:{name}"] = PluginInfo(name, name, "")
        for failure in failures:
            self._row("plugin", failure.plugin.name, failure.plugin, failure.reason)
        self._plugins = plugins
        self._collect("repac_register_flow_styles", "flow style", self._add_flow_style)
        self._collect("repac_register_skills", "skill", self._add_skill)
        self._collect("repac_register_robots", "robot", self._named(self.robots, "robot"))
        self._collect("repac_register_planners", "planner", self._named(self.planners, "planner"))
        self._collect("repac_register_services", "service", self._named(self.services, "service"))
        self._check_composites()
        for row in self.report.failures:  # `repac -v ...` shows them; `repac skills list` always does
            log.info("%s %s (%s %s) failed to load: %s", row.kind, row.name, row.distribution, row.version, row.reason)
        log.debug("loaded %d plugin(s), %d skill(s)", len(plugins), len(self.skills))
        return self.report

    def _row(self, kind: str, name: str, plugin: PluginInfo, reason: str = "") -> None:
        status = "failed" if reason else "loaded"
        reason = "; ".join(line.strip() for line in reason.splitlines() if line.strip())
        self.report.rows.append(ReportRow(kind, name, plugin.distribution, plugin.version, status, reason))

    def _collect(self, hook: str, kind: str, add: Callable[[PluginInfo, Any, Any], None]) -> None:
        def make_register(plugin_name: str) -> Callable[..., None]:
            plugin = self._plugins.get(plugin_name, BUILTIN)

            def register(item: Any, value: Any = None) -> None:
                try:
                    add(plugin, item, value)
                except (RepacError, TypeError, ValueError) as error:
                    self._row(kind, _label(item), plugin, str(error))

            return register

        for plugin_name, error in call_each(self.plugin_manager, hook, make_register):
            plugin = self._plugins.get(plugin_name, BUILTIN)
            self._row("plugin", plugin.name, plugin, f"{hook} raised {type(error).__name__}: {error}")

    def _add_skill(self, plugin: PluginInfo, cls: Any, _: Any) -> None:
        if not (isinstance(cls, type) and issubclass(cls, Skill)) or cls in (Skill, PrimitiveSkill, CompositeSkill):
            raise PluginError(f"{cls!r} is not a PrimitiveSkill or CompositeSkill subclass")
        description = getattr(cls, "description", None)
        if not isinstance(description, SkillDescription):
            raise PluginError(f"{cls.__name__} has no SkillDescription in 'description'")
        description.validate()
        if issubclass(cls, CompositeSkill):
            self._resolve_flow(cls)
        existing = self.skills.get(description.name)
        if existing:
            raise PluginError(f"duplicate skill name {description.name!r}: already registered by "
                              f"{existing.plugin}, also by {plugin}")
        self.skills[description.name] = Registered(description.name, cls, plugin)
        self._row("skill", description.name, plugin)

    def _resolve_flow(self, cls: type[CompositeSkill]) -> None:
        name = cls.description.name
        spec = cls.flow
        if isinstance(spec, dict):
            style = self.flow_styles.get(spec.get("style", ""))
            if style is None:
                raise DescriptionError(name, "flow.style", f"unknown flow style {spec.get('style')!r} "
                                       f"(registered: {', '.join(self.flow_styles)})")
            cls.flow = style.value.from_spec({k: v for k, v in spec.items() if k != "style"})
        try:
            cls.resolved_flow().validate(cls)
        except (ValueError, RepacError) as error:
            raise DescriptionError(name, "flow", str(error)) from error

    def _add_flow_style(self, plugin: PluginInfo, cls: Any, _: Any) -> None:
        if not (isinstance(cls, type) and issubclass(cls, Flow) and cls.style):
            raise PluginError(f"{cls!r} is not a Flow subclass with a 'style' name")
        if cls.style in self.flow_styles:
            raise PluginError(f"duplicate flow style {cls.style!r}: already registered by "
                              f"{self.flow_styles[cls.style].plugin}, also by {plugin}")
        self.flow_styles[cls.style] = Registered(cls.style, cls, plugin)
        self._row("flow style", cls.style, plugin)

    def _named(self, table: dict[str, Registered], kind: str) -> Callable[[PluginInfo, Any, Any], None]:
        def add(plugin: PluginInfo, name: Any, factory: Any) -> None:
            if not isinstance(name, str) or not name or not callable(factory):
                raise PluginError(f"register({name!r}, factory): needs a name and a callable factory")
            if name in table:
                raise PluginError(f"duplicate {kind} name {name!r}: already registered by "
                                  f"{table[name].plugin}, also by {plugin}")
            table[name] = Registered(name, factory, plugin)
            self._row(kind, name, plugin)

        return add

    def _check_composites(self) -> None:
        """A composite whose subordinate skills are not installed cannot load."""
        changed = True
        while changed:  # removing one composite may strand another
            changed = False
            for name, entry in list(self.skills.items()):
                cls = entry.value
                if not issubclass(cls, CompositeSkill):
                    continue
                missing = sorted(cls.resolved_flow().children() - set(self.skills))
                if missing:
                    del self.skills[name]
                    self.report.rows = [r for r in self.report.rows
                                        if not (r.kind == "skill" and r.name == name and r.status == "loaded")]
                    self._row("skill", name, entry.plugin,
                              f"needs skill(s) not installed: {', '.join(missing)}")
                    changed = True

    # -- use ---------------------------------------------------------------------
    def skill_class(self, name: str) -> type[Skill]:
        entry = self.skills.get(name)
        if entry is None:
            raise UnknownSkillError(name, list(self.skills))
        return entry.value

    def describe(self, name: str) -> SkillDescription:
        """The description of a registered skill (the skill is not run)."""
        return self.skill_class(name).description

    def create(self, name: str, context: SkillContext | None = None) -> Skill:
        """A new instance of the named skill, in ``context`` (or a fresh one)."""
        context = context or self.context()
        return self.skill_class(name)(context)

    def context(self, robot: Any = None, services: dict[str, Any] | None = None) -> SkillContext:
        """A context whose skills create their children through this manager."""
        observers: list[Callable[[StatusEvent], None]] = [self._publish_status] if self.plugin_manager.hook.repac_skill_status.get_hookimpls() else []
        return SkillContext(robot=robot, factory=self.create, services=dict(services or {}),
                            observers=observers)

    def _publish_status(self, event: StatusEvent) -> None:
        self.plugin_manager.hook.repac_skill_status(event=event)

    def make_robot(self, name: str, config: dict[str, Any] | None = None) -> Any:
        """Build the named robot with its factory."""
        entry = self.robots.get(name)
        if entry is None:
            raise RepacError(f"unknown robot {name!r} (registered: {', '.join(self.robots) or 'none'})")
        known = getattr(entry.value, "keys", None)  # the factory's declared [robot] keys, if it declares them
        problem = None if known is None else unknown_key(config or {}, ["name", *known])
        if problem:
            raise RepacError(f"robot {name!r}: {problem}")
        return entry.value(dict(config or {}))

    def make_service(self, name: str, config: dict[str, Any] | None = None,
                     services: dict[str, Any] | None = None) -> Any:
        """Build the named component from its configuration and the services built so far."""
        entry = self.services.get(name)
        if entry is None:
            raise RepacError(f"unknown component {name!r} (registered: {', '.join(self.services) or 'none'})")
        return entry.value(dict(config or {}), Built(dict(services or {}), self))


def _label(item: Any) -> str:
    if isinstance(item, str):
        return item
    description = getattr(item, "description", None)
    if isinstance(description, SkillDescription) and isinstance(description.name, str):
        return description.name
    return getattr(item, "__name__", repr(item))

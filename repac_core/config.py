"""The application configuration (``repac.toml``): robot, expansion stage, components.

::

    [application]
    name = "lego-cell"
    stage = 1                 # 1 action plans, 2 + blackboard, 3 + knowledge base and planner

    [robot]
    name = "mujoco_cell"      # a robot registered by a plugin; other keys go to its factory

    [components.blackboard]   # stage 2 and 3 only; each table goes to the component's factory
    path = "repac-state.sqlite"

    [record]                  # the execution record (repac_core.record)
    path = "repac-record.sqlite"

    [watchdog]                # time limits of acting states, in seconds (repac_core.limits)
    stopping = 5.0

The files a configuration names (the domain, the symbol map, the refresh plan) are
relative to the configuration file's folder, so that ``--config`` works from any working
directory; the state it writes (``components.blackboard.path``, ``components.planner.workdir``)
is relative to the working directory. ``$REPAC_CONFIG`` names the configuration file the
commands use when no ``--config`` is given (else ``./repac.toml`` if present).

Each stage is switched on here, never by editing skills: a stage-1 application
has no components, so no blackboard, knowledge-base or planner code is loaded.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ConfigError
from .files import toml_problem
from .limits import WatchdogConfig, parse_watchdog

#: The components each expansion stage adds to the one before.
STAGE_COMPONENTS: dict[int, frozenset[str]] = {
    1: frozenset(),
    2: frozenset({"blackboard"}),
    3: frozenset({"blackboard", "knowledge_base", "planner"}),
}
#: Components a stage may add to those it needs: a stage-2 application may configure the
#: knowledge base (domain and symbol map, no planner) so that every skill's preconditions are
#: checked, and its effects applied, through the symbol map, and plans can be dry-run.
STAGE_OPTIONAL: dict[int, frozenset[str]] = {2: frozenset({"knowledge_base"})}
DEFAULT_FILE = "repac.toml"
#: The environment variable naming the default configuration file.
CONFIG_ENV = "REPAC_CONFIG"
_SECTIONS = ("application", "robot", "components", "record", "watchdog")


@dataclass(frozen=True)
class Key:
    """One configuration key: its dotted path, type, default and meaning.

    :data:`KEYS` is read by :func:`parse_config` (the ``[application]`` keys and their
    defaults) and rendered by the documentation's configuration reference, so the keys
    are written down once. The component keys are checked by each component's factory;
    the docs' tests check that the factories accept exactly the keys listed here.
    """

    path: str
    type: str
    default: Any
    meaning: str
    #: a file the application reads: relative to the configuration file's folder
    relative: bool = False


#: Every key of ``repac.toml`` that repac itself reads (a robot's own keys are its plugin's).
KEYS: tuple[Key, ...] = (
    Key("application.name", "str", "repac", "the application's name, shown in reports"),
    Key("application.stage", "int", 1, "the expansion stage: 1 action plans, 2 adds the blackboard, "
        "3 the knowledge base and the planner"),
    Key("robot.name", "str", None, "a robot registered by a plugin (`repac skills list` shows them); "
        "the other keys of `[robot]` go to its factory"),
    Key("components.blackboard.path", "str", "repac-state.sqlite", "the SQLite file the blackboard "
        "writes every transaction to; `:memory:` keeps nothing"),
    Key("components.blackboard.aliases", "table", {}, "per skill, its object parameter names -> "
        "the names on the board"),
    Key("components.blackboard.subtypes", "table", {}, "object type -> parent type, so that a skill's "
        "`location` object accepts a `storage_slot`"),
    Key("components.knowledge_base.domain", "str", None, "the PDDL domain file (parsed with tarski); "
        "the knowledge base is optional at stage 2 (no planner): it checks every skill's preconditions "
        "and applies its effects through the symbol map, and `repac run --dry-run` uses it", True),
    Key("components.knowledge_base.symbols", "str", None, "the symbol map (YAML): blackboard "
        "objects -> PDDL objects and atoms", True),
    Key("components.knowledge_base.facts", "list", [], "static atoms true in every state, as PDDL "
        "literals (\"(connected a b)\"), added to the symbol map's own"),
    Key("components.planner.actions", "table", {}, "the action table: per PDDL action name, the `skill` "
        "that carries it out, its `parameters` (PDDL parameter -> skill parameter), constant "
        "`values` and planning `types` (PDDL parameter -> a type narrower than the skill's object "
        "type, which `repac domain generate` writes); an action whose name is a skill's needs no entry"),
    Key("components.planner.backend", "str", "fast_downward", "the planner backend (a registered planner)"),
    Key("components.planner.timeout", "float", 60.0, "seconds the backend may search"),
    Key("components.planner.workdir", "str", None, "where the PDDL problem files are written "
        "(default: a temporary folder, removed when the application closes)"),
    Key("components.planner.refresh", "str", None, "a plan run to look at the world again before "
        "replanning", True),
    Key("components.planner.attempts", "int", 3, "how often a mission is planned before it is given up"),
    Key("watchdog.starting", "float or false", None, "seconds every skill may stay in STARTING at a stretch "
        "before the watchdog aborts it (default: no limit, the work takes what it takes); false: no limit"),
    Key("watchdog.execute", "float or false", None, "seconds every skill may stay in EXECUTE at a stretch "
        "before the watchdog aborts it (default: no limit, the work takes what it takes); false: no limit"),
    Key("watchdog.completing", "float or false", None, "seconds every skill may stay in COMPLETING at a stretch "
        "before the watchdog aborts it (default: no limit, the work takes what it takes); false: no limit"),
    Key("watchdog.holding", "float or false", 10.0, "seconds every skill may stay in HOLDING at a stretch "
        "(it only reacts to a command); false: no limit"),
    Key("watchdog.unholding", "float or false", 10.0, "seconds every skill may stay in UNHOLDING at a stretch "
        "(it only reacts to a command); false: no limit"),
    Key("watchdog.stopping", "float or false", 10.0, "seconds every skill may stay in STOPPING at a stretch "
        "(it only reacts to a command); false: no limit"),
    Key("watchdog.aborting", "float or false", 5.0, "seconds every skill may stay in ABORTING at a stretch "
        "(it only reacts to a command); false: no limit"),
    Key("watchdog.clearing", "float or false", 10.0, "seconds every skill may stay in CLEARING at a stretch "
        "(it only reacts to a command); false: no limit"),
    Key("watchdog.resetting", "float or false", None, "seconds every skill may stay in RESETTING "
        "(default: no limit); false: no limit"),
    Key("watchdog.skills", "table", {}, "per skill name, a table of the same state keys: "
        "`[watchdog.skills.move_linear]` `execute = 30.0`; it wins over the skill's own `time_limits`, "
        "which win over the keys above"),
    Key("record.path", "str", None, "the SQLite file of the execution record (`repac trace`); by default "
        "the blackboard's file at stage 2 and 3, and no record at stage 1"),
    Key("record.enabled", "bool", True, "`false` keeps no execution record (and `--resume` cannot work)"),
    Key("record.checkpoints", "bool", True, "`false` saves no robot state with the record (a robot that can "
        "save one, like the simulated cell: about 50 us and 1 kB a step); `--resume` then goes on from the "
        "world as it is"),
)


def section_keys(section: str) -> dict[str, Key]:
    """The keys directly under ``section`` (``"application"``), by their last name."""
    prefix = section + "."
    return {k.path[len(prefix):]: k for k in KEYS if k.path.startswith(prefix) and "." not in k.path[len(prefix):]}


@dataclass(frozen=True)
class AppConfig:
    name: str = "repac"
    stage: int = 1
    robot: str | None = None
    robot_config: dict[str, Any] = field(default_factory=dict)
    components: dict[str, dict[str, Any]] = field(default_factory=dict)
    source: str = "<defaults>"
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)
    record_path: str | None = None
    record_enabled: bool = True
    record_checkpoints: bool = True


def default_config_file() -> Path | None:
    """The configuration the commands use without ``--config``: ``$REPAC_CONFIG``, else
    ``./repac.toml`` if it exists, else none (the defaults)."""
    named = os.environ.get(CONFIG_ENV)
    if named:
        if not Path(named).is_file():
            raise ConfigError(named, "", f"no such file (named by ${CONFIG_ENV})")
        return Path(named)
    return Path(DEFAULT_FILE) if Path(DEFAULT_FILE).is_file() else None


def load_config(path: str | Path) -> AppConfig:
    """Read and check a configuration file; errors name the file and the key (or the line).

    The files it names are resolved against the file's folder (:attr:`Key.relative`)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise ConfigError(str(path), "", f"cannot read: {error.strerror or error}") from error
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(str(path), *toml_problem(error)) from error
    return parse_config(resolve_paths(data, path.parent), str(path))


def resolve_paths(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """``data`` with its relative file keys (:attr:`Key.relative`) made relative to ``folder``."""
    for key in KEYS:
        if not key.relative:
            continue
        *tables, name = key.path.split(".")
        section: Any = data
        for table in tables:
            section = section.get(table) if isinstance(section, dict) else None
        if isinstance(section, dict) and isinstance(section.get(name), str):
            section[name] = str(folder / section[name])  # an absolute path stays as it is
    return data


def unknown_key(given: Iterable[str], known: Iterable[str]) -> str | None:
    """What is wrong with the first key of ``given`` not in ``known`` (naming the known ones), or None."""
    known = list(known)
    for key in given:
        if key not in known:
            return f"unknown key {key!r} (keys: {', '.join(known) or 'none'})"
    return None


def parse_config(data: dict[str, Any], source: str = "<config>") -> AppConfig:
    def fail(key: str, problem: str) -> ConfigError:
        return ConfigError(source, key, problem)

    for key in data:
        if key not in _SECTIONS:
            raise fail(key, f"unknown section (sections: {', '.join(_SECTIONS)})")
    app = _table(data, "application", fail)
    known = section_keys("application")
    for key in app:
        if key not in known:
            raise fail(f"application.{key}", f"unknown key (keys: {', '.join(known)})")
    stage = app.get("stage", known["stage"].default)
    if isinstance(stage, bool) or stage not in STAGE_COMPONENTS:
        raise fail("application.stage", f"must be 1, 2 or 3, got {stage!r}")
    name = app.get("name", known["name"].default)
    if not isinstance(name, str):
        raise fail("application.name", "must be a string")
    robot = dict(_table(data, "robot", fail))
    robot_name = robot.pop("name", None)
    if robot and robot_name is None:
        raise fail("robot.name", "missing: name the robot the other keys configure")
    if robot_name is not None and not isinstance(robot_name, str):
        raise fail("robot.name", "must be a string")
    components = _table(data, "components", fail)
    needed = STAGE_COMPONENTS[stage]
    allowed = needed | STAGE_OPTIONAL.get(stage, frozenset())
    for component, settings in components.items():
        if component not in allowed:
            raise fail(f"components.{component}", f"not part of stage {stage} "
                       f"(stage {stage} components: {', '.join(sorted(allowed)) or 'none'})")
        if not isinstance(settings, dict):
            raise fail(f"components.{component}", "must be a table")
    for component in sorted(needed - set(components)):
        raise fail(f"components.{component}", f"missing: stage {stage} needs it")
    watchdog = parse_watchdog(data.get("watchdog", {}), fail)
    record_path, record_enabled, checkpoints = _record(_table(data, "record", fail), fail)
    return AppConfig(name, stage, robot_name, robot, {k: dict(v) for k, v in components.items()}, source,
                     watchdog, record_path, record_enabled, checkpoints)


def _record(table: dict[str, Any], fail: Any) -> tuple[str | None, bool, bool]:
    """The ``[record]`` keys: where the execution record goes, and whether there is one."""
    known = section_keys("record")
    for key in table:
        if key not in known:
            raise fail(f"record.{key}", f"unknown key (keys: {', '.join(known)})")
    path, enabled = table.get("path"), table.get("enabled", True)
    if path is not None and (not isinstance(path, str) or not path):
        raise fail("record.path", "must be a file path")
    for key in ("enabled", "checkpoints"):
        if not isinstance(table.get(key, True), bool):
            raise fail(f"record.{key}", f"must be true or false, got {table[key]!r}")
    return path, enabled, table.get("checkpoints", True)


def _table(data: dict[str, Any], key: str, fail: Any) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise fail(key, "must be a table")
    return value

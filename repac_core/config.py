"""The application configuration (``repac.toml``): robot, expansion stage, components.

::

    [application]
    name = "lego-cell"
    stage = 1                 # 1 action plans, 2 + blackboard, 3 + knowledge base and planner

    [robot]
    name = "mujoco_cell"      # a robot registered by a plugin; other keys go to its factory

    [components.blackboard]   # stage 2 and 3 only; each table goes to the component's factory
    path = "repac-state.sqlite"

    [watchdog]                # time limits of acting states, in seconds (repac_core.limits)
    stopping = 5.0

Each stage is switched on here, never by editing skills: a stage-1 application
has no components, so no blackboard, knowledge-base or planner code is loaded.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ConfigError
from .limits import WatchdogConfig, parse_watchdog

#: The components each expansion stage adds to the one before.
STAGE_COMPONENTS: dict[int, frozenset[str]] = {
    1: frozenset(),
    2: frozenset({"blackboard"}),
    3: frozenset({"blackboard", "knowledge_base", "planner"}),
}
DEFAULT_FILE = "repac.toml"


@dataclass(frozen=True)
class AppConfig:
    name: str = "repac"
    stage: int = 1
    robot: str | None = None
    robot_config: dict[str, Any] = field(default_factory=dict)
    components: dict[str, dict[str, Any]] = field(default_factory=dict)
    source: str = "<defaults>"
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)


def load_config(path: str | Path) -> AppConfig:
    """Read and check a configuration file; errors name the file and the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise ConfigError(str(path), "-", f"cannot read: {error.strerror or error}") from error
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(str(path), "-", f"not valid TOML: {error}") from error
    return parse_config(data, str(path))


def parse_config(data: dict[str, Any], source: str = "<config>") -> AppConfig:
    def fail(key: str, problem: str) -> ConfigError:
        return ConfigError(source, key, problem)

    for key in data:
        if key not in ("application", "robot", "components", "watchdog"):
            raise fail(key, "unknown section (sections: application, robot, components, watchdog)")
    app = _table(data, "application", fail)
    for key in app:
        if key not in ("name", "stage"):
            raise fail(f"application.{key}", "unknown key (keys: name, stage)")
    stage = app.get("stage", 1)
    if isinstance(stage, bool) or stage not in STAGE_COMPONENTS:
        raise fail("application.stage", f"must be 1, 2 or 3, got {stage!r}")
    name = app.get("name", "repac")
    if not isinstance(name, str):
        raise fail("application.name", "must be a string")
    robot = dict(_table(data, "robot", fail))
    robot_name = robot.pop("name", None)
    if robot and robot_name is None:
        raise fail("robot.name", "missing: name the robot the other keys configure")
    if robot_name is not None and not isinstance(robot_name, str):
        raise fail("robot.name", "must be a string")
    components = _table(data, "components", fail)
    allowed = STAGE_COMPONENTS[stage]
    for component, settings in components.items():
        if component not in allowed:
            raise fail(f"components.{component}", f"not part of stage {stage} "
                       f"(stage {stage} components: {', '.join(sorted(allowed)) or 'none'})")
        if not isinstance(settings, dict):
            raise fail(f"components.{component}", "must be a table")
    for component in sorted(allowed - set(components)):
        raise fail(f"components.{component}", f"missing: stage {stage} needs it")
    watchdog = parse_watchdog(data.get("watchdog", {}), fail)
    return AppConfig(name, stage, robot_name, robot, {k: dict(v) for k, v in components.items()}, source,
                     watchdog)


def _table(data: dict[str, Any], key: str, fail: Any) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise fail(key, "must be a table")
    return value

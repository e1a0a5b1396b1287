"""Time limits of the acting states: what a skill declares and the configuration sets.

A limit is the longest time, in seconds, a skill may stay in one acting state at a
stretch (re-entering the state starts the clock again). The task controller's
watchdog (:mod:`repac_core.watchdog`) ends a skill that overruns it ABORTED. Where a
limit comes from, first match wins:

1. the configuration, for one skill: ``[watchdog.skills.NAME]``;
2. the skill class: ``time_limits = {"EXECUTE": 30.0}``;
3. the configuration, for every skill: ``[watchdog]``;
4. :data:`DEFAULT_LIMITS`: the states that only react to a command (hold, unhold,
   stop, abort, clear) get a few seconds; the working states (STARTING, EXECUTE,
   COMPLETING, RESETTING) have no limit unless one is declared, since how long the
   work takes depends on the work.

``False`` (configuration) or ``None`` (skill class) means no limit.

::

    [watchdog]                  # every skill
    stopping = 5.0
    [watchdog.skills.move_linear]
    execute = 30.0              # keys: the acting states in lower case
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .states import ACTING, State

#: Seconds each acting state may last by default; absent states have no limit.
DEFAULT_LIMITS: Mapping[State, float] = {
    State.HOLDING: 10.0, State.UNHOLDING: 10.0, State.STOPPING: 10.0, State.CLEARING: 10.0,
    State.ABORTING: 5.0,
}
_KEYS = {state.value.lower(): state for state in sorted(ACTING, key=str)}
Limits = dict[State, "float | None"]


def check_limits(declared: Mapping[Any, Any]) -> Limits:
    """A skill class's ``time_limits`` keyed by :class:`State`; ``ValueError`` says what is wrong."""
    out: Limits = {}
    for key, value in declared.items():
        state = _KEYS.get(str(getattr(key, "value", key)).lower())
        if state is None:
            raise ValueError(f"{key!r} is not an acting state "
                             f"(acting states: {', '.join(s.upper() for s in _KEYS)})")
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float) or value <= 0):
            raise ValueError(f"{state}: expected seconds > 0 or None, got {value!r}")
        out[state] = None if value is None else float(value)
    return out


def parse_watchdog(table: Any, fail: Callable[[str, str], Exception]) -> WatchdogConfig:
    """The ``[watchdog]`` table of a configuration; ``fail(key, problem)`` builds the error."""
    if not isinstance(table, dict):
        raise fail("watchdog", "must be a table")
    by_skill = table.get("skills", {})
    if not isinstance(by_skill, dict):
        raise fail("watchdog.skills", "must be a table of skill names")
    skills: dict[str, Limits] = {}
    for name, settings in by_skill.items():
        if not isinstance(settings, dict):
            raise fail(f"watchdog.skills.{name}", "must be a table of acting states")
        skills[name] = _states(settings, f"watchdog.skills.{name}", fail)
    defaults = _states({k: v for k, v in table.items() if k != "skills"}, "watchdog", fail, extra=", skills")
    return WatchdogConfig(defaults, skills)


def _states(settings: dict[str, Any], where: str, fail: Callable[[str, str], Exception],
            extra: str = "") -> Limits:
    out: Limits = {}
    for key, value in settings.items():
        state = _KEYS.get(key)
        if state is None:
            raise fail(f"{where}.{key}", f"unknown key (keys: {', '.join(_KEYS)}{extra})")
        if value is False:
            out[state] = None
        elif isinstance(value, bool) or not isinstance(value, int | float) or value <= 0:
            raise fail(f"{where}.{key}", f"expected seconds > 0, or false for no limit, got {value!r}")
        else:
            out[state] = float(value)
    return out


@dataclass(frozen=True)
class WatchdogConfig:
    """What a configuration's ``[watchdog]`` table says: limits for every skill and per skill."""

    defaults: Limits = field(default_factory=dict)
    skills: dict[str, Limits] = field(default_factory=dict)


class TimeLimits:
    """Resolves the limit of (skill, state), cached per skill class and name."""

    def __init__(self, config: WatchdogConfig | None = None, skills: Iterable[tuple[str, type]] = ()) -> None:
        self.config = config or WatchdogConfig()
        self._base: Limits = {**DEFAULT_LIMITS, **self.config.defaults}
        self._cache: dict[tuple[type, str], Limits] = {}
        #: Every state some skill has a limit for: entering another one needs no watching
        #: (a tuple: ``in`` compares identities first, where a set would hash a str Enum in Python).
        self.states: tuple[State, ...] = ()
        self._add(self._base)
        for limits in self.config.skills.values():
            self._add(limits)
        for name, cls in skills:  # the registered skills: so ``states`` is complete from the start
            self.of(cls, name)

    def of(self, cls: type, name: str) -> Limits:
        """All limits of skill class ``cls`` registered as ``name``."""
        key = (cls, name)
        limits = self._cache.get(key)
        if limits is None:
            declared = getattr(cls, "_time_limits", {})
            limits = {**self._base, **declared, **self.config.skills.get(name, {})}
            self._cache[key] = limits
            self._add(limits)
        return limits

    def _add(self, limits: Limits) -> None:
        more = {s for s, v in limits.items() if v is not None} - set(self.states)
        if more:
            self.states = tuple(sorted({*self.states, *more}, key=str))

    def limit(self, skill: Any, state: State) -> float | None:
        """Seconds ``skill`` may stay in ``state``, or None."""
        return self.of(type(skill), skill.description.name).get(state)

"""``wait`` pauses a plan; ``log`` writes a message. Neither moves the robot."""

from __future__ import annotations

import logging
import time

from repac_core import Param, PrimitiveSkill, SkillDescription

logger = logging.getLogger("repac.plan")


class WaitSkill(PrimitiveSkill):
    """Waits for a duration; time spent HELD does not count."""

    description = SkillDescription(
        name="wait",
        description="wait for the given duration before the plan goes on",
        parameters=(Param("duration", "float", unit="s", description="how long to wait"),),
        results=(Param("waited", "float", unit="s", description="time actually spent waiting"),),
    )
    cycle_time = 0.005

    def on_starting(self) -> bool:
        if self.parameters["duration"] < 0:
            raise ValueError("duration must not be negative")
        self.remaining = self.parameters["duration"]
        self.waited = 0.0
        self.last = time.monotonic()
        return True

    def _tick(self) -> None:
        now = time.monotonic()
        self.remaining -= now - self.last
        self.waited += now - self.last
        self.last = now

    def on_execute(self) -> bool:
        self._tick()
        return self.remaining <= 0

    def on_holding(self) -> bool:
        self._tick()
        return True

    def on_unholding(self) -> bool:
        self.last = time.monotonic()
        return True

    def on_completing(self) -> bool:
        self.results["waited"] = self.waited
        return True


class LogSkill(PrimitiveSkill):
    """Writes a message to the ``repac.plan`` logger and returns it."""

    description = SkillDescription(
        name="log",
        description="write a message to the log, for people following the plan",
        parameters=(Param("message", "str"), Param("level", "str", default="info")),
        results=(Param("message", "str"),),
    )

    def on_starting(self) -> bool:
        level = logging.getLevelName(self.parameters["level"].upper())
        if not isinstance(level, int):
            raise ValueError(f"unknown log level {self.parameters['level']!r}")
        self.level = level
        return True

    def on_execute(self) -> bool:
        logger.log(self.level, self.parameters["message"])
        return True

    def on_completing(self) -> bool:
        self.results["message"] = self.parameters["message"]
        return True

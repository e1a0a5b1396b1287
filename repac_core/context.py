"""What a running skill can reach: the robot, other skills, and optional services."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .errors import RepacError

if TYPE_CHECKING:
    from .events import Observer
    from .robot import Robot
    from .skill import Skill


@dataclass
class SkillContext:
    """Handed to every skill instance.

    ``services`` is how later expansion stages attach (a blackboard, a knowledge
    base) without the skill model importing them: a stage-1 application leaves it
    empty.
    """

    robot: Robot | None = None
    factory: Callable[[str, SkillContext], Skill] | None = None
    services: dict[str, Any] = field(default_factory=dict)
    observers: list[Observer] = field(default_factory=list)

    @property
    def participants(self) -> list[Any]:
        """Services that take part in every skill's STARTING and COMPLETING.

        A participant has ``starting(skill)`` and ``completing(skill)``; the
        blackboard (stage 2) and the knowledge base (stage 3) are participants.
        """
        return [s for s in self.services.values()
                if callable(getattr(s, "starting", None)) and callable(getattr(s, "completing", None))]

    def create(self, skill_name: str) -> Skill:
        """A fresh instance of the named skill sharing this context."""
        if self.factory is None:
            raise RepacError(f"no skills manager in this context to create {skill_name!r}")
        return self.factory(skill_name, self)

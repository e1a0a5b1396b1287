"""Status events: every state change of a skill, published to its observers."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .states import State


@dataclass(frozen=True, slots=True)
class StatusEvent:
    """One state change: which skill, from where to where, when, and why."""

    skill: str
    from_state: State
    to_state: State
    time: float
    detail: str = ""
    error: str | None = None

    def __str__(self) -> str:
        why = f" ({self.detail})" if self.detail else ""
        return f"{self.skill}: {self.from_state} -> {self.to_state}{why}"


Observer = Callable[[StatusEvent], None]
"""Called synchronously on every state change; keep it quick and non-blocking."""

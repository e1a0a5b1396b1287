"""Basic skills that need no robot: ``wait`` and ``log``."""

from .skills import LogSkill, WaitSkill

__all__ = ["LogSkill", "WaitSkill"]

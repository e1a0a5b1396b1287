"""The error the cell raises for requests it refuses before moving."""

from __future__ import annotations

from repac_core.errors import RobotError

__all__ = ["RobotError"]

"""The error the cell raises for bad requests, shared with the core when it exists."""

from __future__ import annotations

try:
    from repac_core.errors import RobotError
except ImportError:  # pragma: no cover - only while repac_core.errors is being written

    class RobotError(Exception):  # type: ignore[no-redef]
        """A robot request that cannot be carried out (bad input, unreachable pose).

        TODO: remove once ``repac_core.errors.RobotError`` is available everywhere.
        """


__all__ = ["RobotError"]

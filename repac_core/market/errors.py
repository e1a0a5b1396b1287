"""The marketplace's errors: each names the index, package, file or field at fault."""

from __future__ import annotations

from ..errors import RepacError


class MarketError(RepacError):
    """A marketplace operation was refused or failed; the index is as it was.

    Messages quote catalogue text (names, versions, requirements): they are made
    printable here, so no escape sequence from an index reaches the terminal.
    """

    def __init__(self, *args: object) -> None:
        from .text import printable

        super().__init__(*(printable(a) if isinstance(a, str) else a for a in args))


class PublishError(MarketError):
    """A package could not be published; names the package and why."""

    def __init__(self, package: str, problem: str) -> None:
        self.package, self.problem = package, problem
        super().__init__(f"cannot publish {package}: {problem}")


class CompatibilityError(MarketError):
    """A package does not fit this environment or robot; nothing was installed."""


class IntegrityError(MarketError):
    """A file in the index does not match its recorded hash, or the catalogue is corrupt."""

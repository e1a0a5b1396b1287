"""The marketplace's errors: each names the index, package, file or field at fault."""

from __future__ import annotations

from ..errors import RepacError


class MarketError(RepacError):
    """A marketplace operation was refused or failed; the index is as it was."""


class PublishError(MarketError):
    """A package could not be published; names the package and why."""

    def __init__(self, package: str, problem: str) -> None:
        self.package, self.problem = package, problem
        super().__init__(f"cannot publish {package}: {problem}")


class CompatibilityError(MarketError):
    """A package does not fit this environment or robot; nothing was installed."""


class IntegrityError(MarketError):
    """A file in the index does not match its recorded hash, or the catalogue is corrupt."""

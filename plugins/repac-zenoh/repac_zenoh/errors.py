"""The errors of the remote side; all are :class:`repac_core.RepacError`."""

from __future__ import annotations

from repac_core import RepacError


class RemoteError(RepacError):
    """A cell answered a request with an error (its message, as the cell wrote it)."""


class PayloadError(RemoteError):
    """A request's payload is malformed; names the key expression and the field."""

    def __init__(self, key: str, field: str, problem: str) -> None:
        self.key, self.field, self.problem = key, field, problem
        super().__init__(f"{key}: field {field!r}: {problem}")


class CellNotFound(RemoteError):
    """No cell of that name answered within the query timeout."""

    def __init__(self, name: str, timeout: float, endpoints: list[str]) -> None:
        self.name = name
        where = ", ".join(endpoints) or "the zenoh network"
        super().__init__(f"no repac cell {name!r} answered within {timeout:g} s on {where}")


class CellLost(RemoteError):
    """A cell's liveliness token went away (its process died or the link broke)."""

    def __init__(self, name: str, detail: str = "") -> None:
        self.name = name
        super().__init__(f"cell {name!r} lost" + (f": {detail}" if detail else ""))


class InputFileError(RepacError):
    """A plan or mission file given to a client cannot be read (nothing was sent)."""

    def __init__(self, kind: str, path: object, problem: str) -> None:
        self.kind, self.path = kind, path
        super().__init__(f"{kind} file {path}: {problem}")

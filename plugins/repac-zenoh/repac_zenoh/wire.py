"""What travels on the wire: JSON objects, checked field by field before anything acts on them.

A request payload is a JSON object; a reply is a JSON object too, or a zenoh error
reply whose payload is ``{"error": MESSAGE, "field": NAME}``. Values that JSON cannot
hold (numpy arrays, enums) are sent as lists or strings.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from .errors import PayloadError

#: the largest request payload a cell reads (bytes); larger ones are refused unread
MAX_PAYLOAD = 1 << 20


def _default(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if hasattr(value, "to_dict"):
        return value.to_dict()
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    return str(value)


def dumps(value: Any) -> bytes:
    return json.dumps(value, default=_default, separators=(",", ":")).encode()


def request(key: str, payload: bytes | None, fields: Mapping[str, type | tuple[type, ...]],
            required: tuple[str, ...] = ()) -> dict[str, Any]:
    """The checked request object: only ``fields``, of their types, ``required`` present."""
    if payload is None or payload == b"":
        data: Any = {}
    elif len(payload) > MAX_PAYLOAD:
        raise PayloadError(key, "payload", f"{len(payload)} bytes is more than the limit of {MAX_PAYLOAD}")
    else:
        try:
            data = json.loads(payload)
        except (UnicodeDecodeError, ValueError) as error:
            raise PayloadError(key, "payload", f"not JSON: {error}") from error
    if not isinstance(data, dict):
        raise PayloadError(key, "payload", f"must be a JSON object, got {type(data).__name__}")
    for name in data:
        if name not in fields:
            raise PayloadError(key, name, f"unknown field (fields: {', '.join(fields) or 'none'})")
    for name in required:
        if name not in data:
            raise PayloadError(key, name, "missing")
    for name, value in data.items():
        wanted = fields[name]
        if not isinstance(value, wanted) or (isinstance(value, bool) and bool not in _as_tuple(wanted)):
            raise PayloadError(key, name, f"must be {_type_names(wanted)}, got {type(value).__name__}")
    return data


def _as_tuple(wanted: type | tuple[type, ...]) -> tuple[type, ...]:
    return wanted if isinstance(wanted, tuple) else (wanted,)


def _type_names(wanted: type | tuple[type, ...]) -> str:
    names = {int: "an integer", str: "a string", dict: "an object", list: "a list", bool: "true or false"}
    return " or ".join(names.get(t, t.__name__) for t in _as_tuple(wanted))


def error_payload(message: str, field: str = "") -> bytes:
    return dumps({"error": message, "field": field})

"""Value types that skill parameters and results may declare.

Each type is a checker: it takes a value from a plan, a caller or a YAML file and
returns the normalised value, or raises ``ValueError`` saying what was wrong.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from numbers import Real
from typing import Any

Checker = Callable[[Any], Any]


def _is_number(value: Any) -> bool:
    kind = type(value)
    if kind is float or kind is int:  # the usual case, without the ABC check
        return True
    return isinstance(value, Real) and not isinstance(value, bool)


def _describe(value: Any) -> str:
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{type(value).__name__} {text}"


def _float(value: Any) -> float:
    """A finite number (an int is taken as a float); bools are refused."""
    if not _is_number(value) or not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {_describe(value)}")
    return float(value)


def _int(value: Any) -> int:
    """An integer; bools and floats are refused."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"expected an integer, got {_describe(value)}")
    return value


def _bool(value: Any) -> bool:
    """true or false, nothing else (no 0/1, no strings)."""
    if not isinstance(value, bool):
        raise ValueError(f"expected true or false, got {_describe(value)}")
    return value


def _str(value: Any) -> str:
    """A string."""
    if not isinstance(value, str):
        raise ValueError(f"expected a string, got {_describe(value)}")
    return value


def _numbers(value: Any, length: int | None) -> tuple[float, ...]:
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__iter__"):
        raise ValueError(f"expected a list of numbers, got {_describe(value)}")
    items = tuple(value)
    if length is not None and len(items) != length:
        raise ValueError(f"expected {length} numbers, got {len(items)}")
    if not all(_is_number(v) and math.isfinite(v) for v in items):
        raise ValueError(f"expected only finite numbers, got {_describe(value)}")
    return tuple(float(v) for v in items)


def _position(value: Any) -> tuple[float, float, float]:
    """Three finite numbers (x, y, z), metres in the world frame."""
    return _numbers(value, 3)  # type: ignore[return-value]


def _pose(value: Any) -> tuple[float, ...]:
    """A pose: 7 numbers (x, y, z, qw, qx, qy, qz) or {position: [..], orientation: [..]}; the quaternion
    must have unit length (within 1e-3) and is normalised."""
    if isinstance(value, dict):
        unknown = set(value) - {"position", "orientation"}
        if unknown or "position" not in value:
            raise ValueError("expected keys 'position' and optionally 'orientation'")
        value = [*_numbers(value["position"], 3), *_numbers(value.get("orientation", (1, 0, 0, 0)), 4)]
    numbers = _numbers(value, 7)
    norm = math.sqrt(sum(q * q for q in numbers[3:]))
    if abs(norm - 1.0) > 1e-3:
        raise ValueError(f"orientation quaternion must have unit length, has {norm:.4f}")
    return numbers[:3] + tuple(q / norm for q in numbers[3:])


def _joints(value: Any) -> tuple[float, ...]:
    """A list of finite numbers, one per joint (rad); the robot checks the count and limits."""
    return _numbers(value, None)


def _list(value: Any) -> list:
    """A list (a tuple is taken as a list)."""
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"expected a list, got {_describe(value)}")
    return list(value)


def _dict(value: Any) -> dict:
    """A mapping."""
    if not isinstance(value, dict):
        raise ValueError(f"expected a mapping, got {_describe(value)}")
    return dict(value)


def _object(value: Any) -> str:
    """A reference to a world object (on the blackboard) by its id: a non-empty string."""
    if not isinstance(value, str) or not value:
        raise ValueError(f"expected an object id (string), got {_describe(value)}")
    return value


def _any(value: Any) -> Any:
    """Any value, unchecked."""
    return value


VALUE_TYPES: dict[str, Checker] = {
    "float": _float,
    "int": _int,
    "bool": _bool,
    "str": _str,
    "position": _position,
    "pose": _pose,
    "joints": _joints,
    "list": _list,
    "dict": _dict,
    "object": _object,
    "any": _any,
}


def check_value(type_name: str, value: Any) -> Any:
    """Normalise ``value`` as ``type_name``; raises ``ValueError`` if it does not fit."""
    return VALUE_TYPES[type_name](value)


def assignable(source: str, target: str) -> bool:
    """Whether a result of type ``source`` may feed a parameter of type ``target``."""
    return source == target or "any" in (source, target) or (source, target) == ("int", "float")

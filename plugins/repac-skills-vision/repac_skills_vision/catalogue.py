"""What the detector knows about bricks: their sizes and colours (no simulator involved).

The built-in catalogue is the LEGO set of the example cell (``domains/lego/bricks.yaml``):
2x2 and 2x4 bricks 9.6 mm tall, six colours. :func:`load_catalogue` reads the same
format from another file, for a cell with other parts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class BrickType:
    """A brick's footprint (half sizes in m, x the long axis) and its rotational symmetry."""

    name: str
    half_x: float
    half_y: float
    half_z: float

    @property
    def symmetry(self) -> float:
        """Yaw period (rad): pi/2 for a square footprint, pi for an oblong one."""
        return math.pi / 2 if math.isclose(self.half_x, self.half_y, rel_tol=1e-3) else math.pi

    @property
    def area(self) -> float:
        return 4 * self.half_x * self.half_y


@dataclass(frozen=True)
class Catalogue:
    """Brick types and colours (RGB 0..1 as the material colour) the detector can tell apart."""

    types: tuple[BrickType, ...]
    colours: Mapping[str, tuple[float, float, float]]
    body_height: float

    def type(self, name: str) -> BrickType:
        return next(t for t in self.types if t.name == name)


def catalogue_from_data(data: Mapping[str, Any]) -> Catalogue:
    """A catalogue from parsed ``bricks.yaml`` data (keys ``types``, ``colours``, ``body_height``)."""
    types = tuple(BrickType(name, *map(float, spec["half_size"])) for name, spec in data["types"].items())
    colours = {name: tuple(float(c) for c in rgba[:3]) for name, rgba in data["colours"].items()}
    return Catalogue(types, colours, float(data["body_height"]))


def load_catalogue(path: str | Path) -> Catalogue:
    """Read a catalogue from a ``bricks.yaml`` file (YAML is imported here: registering the
    skills at every ``repac`` start reads none)."""
    import yaml

    with Path(path).open(encoding="utf-8") as stream:  # a syntax error names the file
        return catalogue_from_data(yaml.safe_load(stream))


LEGO = catalogue_from_data({
    "body_height": 0.0096,
    "types": {"brick_2x2": {"half_size": [0.0079, 0.0079, 0.0048]},
              "brick_2x4": {"half_size": [0.0159, 0.0079, 0.0048]}},
    "colours": {"red": [0.79, 0.10, 0.09], "blue": [0.05, 0.34, 0.75], "yellow": [0.98, 0.80, 0.18],
                "green": [0.15, 0.55, 0.22], "white": [0.95, 0.95, 0.95], "black": [0.10, 0.10, 0.10]},
})
"""The example cell's bricks (same numbers as ``domains/lego/bricks.yaml``)."""

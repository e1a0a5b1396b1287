"""Cell, brick and product data read from the YAML files of the LEGO domain.

The wheel carries them (``repac_cell_mujoco/cell_data/``; in the source tree these
are links to the human-facing ``domains/lego/`` files of the checkout), so a cell
installed from the marketplace builds with no checkout around. An application
hands the cell its own copy with the ``data_dir`` config key.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

DATA_ENV = "REPAC_LEGO_DATA"
"""Environment variable naming the folder with the cell's YAML files."""

_FILES = ("cell.yaml", "layout.yaml", "bricks.yaml", "products.yaml")


@dataclass(frozen=True)
class JointSpec:
    """One arm axis: limits (rad), speed (rad/s), acceleration (rad/s^2), gains."""

    name: str
    lower: float
    upper: float
    speed: float
    accel: float
    armature: float
    kp: float
    kv: float


@dataclass(frozen=True)
class BrickType:
    """A brick type: studs (x, y), box half sizes (m), mass (kg), approach opening (m)."""

    name: str
    studs: tuple[int, int]
    half_size: tuple[float, float, float]
    mass: float
    grip_opening: float


@dataclass(frozen=True)
class CellData:
    """Everything the scene is built from; the raw YAML sections stay available."""

    folder: Path
    cell: dict[str, Any]
    layout: dict[str, Any]
    bricks: dict[str, Any]
    products: dict[str, Any]

    @property
    def joints(self) -> tuple[JointSpec, ...]:
        return tuple(_joint(j) for j in self.cell["arm"]["joints"])

    @property
    def brick_types(self) -> dict[str, BrickType]:
        return {
            name: BrickType(name, tuple(t["studs"]), tuple(t["half_size"]), float(t["mass"]),
                            float(t["grip_opening"]))
            for name, t in self.bricks["types"].items()
        }

    @property
    def table_top(self) -> float:
        return float(self.cell["table"]["height"])


def _joint(raw: dict[str, Any]) -> JointSpec:
    lower, upper = (math.radians(v) for v in raw["range_deg"])
    return JointSpec(
        name=raw["name"],
        lower=lower,
        upper=upper,
        speed=math.radians(raw["speed_deg"]),
        accel=math.radians(raw["accel_deg"]),
        armature=float(raw["armature"]),
        kp=float(raw["kp"]),
        kv=float(raw["kv"]),
    )


PACKAGE_DATA = Path(__file__).resolve().parent / "cell_data"
"""The YAML files the wheel carries (the default)."""


#: libyaml's safe loader when PyYAML has it: about 10x faster on these files (0.2 s of every cell
#: build, and so of every restart, with the pure-Python one); the same data either way.
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def find_data_folder() -> Path:
    """The cell's data folder: ``$REPAC_LEGO_DATA`` if set, else the files this package carries."""
    return Path(os.environ[DATA_ENV]) if os.environ.get(DATA_ENV) else PACKAGE_DATA


def load_cell_data(folder: str | Path | None = None, layout: str | Path | None = None) -> CellData:
    """Read the four YAML files of the cell from ``folder`` (default: found).

    ``layout`` names another layout file to use instead of the folder's ``layout.yaml``:
    an application arranges the table (trays, storage, loose bricks) for its own job on
    the same hardware (the robot config key ``layout``).
    """
    folder = Path(folder) if folder is not None else find_data_folder()
    sections = {}
    for name in _FILES:
        path = Path(layout) if name == "layout.yaml" and layout is not None else folder / name
        with open(path, encoding="utf-8") as f:
            sections[name.removesuffix(".yaml")] = yaml.load(f, Loader=_LOADER)  # noqa: S506 - a safe loader
    return CellData(folder=folder, **sections)

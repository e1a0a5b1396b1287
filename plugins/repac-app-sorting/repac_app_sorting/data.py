"""Where the order-picking domain's files are: the copy this wheel carries, unless told otherwise.

In the source tree ``repac_app_sorting/domain`` is a link to the checkout's
``domains/sorting``; building the wheel copies the files in.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

DATA_ENV = "REPAC_SORTING_DATA"
"""Environment variable naming another folder with the domain's files."""

DOMAIN = Path(__file__).resolve().parent / "domain"


def find_data_folder() -> Path:
    """The order-picking domain folder: ``$REPAC_SORTING_DATA`` if set, else :data:`DOMAIN`."""
    return Path(os.environ[DATA_ENV]) if os.environ.get(DATA_ENV) else DOMAIN


@dataclass(frozen=True)
class Files:
    """The application's files in one domain folder."""

    folder: Path

    @property
    def config(self) -> Path:
        return self.folder / "repac.toml"

    @property
    def layout(self) -> Path:
        return self.folder / "layout.yaml"

    @property
    def survey(self) -> Path:
        return self.folder / "survey.yaml"

    @property
    def mission(self) -> Path:
        return self.folder / "mission.yaml"

    @property
    def example_order(self) -> Path:
        return self.folder / "orders" / "example.yaml"

    @property
    def example_plan(self) -> Path:
        return self.folder / "plans" / "example.yaml"

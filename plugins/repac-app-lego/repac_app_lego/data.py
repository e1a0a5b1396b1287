"""Where the LEGO domain's files are: the copy this wheel carries, unless told otherwise.

In the source tree ``repac_app_lego/domain`` is a link to the checkout's
``domains/lego`` (the human-facing home of the files); building the wheel copies
the files in, so an application installed from the marketplace needs no checkout.
"""

from __future__ import annotations

import os
from pathlib import Path

DATA_ENV = "REPAC_LEGO_DATA"
"""Environment variable naming another folder with the domain's files (a customised copy)."""

DOMAIN = Path(__file__).resolve().parent / "domain"
"""The domain files the wheel carries."""


def find_data_folder() -> Path:
    """The LEGO domain folder: ``$REPAC_LEGO_DATA`` if set, else :data:`DOMAIN`."""
    return Path(os.environ[DATA_ENV]) if os.environ.get(DATA_ENV) else DOMAIN

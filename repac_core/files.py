"""Reading the user's files with errors that name the file and say what is wrong."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml


def read_yaml(path: Path, fail: Callable[[str], Exception], what: str) -> Any:
    """The YAML document in ``path``; ``fail(problem)`` builds the error to raise."""
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise fail(f"cannot read the {what}: {error.strerror or error}") from error
    except yaml.YAMLError as error:
        raise fail(f"not valid YAML: {error}") from error

"""Reading the user's files with errors that name the file and say what is wrong."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

_TOML_WHERE = re.compile(r"\s*\(at line (\d+), column (\d+)\)$|\s*\(at end of document\)$")


def read_yaml(path: Path, fail: Callable[[str], Exception], what: str) -> Any:
    """The YAML document in ``path``; ``fail(problem)`` builds the error to raise.

    The document is read from the opened file (not from its text) so that a syntax error's
    mark names the file, not ``<unicode string>``."""
    import yaml  # the CLI's start-up path reads no YAML

    try:
        with Path(path).open(encoding="utf-8") as stream:
            return yaml.safe_load(stream)
    except OSError as error:
        raise fail(f"cannot read the {what}: {error.strerror or error}") from error
    except yaml.YAMLError as error:
        raise fail(f"not valid YAML: {error}") from error


def toml_problem(error: Exception) -> tuple[str, str]:
    """A :class:`tomllib.TOMLDecodeError` as (where, problem): ``("line 3, column 7", "Expected '='
    ...")``, so that the message names the line rather than a key it could not read."""
    message = str(error)
    found = _TOML_WHERE.search(message)
    if found is None:
        return "", f"not valid TOML: {message}"
    where = f"line {found.group(1)}, column {found.group(2)}" if found.group(1) else "end of file"
    return where, f"not valid TOML: {message[:found.start()]}"

"""YAML read as text only, with the line of every key: for files whose words are names.

In a symbol map, ``on``, ``yes``, ``no`` and ``off`` are predicate and parameter names
(blocksworld's ``on``), but YAML 1.1's resolvers read them as booleans, and ``1.0`` as
a number. This loader composes the document with PyYAML's ``BaseLoader`` (no implicit
resolvers: every scalar stays the text it was written as) and keeps the line of each
node, so that a refusal can name the line.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

Where = tuple[str, ...]  # the keys (and list indexes) leading to a node


class Lines(dict[Where, int]):
    """The 1-based line of each node, by its path; the nearest known ancestor's line otherwise."""

    def of(self, where: Where) -> int | None:
        while where:
            if where in self:
                return self[where]
            where = where[:-1]
        return self.get((), None)


def read_strings(path: Path, fail: Callable[[str], Exception], what: str) -> tuple[Any, Lines]:
    """The document in ``path`` as dicts, lists and strings, and the line of each node."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise fail(f"cannot read the {what}: {error.strerror or error}") from error
    return parse_strings(text, fail)


def parse_strings(text: str, fail: Callable[[str], Exception]) -> tuple[Any, Lines]:
    try:
        node = yaml.compose(text, Loader=yaml.BaseLoader)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        raise fail(f"{where}not valid YAML: {getattr(error, 'problem', None) or error}") from error
    lines = Lines()
    return (_convert(node, (), lines, fail) if node is not None else None), lines


def _convert(node: yaml.Node, where: Where, lines: Lines, fail: Callable[[str], Exception]) -> Any:
    lines[where] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Any] = {}
        for key_node, value_node in node.value:
            line = key_node.start_mark.line + 1
            if not isinstance(key_node, yaml.ScalarNode):
                raise fail(f"line {line}: a key must be a name, not a list or a table")
            key = key_node.value
            if key in out:
                raise fail(f"line {line}: key {key!r} given twice")
            out[key] = _convert(value_node, (*where, key), lines, fail)
            lines[(*where, key)] = line
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_convert(item, (*where, str(i)), lines, fail) for i, item in enumerate(node.value)]
    return node.value

"""Skill descriptions as text, laid out like Tables 1 and 2 of the REpac paper."""

from __future__ import annotations

import textwrap

from .description import Param, SkillDescription, parse_literal


def _names(params: tuple[Param, ...] | list[str]) -> str:
    names = [p if isinstance(p, str) else p.name for p in params]
    return ", ".join(names) or "-"


def _rows(label: str, columns: list[list[str]]) -> list[list[str]]:
    """One table row per line of the tallest column; the label on the first."""
    height = max((len(c) for c in columns), default=0) or 1
    return [[label if i == 0 else ""] + [c[i] if i < len(c) else ("-" if i == 0 else "") for c in columns]
            for i in range(height)]


def _by_object(description: SkillDescription, literals: tuple[str, ...]) -> list[list[str]]:
    """Literals grouped under the column of the first object they mention."""
    columns: dict[str, list[str]] = {o.name: [] for o in description.objects}
    for text in literals:
        variables = parse_literal(text).variables
        columns[variables[0] if variables else next(iter(columns))].append(text)
    return list(columns.values())


def format_description(description: SkillDescription, width: int = 100) -> str:
    """The description as the paper's tables, then each parameter's type, unit and default."""
    kind = "composite" if description.objects or description.preconditions else "primitive"
    rows: list[list[str]] = [
        ["Name", description.name],
        ["General description", description.description],
        ["Skill parameters", _names(description.all_parameters)],
        ["Skill results", _names(description.results)],
    ]
    if description.objects:
        objects = description.objects
        rows += _rows("Objects", [[o.name] for o in objects])
        rows += _rows("Object types", [[o.type] for o in objects])
        rows += _rows("Object parameters", [[", ".join(o.parameters) or "-"] for o in objects])
        rows += _rows("Object results", [[", ".join(o.results) or "-"] for o in objects])
        rows += _rows("Preconditions", _by_object(description, description.preconditions))
        rows += _rows("Effects", _by_object(description, description.effects))
    label_width = max(len(r[0]) for r in rows)
    col_width = max((len(c) for r in rows if len(r) > 2 for c in r[1:]), default=0)
    lines = [f"Description of a {kind} skill"]
    for row in rows:
        if len(row) == 2:
            wrapped = textwrap.wrap(row[1], max(20, width - label_width - 2)) or ["-"]
            lines.append(f"{row[0].ljust(label_width)}  {wrapped[0]}")
            lines += [" " * (label_width + 2) + more for more in wrapped[1:]]
        else:
            lines.append(f"{row[0].ljust(label_width)}  " + "  ".join(c.ljust(col_width) for c in row[1:]).rstrip())
    lines += ["", *_param_table("Parameters", description.all_parameters),
              *_param_table("Results", description.results)]
    if description.capabilities:
        lines.append(f"Robot capabilities: {', '.join(sorted(description.capabilities))}")
    return "\n".join(line.rstrip() for line in lines).rstrip()


def _param_table(title: str, params: tuple[Param, ...]) -> list[str]:
    if not params:
        return [f"{title}: none"]
    table = [("name", "type", "unit", "default", "required", "description")]
    for p in params:
        table.append((p.name, p.type, p.unit or "-", "-" if p.required else repr(p.default),
                      "yes" if p.required else "no", p.description))
    widths = [max(len(r[i]) for r in table) for i in range(5)]
    return [f"{title}:"] + ["  " + "  ".join(c.ljust(w) for c, w in zip(r[:5], widths)) + "  " + r[5]
                            for r in table]

"""Markdown generated from the code for the reference pages (used by ``generate.py``).

Each generator reads the one place a fact lives: the argparse parsers, the
configuration key table, the hookspecs, ``repac_core.__all__``, the value checkers,
the registered planner backends, the state table, the plugins' READMEs.
"""

from __future__ import annotations

import argparse
import functools
import inspect
import os
import re
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
PLUGINS = ROOT / "plugins"

os.environ.setdefault("MUJOCO_GL", "egl")  # the cell plugin's commands import its renderer lazily


@functools.cache
def manager() -> Any:
    """The installed skills manager, loaded once per build (the CLI and the planners come from it)."""
    from repac_core import SkillsManager

    manager = SkillsManager()
    manager.load()
    return manager


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(head: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


# -- the command line -------------------------------------------------------------------------------
def _subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, argparse.ArgumentParser, str]]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            return [(name, sub, helps.get(name) or "") for name, sub in action.choices.items()]
    return []


def _argument_rows(parser: argparse.ArgumentParser) -> list[list[str]]:
    rows = []
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        if action.option_strings:
            name = ", ".join(f"`{o}`" for o in action.option_strings)
            if action.nargs != 0:
                name += f" `{action.metavar or action.dest.upper()}`"
        else:
            name = f"`{action.metavar or action.dest}`"
        default = "" if action.default in (None, False, argparse.SUPPRESS) or not action.option_strings \
            else f"`{action.default}`"
        rows.append([name, action.help or "", default])
    return rows


def _command(prog: str, parser: argparse.ArgumentParser, help: str, level: int) -> list[str]:
    parser.formatter_class = functools.partial(argparse.HelpFormatter, width=100)
    out = [f"{'#' * level} `{prog}`", "", help or parser.description or "", "",
           "```text", parser.format_usage().strip(), "```", ""]
    rows = _argument_rows(parser)
    if rows:
        out += [_table(["argument", "meaning", "default"], rows), ""]
    for name, sub, sub_help in _subcommands(parser):
        out += _command(f"{prog} {name}", sub, sub_help, min(level + 1, 4))
    return out


def cli() -> str:
    """Every ``repac`` command, from :func:`repac_core.cli.build_parser` with the installed plugins."""
    from repac_core.cli import build_parser

    return "\n".join(_command("repac", build_parser(manager()), "", 2))


# -- configuration ----------------------------------------------------------------------------------
def config() -> str:
    """The keys of ``repac.toml``, from :data:`repac_core.config.KEYS`, by table."""
    from repac_core.config import KEYS, STAGE_COMPONENTS, STAGE_OPTIONAL

    out: list[str] = []
    sections: dict[str, list[Any]] = {}
    for key in KEYS:
        sections.setdefault(key.path.rsplit(".", 1)[0], []).append(key)
    for section, keys in sections.items():
        name = section.split(".")[-1]
        stage = [str(s) for s, parts in STAGE_COMPONENTS.items() if name in parts]
        optional = [str(s) for s, parts in STAGE_OPTIONAL.items() if name in parts]
        out += [f"## `[{section}]`", ""]
        if stage:
            also = f"; optional at stage(s) {', '.join(optional)}" if optional else ""
            out += [f"Part of expansion stage(s) {', '.join(stage)}{also}.", ""]
        rows = [[f"`{k.path.rsplit('.', 1)[1]}`", k.type, "" if k.default is None else f"`{k.default!r}`",
                 k.meaning] for k in keys]
        out += [_table(["key", "type", "default", "meaning"], rows), ""]
    return "\n".join(out)


# -- hooks ------------------------------------------------------------------------------------------
def hooks() -> str:
    """Every hookspec in :mod:`repac_core.hookspecs`, under its group comment, with its docstring."""
    from repac_core import hookspecs

    source = inspect.getsource(hookspecs).splitlines()
    groups = [(n + 1, m.group(1)) for n, line in enumerate(source) if (m := re.match(r"# -- (.+?) -+$", line))]
    specs = [(inspect.getsourcelines(f)[1], name, f) for name, f in vars(hookspecs).items()
             if callable(f) and hasattr(f, "repac_spec")]
    out: list[str] = []
    current = None
    for line, name, fn in sorted(specs):
        group = next((g for start, g in reversed(groups) if start < line), "hooks")
        if group != current:
            out += [f"## {group.capitalize()}", ""]
            current = group
        signature = str(inspect.signature(fn)).replace("'", "")
        options = [k for k, v in (fn.repac_spec or {}).items() if v is True]
        out += [f"### `{name}`", "", "```python", f"{name}{signature}", "```", ""]
        if options:
            out += [f"pluggy options: {', '.join(options)}", ""]
        out += [inspect.cleandoc(fn.__doc__ or ""), ""]
    return "\n".join(out)


# -- public API -------------------------------------------------------------------------------------
def api() -> str:
    """One mkdocstrings entry per name of ``repac_core.__all__``, grouped by kind."""
    import repac_core

    kinds: dict[str, list[str]] = {"Skills": [], "Composition": [], "Robot interface": [], "Errors": [],
                                    "Other": []}
    for name in sorted(repac_core.__all__, key=str.lower):
        value = getattr(repac_core, name)
        module = getattr(value, "__module__", "")
        if isinstance(value, type) and issubclass(value, BaseException):
            kinds["Errors"].append(name)
        elif module.endswith(".composite"):
            kinds["Composition"].append(name)
        elif module.endswith(".robot"):
            kinds["Robot interface"].append(name)
        elif module.endswith((".skill", ".description", ".context", ".states", ".events")):
            kinds["Skills"].append(name)
        else:
            kinds["Other"].append(name)
    out = []
    for kind, names in kinds.items():
        if names:
            out += [f"## {kind}", ""] + [f"::: repac_core.{n}\n    options:\n      heading_level: 3\n"
                                          for n in names]
    return "\n".join(out)


# -- value types ------------------------------------------------------------------------------------
#: A value each type refuses, to show the real message (the messages come from the checkers).
_REFUSED = {"float": "fast", "int": 2.5, "bool": "yes", "str": 3, "position": [0.1, 0.2],
            "pose": [0.4, 0.0, 0.5, 1.0, 1.0, 0.0, 0.0], "joints": "home", "list": "a,b", "dict": [1, 2],
            "object": "", "any": None}


def values() -> str:
    """The value types of :data:`repac_core.values.VALUE_TYPES`, each with a refused value's message."""
    from repac_core.values import VALUE_TYPES

    rows = []
    for name, checker in VALUE_TYPES.items():
        refused = "accepts anything"
        if name in _REFUSED and name != "any":
            try:
                checker(_REFUSED[name])
            except ValueError as error:
                refused = f"`{_REFUSED[name]!r}`: {error}"
        rows.append([f"`{name}`", inspect.cleandoc(checker.__doc__ or "").split("\n\n")[0], refused])
    return _table(["type", "accepts", "refused, for example"], rows)


# -- planner backends -------------------------------------------------------------------------------
def planners() -> str:
    """The installed planner backends: the PDDL requirements each declares it supports."""
    entries = manager().planners
    if not entries:
        return "*No planner backend is installed (install `repac-planners`).*"
    requirements = sorted(set().union(*(getattr(e.value, "requirements", ()) for e in entries.values())))
    head = ["PDDL requirement", *(f"`{name}`" for name in entries)]
    rows = [[f"`{r}`", *("yes" if r in getattr(e.value, "requirements", ()) else "no"
                         for e in entries.values())] for r in requirements]
    rows.append(["types need declared parents", *("yes" if getattr(e.value, "needs_declared_parents", False)
                                                  else "no" for e in entries.values())])
    out = [_table(head, rows), ""]
    for name, entry in entries.items():
        out += [f"## `{name}`", "", f"From {entry.plugin.distribution} {entry.plugin.version}.", "",
                inspect.cleandoc(entry.value.__doc__ or ""), ""]
    return "\n".join(out)


# -- the control structure --------------------------------------------------------------------------
def states() -> str:
    """The transition table and the state sets of :mod:`repac_core.states`."""
    from repac_core.states import ACTING, RESTING, ROUTINE_DONE, TRANSITIONS, WAITING, State

    grouped: dict[tuple[str, str], list[str]] = {}
    for (state, command), target in TRANSITIONS.items():
        grouped.setdefault((str(command), str(target)), []).append(str(state))
    rows = [[", ".join(sorted(states, key=list(State).index)) if len(states) < len(State) - 2 else
             "any state but " + ", ".join(s for s in State if str(s) not in states), f"`{command}`", target]
            for (command, target), states in grouped.items()]
    done = [[str(s), "its routine is done", str(t)] for s, t in ROUTINE_DONE.items()]
    order = list(State)

    def names(states: Any) -> str:
        return ", ".join(str(s) for s in sorted(states, key=order.index))

    return "\n".join([
        "![The control structure of a skill](states.svg)", "",
        "## Commands", "", _table(["from", "command", "to"], rows), "",
        "## Acting states", "", _table(["from", "when", "to"], done), "",
        f"- **Acting** (run a routine, then move on): {names(ACTING)}",
        f"- **Waiting** (wait for a command): {names(WAITING)}",
        f"- **Resting** (nothing happens without a command): {names(RESTING)}", ""])


# -- plugins ----------------------------------------------------------------------------------------
def plugin_names() -> list[str]:
    return sorted(p.name for p in PLUGINS.iterdir() if (p / "pyproject.toml").exists())


def _registered(distribution: str) -> list[list[str]]:
    rows = manager().report.rows
    return [[r.kind, f"`{r.name}`", r.status] for r in rows if r.distribution == distribution]


def plugin_page(name: str) -> str:
    """The plugin's README, then what it registers (from the load report) and its entry points."""
    folder = PLUGINS / name
    project = tomllib.loads((folder / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    readme = folder / "README.md"
    text = readme.read_text(encoding="utf-8") if readme.exists() else f"# {name}\n\n{project.get('description', '')}\n"
    text = re.sub(r"^(Documentation|Docs): .*\n", "", text, flags=re.MULTILINE)
    registered = _registered(project["name"])
    extra = ["", "## What it registers", ""]
    extra.append(_table(["kind", "name", "status"], registered) if registered else
                 "No `repac` entry point: the core never imports it.")
    entry_points = project.get("entry-points", {}).get("repac", {})
    if entry_points:
        extra += ["", "Entry points (group `repac`): " + ", ".join(f"`{k} = {v}`" for k, v in entry_points.items())]
    extra += ["", f"Dependencies: {', '.join(f'`{d}`' for d in project.get('dependencies', [])) or 'none'}.", ""]
    return text.rstrip() + "\n" + "\n".join(extra)


GENERATORS: dict[str, Callable[[], str]] = {
    "cli": cli, "config": config, "hooks": hooks, "api": api, "values": values, "planners": planners,
    "states": states,
}

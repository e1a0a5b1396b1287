"""``repac demo``: the demonstrations installed applications register, one chosen by ``--app``.

Each application distribution registers its demo through the
``repac_register_demos`` hook. Two applications can bring options of the same
name (``--state``, ``--seed``), so only the chosen application's options are put
on the ``demo`` parser: the ``--app`` value is read off the command line before
the parser is built.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from .errors import RepacError
from .plugins import call_each


@dataclass(frozen=True)
class Demo:
    """One application's demo as registered (``default``: what ``repac demo`` runs without ``--app``)."""

    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], Any]
    handler: Callable[..., int]
    plugin: str
    default: bool = False


def collect_demos(plugin_manager: Any) -> tuple[dict[str, Demo], list[tuple[str, Exception]]]:
    """Every registered demo by name, and the plugins whose hook failed."""
    demos: dict[str, Demo] = {}

    def make_register(plugin: str) -> Callable[..., None]:
        def register(name: str, help: str, configure: Callable[[argparse.ArgumentParser], Any],
                     handler: Callable[..., int], default: bool = False) -> None:
            if name in demos:
                raise RepacError(f"demo {name!r} is registered by {demos[name].plugin} already")
            demos[name] = Demo(name, help, configure, handler, plugin, default)
        return register

    failed = call_each(plugin_manager, "repac_register_demos", make_register)
    return demos, failed


def chosen_app(argv: Sequence[str]) -> str | None:
    """The ``--app NAME`` (or ``--app=NAME``) of a ``repac demo`` command line, if any."""
    words = list(argv)
    if not words or words[0] != "demo":
        return None
    for i, word in enumerate(words[1:], 1):
        if word == "--app" and i + 1 < len(words):
            return words[i + 1]
        if word.startswith("--app="):
            return word.partition("=")[2]
    return None


def default_demo(demos: dict[str, Demo]) -> Demo | None:
    """The demo to run without ``--app``: the one marked default, else the only one."""
    marked = [d for d in demos.values() if d.default]
    if len(marked) == 1:
        return marked[0]
    return next(iter(demos.values())) if len(demos) == 1 else None


def add_demo_command(commands: Any, demos: dict[str, Demo], app: str | None, configure: bool = True) -> None:
    """``repac demo [--app NAME] [that application's options]`` (nothing if no demo is installed).

    ``configure=False`` (another command runs) leaves the chosen application's options off, so
    that its demo module, which knows its robot, is not imported."""
    if not demos:
        return
    default = default_demo(demos)
    chosen = demos.get(app) if app else default
    names = ", ".join(sorted(demos))
    parser = commands.add_parser("demo", help=f"an application's demo on its robot (installed: {names})",
                                 description=chosen.help if chosen else None)
    parser.add_argument("--app", choices=sorted(demos), default=chosen.name if chosen else None,
                        help=f"the application to demonstrate (default: {default.name if default else 'none'}); "
                             "the options below are the chosen application's")
    if chosen is None:
        parser.set_defaults(handler=lambda manager, args: _no_choice(demos))
        return
    if configure:
        chosen.configure(parser)
    parser.set_defaults(handler=chosen.handler)


def _no_choice(demos: dict[str, Demo]) -> int:
    raise RepacError(f"several applications have a demo ({', '.join(sorted(demos))}) and none is the "
                     "default: choose one with --app NAME")

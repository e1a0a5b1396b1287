"""The ``repac`` command: a face over the public API, nothing more.

Plugins add subcommands (the simulated cell adds ``demo``) through the
``repac_register_commands`` hook.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .app import Application
from .config import load_config
from .errors import RepacError
from .manager import SkillsManager
from .plan import load_plan
from .plugins import call_each
from .reuse import format_reuse, reuse_report
from .showing import format_description
from .task import Progress, TaskStatus


def _skills_list(manager: SkillsManager, args: argparse.Namespace) -> int:
    print(manager.report.format())
    failures = manager.report.failures
    if failures:
        print(f"\n{len(failures)} item(s) failed to load", file=sys.stderr)
    return 1 if args.strict and failures else 0


def _skills_show(manager: SkillsManager, args: argparse.Namespace) -> int:
    entry = manager.skills.get(args.name)
    description = manager.describe(args.name)
    print(format_description(description))
    if entry is not None:
        print(f"\nFrom: {entry.plugin.distribution} {entry.plugin.version}".rstrip())
    return 0


def _skills_reuse(manager: SkillsManager, args: argparse.Namespace) -> int:
    stages = []
    for spec in args.stages:
        name, sep, paths = spec.partition("=")
        if not sep or not paths:
            raise RepacError(f"expected STAGE=PATH[,PATH], got {spec!r}")
        files = [f for p in paths.split(",") for f in (sorted(Path(p).glob("*.yaml")) if Path(p).is_dir() else [Path(p)])]
        if not files:
            raise RepacError(f"stage {name!r}: no plan files in {paths}")
        stages.append((name, [load_plan(f, manager.describe) for f in files]))
    print(format_reuse(reuse_report(stages, manager.skill_class)))
    return 0


class _StepPrinter:
    """Prints one line per step as a plan runs."""

    def __init__(self) -> None:
        self.started: dict[int, float] = {}

    def __call__(self, progress: Progress) -> None:
        head = f"[{progress.index + 1}/{progress.total}] {progress.step} ({progress.skill})"
        if progress.status == "started":
            self.started[progress.index] = time.monotonic()
            print(f"{head} ...", flush=True)
        else:
            took = time.monotonic() - self.started.get(progress.index, time.monotonic())
            print(f"{head} {progress.status} in {took:.2f} s", flush=True)


def _run(manager: SkillsManager, args: argparse.Namespace) -> int:
    config = load_config(args.config) if args.config else None
    app = Application.from_file(None, manager=manager) if config is None else Application(config, manager=manager)
    try:
        plan = app.load_plan(args.plan)
        app.tasks.on_progress = _StepPrinter()
        task = app.run(plan)
    finally:
        app.close()
    if task.status is TaskStatus.DONE:
        print(f"plan {plan.name!r} done: {len(plan.steps)} step(s) in {task.finished - task.started:.2f} s")
        return 0
    print(f"plan {plan.name!r} {task.status}: {task.failure}", file=sys.stderr)
    return 1


Handler = Callable[[SkillsManager, argparse.Namespace], int]


def build_parser(manager: SkillsManager) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="repac", description="Skills-based robot applications.")
    commands = parser.add_subparsers(dest="command", required=True)

    skills = commands.add_parser("skills", help="list or show the installed skills")
    skills_commands = skills.add_subparsers(dest="skills_command", required=True)
    listing = skills_commands.add_parser("list", help="what every plugin registered, and what failed")
    listing.add_argument("--strict", action="store_true", help="exit 1 if anything failed to load")
    listing.set_defaults(handler=_skills_list)
    show = skills_commands.add_parser("show", help="one skill's description (Tables 1 and 2 layout)")
    show.add_argument("name")
    show.set_defaults(handler=_skills_show)

    reuse = skills_commands.add_parser("reuse", help="which skills each stage reuses from the stages before")
    reuse.add_argument("stages", nargs="+", metavar="STAGE=PATH[,PATH]",
                       help="a stage name and its plan files or folders of plans, in stage order")
    reuse.set_defaults(handler=_skills_reuse)

    run = commands.add_parser("run", help="run an action plan (YAML) and show its progress")
    run.add_argument("plan", help="the plan file")
    run.add_argument("--config", help="application configuration (default: ./repac.toml if present)")
    run.set_defaults(handler=_run)

    def register(name: str, help: str, configure: Callable[[argparse.ArgumentParser], Any],
                 handler: Handler) -> None:
        sub = commands.add_parser(name, help=help)
        configure(sub)
        sub.set_defaults(handler=handler)

    for plugin, error in call_each(manager.plugin_manager, "repac_register_commands", lambda _: register):
        print(f"repac: plugin {plugin} could not add its commands: {error}", file=sys.stderr)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    manager = SkillsManager()
    manager.load()
    parser = build_parser(manager)
    args = parser.parse_args(argv)
    try:
        return args.handler(manager, args)
    except RepacError as error:
        print(f"repac: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())

"""The ``repac`` command: a face over the public API, nothing more.

Plugins add subcommands through the ``repac_register_commands`` hook; applications
add their demo to ``repac demo`` through ``repac_register_demos`` (:mod:`repac_core.demos`).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .app import Application
from .board_cli import add_board_commands
from .config import load_config
from .demos import add_demo_command, chosen_app, collect_demos
from .errors import RepacError
from .interrupts import Interrupted, StopOnSignals
from .manager import SkillsManager
from .plan import load_plan
from .plan_cli import add_plan_command
from .plugins import call_each
from .reuse import SkillSet, format_reuse, reuse_report
from .showing import format_description
from .task import Progress, TaskStatus
from .trace_cli import add_trace_commands, resume_plan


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
        stages.append((name, [_domain_actions(f) if f.suffix == ".pddl" else load_plan(f, manager.describe)
                              for f in files]))
    print(format_reuse(reuse_report(stages, manager.skill_class)))
    return 0


def _domain_actions(path: Path) -> SkillSet:
    """A PDDL domain as the skills its actions name (the planner's plans are made of them)."""
    from .pddl import Domain

    return SkillSet(str(path), tuple(sorted(Domain.read(path).actions)))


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
    """``repac run``: Ctrl-C or SIGTERM stops the plan (a second Ctrl-C aborts it), exit 130 / 143."""
    with StopOnSignals("repac run") as guard:
        return guard.exit_code(_run_plan(manager, args))


def _run_plan(manager: SkillsManager, args: argparse.Namespace) -> int:
    config = load_config(args.config) if args.config else None
    app = Application.from_file(None, manager=manager) if config is None else Application(config, manager=manager)
    try:
        plan = app.load_plan(args.plan)
        app.tasks.on_progress = _StepPrinter()
        task = resume_plan(app, plan) if getattr(args, "resume", False) else app.run(plan)
    finally:
        app.close()
    if task.status is TaskStatus.DONE:
        print(f"plan {plan.name!r} done: {len(plan.steps)} step(s) in {task.finished - task.started:.2f} s")
        return 0
    print(f"plan {plan.name!r} {task.status}: {task.failure}", file=sys.stderr)
    return 1


def _mission(manager: SkillsManager, args: argparse.Namespace) -> int:
    """``repac mission``: signals as for ``repac run``."""
    with StopOnSignals("repac mission") as guard:
        return guard.exit_code(_run_mission(manager, args))


def _run_mission(manager: SkillsManager, args: argparse.Namespace) -> int:
    app = Application.from_file(args.config, manager=manager)
    try:
        planner = app.planner
        mission = planner.load_mission(args.mission)
        if args.plan_only:
            result = planner.plan(mission, args.backend)
            print(f"; PDDL problem written to {result.problem_file}\n{result.problem}")
            print(f"plan by {result.backend} in {result.seconds:.2f} s ({len(result.plan.steps)} step(s)):")
            for index, step in enumerate(result.plan.steps, 1):
                arguments = " ".join(f"{k}={v}" for k, v in step.parameters.items())
                print(f"  {index:3}. {step.skill} {arguments}")
            return 0
        app.tasks.on_progress = _StepPrinter()
        report = app.run_mission(mission, args.backend, on_event=lambda text: print(f"-- {text}", flush=True))
    finally:
        app.close()
    print(report.summary())
    return 0 if report.achieved else 1


def _subtypes(args: argparse.Namespace) -> dict[str, str]:
    """The type hierarchy: the blackboard's ``subtypes`` of ``--config`` (default: ./repac.toml if
    present), then each ``--subtype``."""
    subtypes: dict[str, str] = {}
    config = args.config or ("repac.toml" if Path("repac.toml").is_file() else None)
    if config:
        found = load_config(config).components.get("blackboard", {}).get("subtypes", {})
        if not isinstance(found, dict):
            raise RepacError(f"{config}: components.blackboard.subtypes: must be a table of child = parent")
        subtypes.update({str(k): str(v) for k, v in found.items()})
    for pair in args.subtype:
        child, sep, parent = pair.partition("=")
        if not sep or not child or not parent:
            raise RepacError(f"--subtype: expected CHILD=PARENT, got {pair!r}")
        subtypes[child] = parent
    return subtypes


def _narrowing(pairs: list[str]) -> dict[str, dict[str, str]]:
    narrow: dict[str, dict[str, str]] = {}
    for pair in pairs:
        target, sep, type_name = pair.partition("=")
        skill, dot, name = target.partition(".")
        if not sep or not dot or not (skill and name and type_name):
            raise RepacError(f"--narrow: expected SKILL.OBJECT=TYPE, got {pair!r}")
        narrow.setdefault(skill, {})[name] = type_name
    return narrow


def _domain_generate(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .domain_tools import generate_domain

    text = generate_domain((manager.describe(n) for n in manager.skills), args.name,
                           subtypes=_subtypes(args), narrow=_narrowing(args.narrow))
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"wrote {args.output}")
    else:
        print(text, end="")
    return 0


def _domain_check(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .domain_tools import check_domain, skills_outside
    from .pddl_model import read_domain

    domain = read_domain(args.domain)
    descriptions = [manager.describe(n) for n in manager.skills]
    problems = check_domain(domain, descriptions, _subtypes(args))
    for problem in problems:
        print(problem)
    outside = skills_outside(domain, descriptions)
    if outside:
        print(f"note: planning skills that are no action of this domain: {', '.join(outside)}")
    print(f"{args.domain}: {len(problems)} mismatch(es) with the installed skills")
    return 1 if problems else 0


def _domain_diff(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .domain_diff import diff_domains
    from .pddl_model import read_domain

    differences = diff_domains(read_domain(args.a), read_domain(args.b), ("A", "B"))
    for line in differences:
        print(line)
    verdict = f"{len(differences)} difference(s)" if differences else "equivalent"
    print(f"A = {args.a}, B = {args.b}: {verdict}")
    return 1 if differences else 0


def _add_domain_commands(commands: Any) -> None:
    domain = commands.add_parser("domain", help="PDDL domains and the skills' descriptions")
    domain_commands = domain.add_subparsers(dest="domain_command", required=True)
    hierarchy = argparse.ArgumentParser(add_help=False)
    hierarchy.add_argument("--config", help="an application configuration: its blackboard subtypes are the "
                                            "type hierarchy (default: ./repac.toml if present)")
    hierarchy.add_argument("--subtype", action="append", default=[], metavar="CHILD=PARENT",
                           help="one more child type -> parent type (repeatable)")
    generate = domain_commands.add_parser("generate", parents=[hierarchy],
                                          help="write a domain from the installed skills")
    generate.add_argument("--output", "-o", help="file to write (default: print)")
    generate.add_argument("--name", default="repac-skills", help="the domain's name")
    generate.add_argument("--narrow", action="append", default=[], metavar="SKILL.OBJECT=TYPE",
                          help="plan with a parameter narrower than the skill's object type (repeatable)")
    generate.set_defaults(handler=_domain_generate)
    check = domain_commands.add_parser("check", parents=[hierarchy],
                                       help="list mismatches between a domain and the skills")
    check.add_argument("domain", help="the PDDL domain file")
    check.set_defaults(handler=_domain_check)
    diff = domain_commands.add_parser("diff", help="every semantic difference between two domains "
                                                   "(exit 0: equivalent, 1: they differ)")
    diff.add_argument("a", help="the first PDDL domain file (A)")
    diff.add_argument("b", help="the second PDDL domain file (B)")
    diff.set_defaults(handler=_domain_diff)


def _add_market_commands(commands: Any) -> None:
    """The marketplace and skill-author commands (``repac market ...``, ``repac skill new``).

    Called after the ``run`` and ``mission`` parsers exist: it adds ``--fetch-missing`` to them.
    """
    from .market.cli import add_commands

    add_commands(commands)


Handler = Callable[[SkillsManager, argparse.Namespace], int]


def build_parser(manager: SkillsManager, argv: Sequence[str] = ()) -> argparse.ArgumentParser:
    """The ``repac`` parser; ``argv`` (the command line) tells ``repac demo`` which application's
    options to add."""
    parser = argparse.ArgumentParser(prog="repac", description="Skills-based robot applications.")
    parser.add_argument("--version", action="version", version=f"repac {_version()}")
    commands = parser.add_subparsers(dest="command", required=True)

    skills = commands.add_parser("skills", help="list or show the installed skills")
    skills_commands = skills.add_subparsers(dest="skills_command", required=True)
    listing = skills_commands.add_parser("list", help="what every plugin registered, and what failed")
    listing.add_argument("--strict", action="store_true", help="exit 1 if anything failed to load")
    listing.set_defaults(handler=_skills_list)
    show = skills_commands.add_parser("show", help="one skill's description (Tables 1 and 2 layout)")
    show.add_argument("name")
    show.set_defaults(handler=_skills_show)

    reuse = skills_commands.add_parser("reuse", help="which skills each stage (or application) reuses from "
                                                     "those before")
    reuse.add_argument("stages", nargs="+", metavar="STAGE=PATH[,PATH]",
                       help="a stage (or application) name and its plan files, folders of plans or PDDL "
                            "domains (their actions), in order")
    reuse.set_defaults(handler=_skills_reuse)

    run = commands.add_parser("run", help="run an action plan (YAML) and show its progress")
    run.add_argument("plan", help="the plan file")
    run.add_argument("--config", help="application configuration (default: ./repac.toml if present)")
    run.add_argument("--resume", action="store_true", help="go on with the plan's task a crash left unfinished")
    run.set_defaults(handler=_run)

    mission = commands.add_parser("mission", help="plan and run a mission (stage 3)")
    mission.add_argument("mission", help="the mission file (YAML)")
    mission.add_argument("--config", help="application configuration (default: ./repac.toml)")
    mission.add_argument("--plan-only", action="store_true", help="print the PDDL problem and the plan; move nothing")
    mission.add_argument("--backend", help="planner backend (default: the configured one)")
    mission.set_defaults(handler=_mission)

    _add_domain_commands(commands)
    add_plan_command(commands)
    _add_market_commands(commands)
    add_board_commands(commands)
    add_trace_commands(commands)

    def register(name: str, help: str, configure: Callable[[argparse.ArgumentParser], Any],
                 handler: Handler) -> None:
        sub = commands.add_parser(name, help=help)
        configure(sub)
        sub.set_defaults(handler=handler)

    for plugin, error in call_each(manager.plugin_manager, "repac_register_commands", lambda _: register):
        print(f"repac: plugin {plugin} could not add its commands: {error}", file=sys.stderr)
    demos, failed = collect_demos(manager.plugin_manager)
    for plugin, error in failed:
        print(f"repac: plugin {plugin} could not add its demo: {error}", file=sys.stderr)
    add_demo_command(commands, demos, chosen_app(argv))
    return parser


#: Commands that never use the installed plugins, so they load none: browsing the catalogue
#: never imports or runs skill code, and publishing or scaffolding skips the load (about 1 s).
_NO_PLUGINS = {("market", "search"), ("market", "show"), ("market", "list"), ("market", "serve"),
               ("market", "publish"), ("skill", "new"), ("trace", "list"), ("trace", "show")}


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("repac")
    except PackageNotFoundError:  # run from a checkout that was never installed
        return "unknown (not installed)"


def main(argv: Sequence[str] | None = None, manager: SkillsManager | None = None) -> int:
    """The ``repac`` command; ``manager`` (already loaded) instead of the installed plugins."""
    words = tuple(sys.argv[1:] if argv is None else argv)
    if words[:1] == ("--version",):  # answered before any plugin loads
        print(f"repac {_version()}")
        return 0
    try:
        return _main(argv, words, manager)
    except BrokenPipeError:  # `repac ... | head` closed our stdout: not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that the interpreter's final flush stays quiet
        return 0


def _main(argv: Sequence[str] | None, words: tuple[str, ...], manager: SkillsManager | None) -> int:
    if manager is None:
        manager = SkillsManager(installed=words[:2] not in _NO_PLUGINS)
        manager.load()
    parser = build_parser(manager, words)
    args = parser.parse_args(argv)
    try:
        return args.handler(manager, args)
    except Interrupted as error:  # a signal stopped the run before a task could start
        print(f"repac: {error}", file=sys.stderr)
        return error.exit_code
    except RepacError as error:
        print(f"repac: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())

"""The ``repac`` command: a face over the public API, nothing more.

Plugins add subcommands through the ``repac_register_commands`` hook; applications
add their demo to ``repac demo`` through ``repac_register_demos`` (:mod:`repac_core.demos`).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .board_cli import add_board_commands
from .demos import add_demo_command, chosen_app, collect_demos
from .errors import RepacError
from .plan_cli import add_plan_command
from .plugins import call_each
from .trace_cli import add_trace_commands

if TYPE_CHECKING:  # building the parser imports no handler's modules: each imports its own when called
    from .app import Application
    from .manager import SkillsManager
    from .task import Progress

#: The exit statuses of every ``repac`` command (``repac --help`` shows them).
EXIT_OK = 0
EXIT_FAILED = 1  # a task failed, a goal was not reached, a check found problems, nothing matched
EXIT_USAGE = 2  # a usage error (argparse) or bad input: a file, key, skill or package named in the message
EXIT_PLANNING_FAILED = 3  # no plan exists, the planner timed out or crashed
EXIT_SIGINT, EXIT_SIGTERM = 130, 143  # stopped by Ctrl-C / SIGTERM (128 + the signal's number)

EXIT_CODES = f"""exit status:
  {EXIT_OK}    ok
  {EXIT_FAILED}    a task failed (or a goal was not reached, a check found problems, nothing matched)
  {EXIT_USAGE}    usage error or bad input (the message names the file, key, skill or package)
  {EXIT_PLANNING_FAILED}    planning failed (no plan, planner timeout or crash)
  {EXIT_SIGINT}  stopped by Ctrl-C (SIGINT)
  {EXIT_SIGTERM}  stopped by SIGTERM

environment: REPAC_CONFIG names the default configuration file (else ./repac.toml if present)"""


class CommandFailed(RepacError):
    """A failure ``main`` reports as ``repac: KIND: message`` (and as JSON with ``--json``), exit ``exit_code``."""

    def __init__(self, message: str, kind: str, exit_code: int) -> None:
        super().__init__(message)
        self.kind, self.exit_code = kind, exit_code


def _dump(data: Any) -> None:
    """``--json``: one JSON document on stdout, for scripts."""
    import json

    print(json.dumps(data, indent=2, sort_keys=False))


def _skills_list(manager: SkillsManager, args: argparse.Namespace) -> int:
    from dataclasses import asdict

    failures = manager.report.failures
    if args.json:
        _dump([asdict(row) for row in manager.report.rows])
        return 1 if args.strict and failures else 0
    print(manager.report.format())
    if failures:
        print(f"\n{len(failures)} item(s) failed to load", file=sys.stderr)
    return 1 if args.strict and failures else 0


def _skills_show(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .market.text import printable  # an installed description is text from a package, like a catalogue's
    from .showing import format_description

    entry = manager.skills.get(args.name)
    description = manager.describe(args.name)
    if args.json:
        origin = {"distribution": entry.plugin.distribution, "version": entry.plugin.version} if entry else None
        _dump({**description.to_dict(), "from": origin})
        return 0
    print(printable(format_description(description)))
    if entry is not None:
        print(printable(f"\nFrom: {entry.plugin.distribution} {entry.plugin.version}".rstrip()))
    return 0


def _skills_reuse(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .plan import load_plan
    from .reuse import format_reuse, reuse_report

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


def _domain_actions(path: Path) -> Any:
    """A PDDL domain as the skills its actions name (the planner's plans are made of them)."""
    from .pddl import Domain
    from .reuse import SkillSet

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
    with _signals("repac run") as guard:
        return guard.exit_code(_run_plan(manager, args))


def _signals(name: str) -> Any:
    from .interrupts import StopOnSignals

    return StopOnSignals(name)


def _run_plan(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .app import Application
    from .config import load_config
    from .task import TaskStatus

    _resume_alone(args, "--check", "--dry-run")
    config = load_config(args.config) if args.config else None
    if args.dry_run:
        _board_file_exists(config)
    app = Application.from_file(None, manager=manager) if config is None else Application(config, manager=manager)
    try:
        # --check and --dry-run list the reach problems themselves, so the load does not refuse them
        plan = app.load_plan(args.plan, reach=not (args.check or args.dry_run))
        if args.dry_run:
            return _dry_run(app, plan, args.json)
        if args.check:
            return _check_plan(app, plan)
        app.tasks.on_progress = _StepPrinter()
        if args.resume:
            from .trace_cli import resume_plan

            task = resume_plan(app, plan)
        else:
            task = app.run(plan)
    finally:
        app.close()
    if task.status is TaskStatus.DONE:
        assert task.finished is not None and task.started is not None  # a DONE task has both times
        print(f"plan {plan.name!r} done: {len(plan.steps)} step(s) in {task.finished - task.started:.2f} s")
        return 0
    print(f"plan {plan.name!r} {task.status}: {task.failure}", file=sys.stderr)
    return 1


def _resume_alone(args: argparse.Namespace, *options: str) -> None:
    """``--resume`` runs what a crash left unfinished: with an option that moves nothing it would be
    silently ignored, so the combination is refused."""
    given = [o for o in options if getattr(args, o[2:].replace("-", "_"), False)]
    if args.resume and given:
        raise RepacError(f"--resume cannot go with {given[0]}: a resumed run moves the robot "
                         f"(leave out --resume to {given[0][2:]} the whole plan)")


def _board_file_exists(config: Any) -> None:
    """A dry run reads the blackboard file and writes nothing: opening a missing one would create it
    (empty, with its lock), so a missing file is refused before the application starts."""
    if config is None or config.stage < 2:
        return
    table = config.components.get("blackboard")
    path = table.get("path", "repac-state.sqlite") if isinstance(table, dict) else None
    if isinstance(path, str) and path != ":memory:" and not Path(path).exists():
        raise RepacError(f"no blackboard file {path} (the dry run reads it; run the application once or "
                         "seed the board first, or set components.blackboard.path)")


def _check_plan(app: Application, plan: Any) -> int:
    """``repac run PLAN --check``: the plan loaded (skills, parameters, references), then each
    step's literal parameters asked of the robot (reachability); nothing moves. Exit 1 on
    any refusal, each naming its step, parameter and reason."""
    from .plan_check import check_plan

    problems, checked = check_plan(plan, app.manager.skill_class, app.robot)
    for problem in problems:
        print(f"{plan.source}: {problem}", file=sys.stderr)
    robot = _asked(app, checked)
    if problems:
        print(f"plan {plan.name!r}: {len(problems)} problem(s) in {len(plan.steps)} step(s) ({robot}); "
              "nothing moved", file=sys.stderr)
        return 1
    print(f"plan {plan.name!r} checked: {len(plan.steps)} step(s), {robot}; nothing moved")
    return 0


def _asked(app: Application, checked: int) -> str:
    """What the reachability check asked, for its summary line."""
    if app.robot is None:
        return "no robot configured: nothing asked of one"
    return f"{checked} step(s) asked of robot {app.robot.info.name!r}"


def _dry_run(app: Application, plan: Any, as_json: bool, planned: dict[str, Any] | None = None) -> int:
    """``--dry-run``: the reachability check (``--check``), then the symbolic run
    (:mod:`repac_core.dry_run`); exit 1 if either refuses a step, else 0."""
    from .dry_run import dry_run
    from .plan_check import check_plan

    problems, checked = check_plan(plan, app.manager.skill_class, app.robot)
    report = dry_run(plan, app.services, app.manager.skill_class)
    if as_json:
        _dump({**(planned or {}), **report.to_json(), "ok": report.ok and not problems,
               "check": [str(p) for p in problems]})
        return EXIT_FAILED if problems or not report.ok else EXIT_OK
    for problem in problems:
        print(f"{plan.source}: {problem}", file=sys.stderr)
    if not problems and app.robot is not None:  # what the robot was asked, as --check says it
        print(f"plan {plan.name!r} checked: {len(plan.steps)} step(s), {_asked(app, checked)}; nothing moved")
    stream = sys.stdout if report.ok else sys.stderr
    for line in report.lines():
        print(line, file=stream)
    return EXIT_FAILED if problems or not report.ok else EXIT_OK


def _mission(manager: SkillsManager, args: argparse.Namespace) -> int:
    """``repac mission``: signals as for ``repac run``.

    Exit status: 0 achieved (or planned, with ``--plan-only``; planned and every step going ahead,
    with ``--dry-run``), 1 a task failed or the goal was not reached (``--dry-run``: a step refused), 2 bad input (raised: the configuration, mission, domain, symbol map or action
    table), 3 planning failed (no plan exists, the planner timed out or crashed), 130 / 143 stopped
    by SIGINT / SIGTERM."""
    with _signals("repac mission") as guard:
        return guard.exit_code(_run_mission(manager, args))


def _run_mission(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .app import Application
    from .backend import PlannerCrash, PlanningFailure  # stage 3 only

    _resume_alone(args, "--plan-only", "--dry-run")
    if args.dry_run:
        from .config import DEFAULT_FILE, load_config

        source = args.config or (DEFAULT_FILE if Path(DEFAULT_FILE).exists() else None)
        _board_file_exists(load_config(source) if source else None)
    app = Application.from_file(args.config, manager=manager)
    try:
        planner = app.planner
        mission = planner.load_mission(args.mission)
        if args.dry_run:
            result = planner.plan(mission, args.backend)
            if not args.json:
                print(f"plan by {result.backend} in {result.seconds:.2f} s ({len(result.plan.steps)} step(s)), "
                      "tried symbolically:")
            return _dry_run(app, result.plan, args.json, {"backend": result.backend, "seconds": result.seconds})
        if args.plan_only:
            result = planner.plan(mission, args.backend)
            if args.json:
                _dump({"problem_file": str(result.problem_file), "problem": result.problem,
                       "backend": result.backend, "seconds": result.seconds,
                       "steps": [{"skill": step.skill, "parameters": step.parameters} for step in result.plan.steps]})
                return 0
            print(f"; PDDL problem written to {result.problem_file}\n{result.problem}")
            print(f"plan by {result.backend} in {result.seconds:.2f} s ({len(result.plan.steps)} step(s)):")
            for index, step in enumerate(result.plan.steps, 1):
                arguments = " ".join(f"{k}={v}" for k, v in step.parameters.items())
                print(f"  {index:3}. {step.skill} {arguments}")
            return 0
        app.tasks.on_progress = _StepPrinter()
        tell = lambda text: print(f"-- {text}", flush=True)  # noqa: E731
        if args.resume:
            from .mission_resume import resume_mission

            report = resume_mission(app, mission, args.backend, on_event=tell)
        else:
            report = app.run_mission(mission, args.backend, on_event=tell)
    except (*PlanningFailure, PlannerCrash) as error:
        kind = {"NoPlanError": "no plan", "PlannerTimeout": "planner timeout"}.get(type(error).__name__,
                                                                                 "planner crash")
        raise CommandFailed(str(error), kind, EXIT_PLANNING_FAILED) from error
    finally:
        app.close()
    print(report.summary())
    return 0 if report.achieved else 1


def _subtypes(args: argparse.Namespace) -> dict[str, str]:
    """The type hierarchy: the blackboard's ``subtypes`` of ``--config`` (default: ./repac.toml if
    present), then each ``--subtype``."""
    from .config import load_config

    subtypes: dict[str, str] = {}
    config = args.config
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


def _action_table(args: argparse.Namespace) -> dict[str, Any]:
    """The planner's action table of ``--config`` (its planning view of the skills), unchecked against
    any domain: ``domain generate`` writes the domain from it."""
    from .action_table import read_entries
    from .config import load_config

    if not args.config:
        return {}
    planner = load_config(args.config).components.get("planner", {})
    try:
        return read_entries(planner.get("actions") if isinstance(planner, dict) else None)
    except RepacError as error:
        raise RepacError(f"{args.config}: components.planner.{error}") from None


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
    from .output_file import check_output, write_output

    check_output(args.output, [args.config])
    text = generate_domain((manager.describe(n) for n in manager.skills), args.name,
                           subtypes=_subtypes(args), narrow=_narrowing(args.narrow), actions=_action_table(args))
    if args.output:
        write_output(args.output, text)
        print(f"wrote {args.output}")
    else:
        print(text, end="")
    return 0


def _domain_check(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .domain_tools import check_domain, skills_outside
    from .pddl import read_domain

    domain = read_domain(args.domain)
    descriptions = [manager.describe(n) for n in manager.skills]
    problems = check_domain(domain, descriptions, _subtypes(args), _action_table(args))
    for problem in problems:
        print(problem)
    outside = skills_outside(domain, descriptions, _action_table(args))
    if outside:
        print(f"note: planning skills that are no action of this domain: {', '.join(outside)}")
    print(f"{args.domain}: {len(problems)} mismatch(es) with the installed skills")
    return 1 if problems else 0


def _domain_diff(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .domain_diff import diff_domains
    from .pddl import read_domain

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
                                            "type hierarchy (default: $REPAC_CONFIG, else ./repac.toml if present)")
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


Handler = Callable[["SkillsManager", argparse.Namespace], int]


def build_parser(manager: SkillsManager, argv: Sequence[str] = ()) -> argparse.ArgumentParser:
    """The ``repac`` parser; ``argv`` (the command line) tells ``repac demo`` which application's
    options to add (none unless the command is ``demo``; every option without ``argv``)."""
    parser = argparse.ArgumentParser(prog="repac", description="Skills-based robot applications.",
                                     epilog=EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"repac {_version()}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="log more: -v the library's progress (INFO), -vv everything (DEBUG)")
    parser.add_argument("-q", "--quiet", action="store_true", help="log errors only")
    commands = parser.add_subparsers(dest="command", required=True)

    skills = commands.add_parser("skills", help="list or show the installed skills")
    skills_commands = skills.add_subparsers(dest="skills_command", required=True)
    listing = skills_commands.add_parser("list", help="what every plugin registered, and what failed")
    listing.add_argument("--strict", action="store_true", help="exit 1 if anything failed to load")
    listing.add_argument("--json", action="store_true", help="one JSON array of the report's rows")
    listing.set_defaults(handler=_skills_list)
    show = skills_commands.add_parser("show", help="one skill's description (Tables 1 and 2 layout)")
    show.add_argument("name")
    show.add_argument("--json", action="store_true", help="the description as JSON (with where it comes from)")
    show.set_defaults(handler=_skills_show)

    reuse = skills_commands.add_parser("reuse", help="which skills each stage (or application) reuses from "
                                                     "those before")
    reuse.add_argument("stages", nargs="+", metavar="STAGE=PATH[,PATH]",
                       help="a stage (or application) name and its plan files, folders of plans or PDDL "
                            "domains (their actions), in order")
    reuse.set_defaults(handler=_skills_reuse)

    run = commands.add_parser("run", help="run an action plan (YAML) and show its progress")
    run.add_argument("plan", help="the plan file")
    run.add_argument("--config", help="application configuration (default: $REPAC_CONFIG, else ./repac.toml if present)")
    run.add_argument("--check", action="store_true",
                     help="check the plan and ask the robot about every pose (reachable?); move nothing")
    run.add_argument("--dry-run", action="store_true",
                     help="--check, then apply each step's preconditions and effects to a copy of the blackboard "
                          "and KB: the first step that cannot go ahead, or the final state's difference; move "
                          "nothing, write nothing (exit 1: a step refused)")
    run.add_argument("--json", action="store_true", help="with --dry-run: the report as JSON")
    run.add_argument("--resume", action="store_true", help="go on with the plan's task a crash left unfinished "
                                                           "(not with --check or --dry-run: refused, exit 2)")
    run.set_defaults(handler=_run)

    mission = commands.add_parser("mission", help="plan and run a mission (stage 3)")
    mission.add_argument("mission", help="the mission file (YAML)")
    mission.add_argument("--config", help="application configuration (default: $REPAC_CONFIG, else ./repac.toml)")
    mission.add_argument("--plan-only", action="store_true", help="print the PDDL problem and the plan; move nothing")
    mission.add_argument("--backend", help="planner backend (default: the configured one)")
    mission.add_argument("--dry-run", action="store_true",
                         help="plan, then run the plan symbolically on a copy of the blackboard and KB (as "
                              "repac run --dry-run); move nothing, write nothing")
    mission.add_argument("--json", action="store_true",
                         help="with --plan-only or --dry-run: the report as JSON")
    mission.add_argument("--resume", action="store_true",
                         help="go on with the mission's task a crash left unfinished (its recorded plan), then "
                              "replan from the world as it is now if needed (not with --plan-only or "
                              "--dry-run: refused, exit 2)")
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
    command = _command(argv)
    add_demo_command(commands, demos, chosen_app(command), configure=not argv or command[:1] == ("demo",))
    return parser


def _command(words: Sequence[str]) -> tuple[str, ...]:
    """The command line from the command's name on (``-v``, ``-q``... before it left off)."""
    words = tuple(words)
    for index, word in enumerate(words):
        if not word.startswith("-"):
            return words[index:]
    return ()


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
    _configure_logging(words)
    if manager is None:
        from .manager import SkillsManager

        manager = SkillsManager(installed=_command(words)[:2] not in _NO_PLUGINS)
        manager.load()
    parser = build_parser(manager, words)
    args = parser.parse_args(argv)
    from .interrupts import Interrupted

    try:
        _default_config(args)
        return args.handler(manager, args)
    except Interrupted as error:  # a signal stopped the run before a task could start
        print(f"repac: {error}", file=sys.stderr)
        return error.exit_code
    except RepacError as error:
        kind, code = getattr(error, "kind", "error"), getattr(error, "exit_code", EXIT_USAGE)
        print(f"repac: {kind}: {error}", file=sys.stderr)
        if getattr(args, "json", False):  # scripts get a JSON document on every outcome
            _dump({"ok": False, "error": str(error), "kind": kind, "exit": code})
        return code
    except KeyboardInterrupt:
        return EXIT_SIGINT


#: The core's commands whose ``--config`` defaults to ``$REPAC_CONFIG`` (else ./repac.toml if present).
_CONFIGURED = {"run", "mission", "domain", "market"}


def _default_config(args: argparse.Namespace) -> None:
    if args.command in _CONFIGURED and getattr(args, "config", "") is None:
        from .config import default_config_file

        found = default_config_file()
        args.config = None if found is None else str(found)


def _configure_logging(words: Sequence[str]) -> None:
    """``-v`` / ``-q`` (before the command) set the level of the library's log; read before the
    plugins load, so that what loading logs is shown too."""
    level = logging.WARNING
    for word in words:
        if not word.startswith("-"):
            break  # the command: later options are its own
        if word in ("-q", "--quiet"):
            level = logging.ERROR
        elif word == "--verbose" or (len(word) > 1 and set(word[1:]) == {"v"}):
            steps = 1 if word == "--verbose" else len(word) - 1
            level = max(logging.DEBUG, level - 10 * steps)
    root = logging.getLogger()
    root.setLevel(level)
    if not any(isinstance(h, _StderrHandler) for h in root.handlers):
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("repac: %(levelname)s: %(name)s: %(message)s"))
        root.addHandler(handler)


class _StderrHandler(logging.StreamHandler):
    """Writes to the ``sys.stderr`` of the moment (``main()`` may run many times in one process)."""

    def emit(self, record: logging.LogRecord) -> None:
        self.stream = sys.stderr
        super().emit(record)


if __name__ == "__main__":
    sys.exit(main())

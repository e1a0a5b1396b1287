"""``repac remote CELL ...``: run plans and missions on a served cell, command and follow its tasks."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from typing import Any

from repac_core.cli import EXIT_FAILED, EXIT_OK, EXIT_PLANNING_FAILED
from repac_core.task import Progress, TaskStatus

from .client import RemoteCell, RemoteTask
from .plans import mission_data, plan_data
from .zconfig import DEFAULT_ENDPOINT, ENDPOINT_VARIABLE

COMMANDS = ("hold", "unhold", "stop", "abort")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("cell", help="the served cell's name")
    parser.add_argument("--connect", action="append", metavar="ENDPOINT",
                        help=f"zenoh endpoint of the cell, repeatable (default: ${ENDPOINT_VARIABLE}, else "
                             f"{DEFAULT_ENDPOINT})")
    parser.add_argument("--zenoh-config", metavar="FILE", help="zenoh's own configuration file (JSON5)")
    parser.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for an answer (default 5)")
    actions = parser.add_subparsers(dest="action", required=True)
    run = actions.add_parser("run", help="run an action plan on the cell and show its progress")
    run.add_argument("plan")
    mission = actions.add_parser("mission", help="plan and run a mission on the cell (stage 3 there)")
    mission.add_argument("mission")
    mission.add_argument("--backend")
    for command in COMMANDS:
        sub = actions.add_parser(command, help=f"{command} a task (default: the running one)")
        sub.add_argument("task", nargs="?", type=int)
    status = actions.add_parser("status", help="the cell's tasks; --follow prints its events as they come")
    status.add_argument("--follow", action="store_true")
    actions.add_parser("skills", help="the cell's skills")


def handler(manager: Any, args: argparse.Namespace) -> int:
    if args.action == "run":  # a file the user names is read before anything waits on the network
        plan_data(args.plan)
    elif args.action == "mission":
        mission_data(args.mission)
    cell = RemoteCell(args.cell, connect=args.connect, config_file=args.zenoh_config, timeout=args.timeout)
    try:
        return _ACTIONS.get(args.action, _command)(cell, args)
    finally:
        cell.close()


def _print_progress(cell: str, item: Progress) -> None:
    print(f"[{cell}] [{item.index + 1}/{item.total}] {item.step} ({item.skill}) {item.status}", flush=True)


def _lost_report(task: RemoteTask) -> str:
    step = task.steps[task.current_step] if 0 <= task.current_step < len(task.steps) else "-"
    done = ", ".join(task.done_steps) or "none"
    return (f"cell {task.cell.name!r} lost during task {task.id} (step {task.current_step + 1}/{len(task.steps)} "
            f"{step!r}); steps done: {done}")


def _run(cell: RemoteCell, args: argparse.Namespace) -> int:
    cell.on_progress = lambda item: _print_progress(cell.name, item)
    task = cell.submit(args.plan)
    status = task.wait()
    if task.lost:  # the task did not end done: a failed task (the message says the cell was lost)
        print(_lost_report(task), file=sys.stderr)
        return EXIT_FAILED
    if status is TaskStatus.DONE:
        print(f"plan {task.plan!r} done on cell {cell.name!r}: {len(task.steps)} step(s) in "
              f"{(task.finished or 0) - (task.started or 0):.2f} s")
        return 0
    print(f"plan {task.plan!r} {status} on cell {cell.name!r}: {task.failure}", file=sys.stderr)
    return 1


def _mission(cell: RemoteCell, args: argparse.Namespace) -> int:
    cell.on_progress = lambda item: _print_progress(cell.name, item)
    report = cell.run_mission(args.mission, args.backend, on_event=lambda text: print(f"-- {text}", flush=True))
    if report.status == "planning failed":  # as `repac mission` on the cell itself
        print(f"repac: {report.summary()}", file=sys.stderr)
        return EXIT_PLANNING_FAILED
    print(report.summary())
    return EXIT_OK if report.achieved else EXIT_FAILED


def _command(cell: RemoteCell, args: argparse.Namespace) -> int:
    reply = cell.command(args.action, args.task)
    print(f"{args.action}: task {reply['task']} on cell {cell.name!r} ({reply['status']})")
    return 0


def _skills(cell: RemoteCell, args: argparse.Namespace) -> int:
    for description in cell.skills():
        print(f"{description.name:24} {description.description}")
    return 0


def _status(cell: RemoteCell, args: argparse.Namespace) -> int:
    for task_id, plan, status in cell.status():
        print(f"task {task_id:4} {status!s:8} {plan}", flush=True)
    if not args.follow:
        return 0
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    cell.subscribe(lambda event: print(f"[{cell.name}] {time.strftime('%H:%M:%S')} {event}", flush=True))
    cell.on_progress = lambda item: _print_progress(cell.name, item)

    def on_liveliness(alive: bool) -> None:
        print(f"[{cell.name}] cell {'joined' if alive else 'lost'}", flush=True)
    cell.on_liveliness(on_liveliness)
    print(f"following cell {cell.name!r} (Ctrl-C ends)", flush=True)
    stop.wait()
    return 0


_ACTIONS = {"run": _run, "mission": _mission, "status": _status, "skills": _skills}

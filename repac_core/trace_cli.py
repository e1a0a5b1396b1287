"""``repac trace list`` and ``repac trace show TASK [--json]``: the execution record from the shell.

Both only read the record (beside a process that writes it). The file is
``--file``, else the one the configuration names (``--config``, default
``./repac.toml``): its ``[record] path``, else its blackboard's file.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from .errors import RepacError


def add_trace_commands(commands: Any) -> None:
    """Add the ``trace`` subcommand to the ``repac`` parser's subcommands."""
    trace = commands.add_parser("trace", help="the execution record: what every task did, in order")
    trace_commands = trace.add_subparsers(dest="trace_command", required=True)
    where = argparse.ArgumentParser(add_help=False)
    where.add_argument("--file", help="the record's SQLite file (default: the configuration's)")
    where.add_argument("--config", help="application configuration (default: ./repac.toml if present)")
    listing = trace_commands.add_parser("list", parents=[where], help="every recorded task, one line each")
    listing.set_defaults(handler=_list)
    show = trace_commands.add_parser("show", parents=[where], help="one task's events, in order, with times")
    show.add_argument("task", type=int, help="the task's number in the record (`repac trace list`)")
    show.add_argument("--json", action="store_true", help="the task and its events as JSON")
    show.set_defaults(handler=_show)


def record_file(args: argparse.Namespace) -> Path:
    """The record file ``--file`` or the configuration names; an error says what to give."""
    if args.file:
        return Path(args.file)
    from .config import DEFAULT_FILE, load_config

    source = args.config or (DEFAULT_FILE if Path(DEFAULT_FILE).is_file() else None)
    if source is None:
        raise RepacError("trace: no record file: give --file FILE or --config CFG (no ./repac.toml here)")
    config = load_config(source)
    board = config.components.get("blackboard", {}).get("path", "repac-state.sqlite") if config.stage >= 2 else None
    path = config.record_path or (board if board != ":memory:" else None)
    if not config.record_enabled or path is None:
        raise RepacError(f"{source}: keeps no execution record (set [record] path)")
    return Path(path)


def _when(seconds: float) -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(seconds)) + f".{int(seconds % 1 * 1000):03d}"


def task_line(task: Any) -> str:
    """One line: number, plan, outcome, and for a task that never ended whether its process is gone."""
    from .record import process_alive

    if task.unfinished:
        state = (f"unfinished, process {task.pid} still running" if process_alive(task.pid)
                 else f"unfinished: process {task.pid} ended without finishing it")
        outcome = f"{task.status} ({state})"
    else:
        outcome = f"{task.status} in {task.finished - task.started:.2f} s"
    resumed = f", resumes task {task.resumes}" if task.resumes else ""
    return f"task {task.id}: plan {task.plan!r} ({task.steps} step(s), {task.source}){resumed}: " \
           f"{_when(task.started)}, {outcome}"


def _list(manager: Any, args: argparse.Namespace) -> int:
    from .record import read_tasks

    path = record_file(args)
    tasks = read_tasks(path)
    if not tasks:
        print(f"{path}: no tasks recorded")
    for task in tasks:
        print(task_line(task))
    return 0


def event_line(start: float, event: Any) -> str:
    """One event of a task: seconds since the task started, kind, what."""
    data = event.data
    head = f"  {event.time - start:9.3f} s  "
    if event.kind == "step":
        payload = data.get("parameters", data.get("results")) if isinstance(data, dict) else data
        return f"{head}step {event.name} ({data.get('skill', '?')}) {event.what} {json.dumps(payload)}"
    if event.kind == "status":
        why = ""
        if data:
            why = f" ({data.get('detail') or ''}{'; ' if data.get('detail') and data.get('error') else ''}" \
                  f"{data.get('error') or ''})"
        return f"{head}{event.name}: {event.what}{why}"
    if event.kind == "board":
        what = f" {json.dumps(data['parameters'])}" if data else ""
        return f"{head}board {event.what} {event.name}{what}"
    if event.what == "plan" and isinstance(data, dict):  # a planned plan's steps, recorded with its task
        return f"{head}task plan recorded: {len(data.get('steps', []))} step(s)"
    return f"{head}task {event.what}"


def resume_plan(app: Any, plan: Any) -> Any:
    """``repac run PLAN --resume``: run the plan's unfinished task on from where the record says."""
    from .resume import find_resume_point, restore_world

    if app.record is None:
        raise RepacError(f"{app.config.source}: --resume needs the execution record, and this application "
                         "keeps none (set [record] path, or use a blackboard file)")
    point = find_resume_point(app.record.path, plan)
    print(point.note, flush=True)
    print(restore_world(app.robot, point), flush=True)
    task = app.submit(plan, first_step=point.first_step, results=point.results, resumes=point.task.id)
    task.wait()
    return task


def _show(manager: Any, args: argparse.Namespace) -> int:
    from .record import read_task

    task, events = read_task(record_file(args), args.task)
    if args.json:
        json.dump({"task": task.to_dict(), "events": [e.to_dict() for e in events]}, sys.stdout, indent=1)
        print()
        return 0
    print(task_line(task))
    for event in events:
        print(event_line(task.started, event))
    if task.failure:
        print(f"  failure: {task.failure}")
    done = [e.name for e in events if e.kind == "step" and e.what == "done"]
    print(f"  {len(done)} of {task.steps} step(s) done" + (f": {', '.join(done)}" if done else ""))
    return 0

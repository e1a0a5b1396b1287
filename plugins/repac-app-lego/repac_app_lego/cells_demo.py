"""``repac demo --cells N``: one refill mission over N served LEGO cells, judged in every simulation.

Each cell is a ``repac serve`` process of its own (set up by
:func:`repac_app_lego.served_cell.prepare`: its own MuJoCo cell, blackboard and storage,
served over zenoh on loopback). The coordinator in this process
plans the stage-3 refill mission once over all of them (:mod:`repac_zenoh.multicell`: each
cell a PDDL object, Fast Downward on the combined problem), runs every action on the cell
owning its objects -- the cells side by side -- and then asks each cell for its stage-3
ground-truth check. The makespan (simulated time, the fair measure: each cell runs as fast
as it can compute) is printed next to the same steps run one after the other.

The cell processes end with the demo, whatever ends it: the mission's end, a failure,
Ctrl-C or SIGTERM (each is sent SIGTERM and waited for), and they are started with a
parent-death signal, so that even a killed demo leaves no cell running.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from repac_core.errors import RepacError
from repac_zenoh import Coordinator, connect
from repac_zenoh.multicell import run_planned

from .served_cell import cell_config
from .stage2_products import load_data
from .stage3 import stage3_files

START_TIMEOUT = 300.0  # s: a cell loads every plugin, builds its scene and runs its survey
STOP_TIMEOUT = 30.0
_PR_SET_PDEATHSIG = 1


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    """Linux: the cell gets SIGTERM if the demo process dies without stopping it."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


class CellProcess:
    """One served cell process; its output is collected (and shown when it fails)."""

    def __init__(self, name: str, folder: Path, seed: int, refill: int, data_dir: str | None) -> None:
        self.name, self.folder = name, folder
        self.endpoint = f"tcp/127.0.0.1:{_free_port()}"
        self.lines: list[str] = []
        self.ready = threading.Event()
        self.serving = False  # it printed "serving on": its prepare function ran, its session is open
        config = folder / "repac.toml"
        config.write_text(cell_config(name, folder, data_dir), encoding="utf-8")
        args = [sys.executable, "-m", "repac_core", "serve", "--config", str(config), "--name", name,
                "--listen", self.endpoint, "--prepare", "repac_app_lego.served_cell:prepare",
                "--prepare-option", f"seed={seed}", "--prepare-option", f"refill={refill}"]
        if data_dir:
            args += ["--prepare-option", f"data_dir={data_dir}"]
        env = {**os.environ, "PYTHONUNBUFFERED": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
        self.proc = subprocess.Popen(args, cwd=folder, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, env=env, start_new_session=True,
                                     preexec_fn=_die_with_parent)
        self._reader = threading.Thread(target=self._read, name=f"repac-cell-output-{name}", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))
            if "serving on" in line:
                self.serving = True
                self.ready.set()
        self.ready.set()  # the process ended: whoever waits learns it from poll()

    def wait_ready(self, timeout: float) -> None:
        """Until the cell serves; a cell that ended first (its output closed, maybe not yet reaped)
        or did not serve in time raises with its own last lines -- its own error, not a timeout."""
        if self.ready.wait(timeout) and self.serving and self.proc.poll() is None:
            return
        if not self.serving:
            self._reader.join(STOP_TIMEOUT)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(STOP_TIMEOUT if self.ready.is_set() else 0.1)
        output = "\n".join(f"  {line}" for line in self.lines[-20:]) or "  (no output)"
        how = f"ended with exit {self.proc.returncode}" if self.proc.returncode is not None \
            else f"did not serve within {timeout:g} s"
        raise RepacError(f"cell {self.name!r} {how} before serving; its output:\n{output}")

    def stop(self) -> None:
        """SIGTERM, then wait; SIGKILL if it does not end."""
        if self.proc.poll() is None:
            self.proc.terminate()
            with contextlib.suppress(ProcessLookupError):
                self.proc.send_signal(signal.SIGCONT)  # a stopped process (Ctrl-Z) gets its SIGTERM too
            try:
                self.proc.wait(STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(STOP_TIMEOUT)
        self._reader.join(STOP_TIMEOUT)
        if self.proc.stdout is not None and not self._reader.is_alive():
            self.proc.stdout.close()


@contextlib.contextmanager
def served_cells(count: int, seed: int, refill: int, folder: Path, data_dir: str | None = None,
                 on_started: Callable[[list[CellProcess]], None] | None = None) -> Iterator[list[CellProcess]]:
    """``count`` served cells ``cell1``... (seeds ``seed``, ``seed + 1``...), all stopped at the end;
    ``on_started`` hears of the processes as soon as they exist (before they are ready)."""
    started: list[CellProcess] = []
    try:
        for i in range(1, count + 1):
            where = folder / f"cell{i}"
            where.mkdir(parents=True, exist_ok=True)
            started.append(CellProcess(f"cell{i}", where, seed + i - 1, refill, data_dir))
        if on_started is not None:
            on_started(started)
        for process in started:
            process.wait_ready(START_TIMEOUT)
        yield started
    finally:
        for process in started:
            process.stop()


@dataclass
class CellsRun:
    """A multi-cell refill: the mission's outcome and each cell's ground-truth check."""

    outcome: Any  # repac_zenoh.MultiCellOutcome
    checks: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.outcome.achieved and bool(self.checks) and all(c["ok"] for c in self.checks.values())


def run_mission(manager: Any, processes: list[CellProcess], *, sequential: bool = False,
                workdir: Path | None = None, data_dir: str | None = None,
                out: Callable[[str], None] = print) -> CellsRun:
    """The refill mission over the served cells, then every cell's check."""
    mission = stage3_files(load_data(data_dir))["mission"]
    cells = {p.name: connect(p.name, connect=[p.endpoint], timeout=10) for p in processes}
    try:
        coordinator = Coordinator(cells, on_event=lambda text: out(f"  -- {text}"))
        plan = coordinator.plan_mission(mission, manager, workdir=workdir, sequential=sequential)
        out(f"mission {mission.name} over {', '.join(cells)}: {len(plan.steps)} step(s) planned by {plan.backend} "
            f"in {plan.seconds:.3f} s (combined problem {plan.problem_file})")
        for run in plan.steps:
            after = ", ".join(str(i + 1) for i in run.after) or "-"
            out(f"  {run.planned.index + 1:3}. {run.planned}   (after: {after})")
        outcome = run_planned(cells, plan, coordinator.on_event, announce_losses=False)
        result = CellsRun(outcome)
        for name, cell in cells.items():
            if cell.alive:
                result.checks[name] = cell.query("check")
        return result
    finally:
        for cell in cells.values():
            cell.close()


def report(result: CellsRun, out: Callable[[str], None] = print) -> None:
    outcome = result.outcome
    out(outcome.summary())
    for name, check in result.checks.items():
        out(f"\n{name} (its own simulation):\n{check['table']}")
    concurrent, sequential = outcome.makespan(), outcome.sequential()
    if concurrent is not None and sequential:
        cells = len({s.planned.cell for s in outcome.plan.steps})
        out(f"\nmakespan: {concurrent:.2f} s simulated on {_plural(cells, 'cell')} side by side; the same steps "
            f"one after the other (one cell doing every job): {sequential:.2f} s; ratio {concurrent / sequential:.2f} "
            f"(wall {outcome.wall:.2f} s)")


def check_options(args: argparse.Namespace) -> str | None:
    """What is wrong with the options of ``repac demo --cells N`` (None: nothing)."""
    if args.cells < 1:
        return f"--cells must be 1 or more, got {args.cells}"
    if args.stage not in (None, 3):
        return "--cells runs the stage-3 refill mission (give no --stage, or --stage 3)"
    if args.refill is None:
        args.refill = 2
    slots = storage_slots(args.data_dir)
    if not 1 <= args.refill <= slots:
        return f"--refill {args.refill}: between 1 and {slots} (the storage has {slots} slots)"
    return None


def storage_slots(data_dir: str | None) -> int:
    """The storage's slot count in the cell's layout data (what ``--refill`` may empty)."""
    return sum(len(row) for row in load_data(data_dir).layout["storage"]["rows"])


def handler(manager: Any, args: argparse.Namespace) -> int:
    """``repac demo --cells N``: exit 0 when the mission is achieved and every cell's check passes.

    The cells' folder (configurations, blackboards, plans, in the temporary folder) is removed at
    the end (passed or interrupted) unless ``--keep``; a failing run keeps it for a look, and says so."""
    problem = check_options(args)
    if problem:
        print(f"repac demo: {problem}", file=sys.stderr)
        return 2
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    folder = Path(tempfile.mkdtemp(prefix="repac-cells-"))
    code = 1
    try:
        code = _run(manager, args, folder)
        return code
    except KeyboardInterrupt as interrupt:
        signum = interrupt.args[0] if interrupt.args else signal.SIGINT
        print(f"repac demo: {signal.Signals(signum).name}: every cell process stopped", file=sys.stderr, flush=True)
        code = 128 + signum
        return code
    except RepacError as error:
        print(f"repac demo: {error}", file=sys.stderr, flush=True)
        code = 2
        return code
    finally:
        signal.signal(signal.SIGTERM, previous)
        _tidy(folder, keep=args.keep or code in (1, 2))  # a failure's files help; an interrupt's do not


def _run(manager: Any, args: argparse.Namespace, folder: Path) -> int:
    started = time.perf_counter()
    print(f"starting {_plural(args.cells, 'served cell')} on loopback, {_plural(args.refill, 'storage slot')} "
          f"to refill each (seeds {args.seed}..{args.seed + args.cells - 1}; files in {folder})", flush=True)

    def announce(processes: list[CellProcess]) -> None:
        print(f"  started {', '.join(f'{p.name} on {p.endpoint} (pid {p.proc.pid})' for p in processes)}",
              flush=True)
    with served_cells(args.cells, args.seed, args.refill, folder, args.data_dir, announce) as processes:
        print(f"  every cell serving after {time.perf_counter() - started:.1f} s (scene set, survey run)",
              flush=True)
        result = run_mission(manager, processes, workdir=Path(args.plans) if args.plans else folder / "plan",
                             data_dir=args.data_dir, out=lambda text: print(text, flush=True))
        report(result, lambda text: print(text, flush=True))
    print(f"cells: {'PASS' if result.ok else 'FAIL'}; every cell process stopped", flush=True)
    return 0 if result.ok else 1


def _tidy(folder: Path, *, keep: bool) -> None:
    """Remove the cells' folder, or say where it stays."""
    if keep:
        print(f"files kept in {folder}", file=sys.stderr, flush=True)
    else:
        shutil.rmtree(folder, ignore_errors=True)
        print(f"files in {folder} removed (--keep keeps them)", flush=True)


def _plural(count: int, noun: str) -> str:
    return f"{count} {noun}{'' if count == 1 else 's'}"


def _raise_interrupt(signum: int, frame: Any) -> None:
    """SIGTERM ends the demo as Ctrl-C does (the cells are stopped on the way out), exit 143."""
    raise KeyboardInterrupt(signum)

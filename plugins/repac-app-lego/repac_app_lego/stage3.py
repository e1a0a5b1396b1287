"""Stage 3 on the simulated cell: the autonomous storage refill (Table 3 of the REpac paper).

``python -m repac_app_lego.stage3`` (or :func:`run_stage3` from ``repac demo
--stage 3``):

1. the world (simulator side, outside the skills): bricks dropped at seeded
   random poses into the cell's working area (``layout.yaml`` ``loose.region``),
   the storage partly filled (seeded), the arm at home;
2. what the robot knows beforehand (the blackboard, seeded from the layout data,
   never from the simulator): the gripper, the brick types, the storage slots and
   the bricks stored in them, the table area -- no loose brick;
3. an :class:`~repac_core.app.Application` configured for expansion stage 3
   (blackboard in a SQLite file, knowledge base over ``domains/lego/planning``,
   planner ``fast_downward`` with the ``look`` refresh plan and attempts);
4. the action plan ``domains/lego/stage3/survey.yaml``: ``find_missing_parts`` and
   ``detect_bricks`` (the detected bricks go onto the blackboard, so into the KB);
5. the mission ``domains/lego/stage3/refill.yaml`` ("the storage layout is
   complete"): planned (problem file and plan printed) and executed through
   :meth:`Application.run_mission` with execution monitoring;
6. the check in the simulation (ground truth): every storage slot holds exactly
   one brick, of its type, in place.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from repac_core import RepacError
from repac_core.app import Application
from repac_core.config import parse_config
from repac_core.task import Progress, TaskStatus
from repac_skills_lego.geometry import centre_on
from repac_skills_lego.stock import SUBTYPES

from .options import STAGE3_DEFAULTS, add_stage3_run_options
from .stage2 import ROBOT_NAME, SETTLE
from .stage2_products import GRIPPER, Stage2Data, load_data
from .state_files import start_state
from .viewing import add_watch_options, finish, watch

DEFAULT_STATE = "repac-stage3.sqlite"
STAGE3_FOLDER = "stage3"
TABLE = "table"
POSITION_TOLERANCE = 3.0e-3  # m: detection (<= 0.5 mm here) plus placement
ROTATION_TOLERANCE = 5.0  # deg
IN_SLOT = 0.010  # m: a brick whose centre is this near a slot's (in x, y) is in the slot


class Stage3Error(RepacError):
    """The stage-3 run cannot go ahead (bad options or data); raised before the robot moves."""


@dataclass(frozen=True)
class Scene:
    """The world as set up in the simulator (ground truth; the skills never see it)."""

    prefilled: dict[str, str]  # slot -> simulated brick stored there at the start
    dropped: list[str]  # simulated bricks dropped into the working area
    slots: int  # storage slots in the cell

    def stored(self, cell: Any) -> dict[str, tuple[str, str, str]]:
        """What the robot is told of the stored bricks: slot -> (brick id, brick type, colour),
        as :func:`seed_board` takes it."""
        return {slot: (brick, cell.bricks[brick].brick_type, cell.bricks[brick].colour)
                for slot, brick in self.prefilled.items()}


@dataclass(frozen=True)
class SlotCheck:
    slot: str
    slot_type: str
    bricks: tuple[str, ...]  # simulated bricks in the slot
    brick_type: str | None
    position_error: float  # m (nan when empty)
    rotation_error: float  # deg
    prefilled: bool

    @property
    def ok(self) -> bool:
        return (len(self.bricks) == 1 and self.brick_type == self.slot_type
                and self.position_error <= POSITION_TOLERANCE and self.rotation_error <= ROTATION_TOLERANCE)


@dataclass
class Stage3Result:
    ok: bool
    detected: int = 0
    missing: int = 0
    report: Any = None  # MissionReport
    checks: list[SlotCheck] = field(default_factory=list)
    planning: list[float] = field(default_factory=list)  # s per planning call
    wall: float = 0.0
    simulated: float = 0.0


def stage3_files(data: Stage2Data) -> dict[str, Path]:
    folder = data.folder / STAGE3_FOLDER
    planning = data.folder / "planning"
    return {"survey": folder / "survey.yaml", "look": folder / "look.yaml", "mission": folder / "refill.yaml",
            "domain": planning / "domain.pddl", "symbols": planning / "symbols.yaml"}


def action_table(data: Stage2Data) -> dict[str, Any]:
    """The planner's action table of ``stage3/repac.toml`` (the planning view of the skills: picks
    from the table area, places into storage slots), so the application checks the domain against
    the same table ``repac domain generate`` writes it from."""
    path = data.folder / STAGE3_FOLDER / "repac.toml"
    if not path.is_file():
        return {}
    with path.open("rb") as file:
        return dict(tomllib.load(file).get("components", {}).get("planner", {}).get("actions", {}))


# -- the world (simulator side) ---------------------------------------------------------------------
def _storage(data: Stage2Data) -> list[Any]:
    from repac_cell_mujoco.data import load_cell_data
    from repac_cell_mujoco.layout import storage_locations

    return storage_locations(load_cell_data(data.folder))


def set_up_scene(cell: Any, data: Stage2Data, seed: int, filled: int, extra: int) -> Scene:
    """Drop bricks into the working area and fill ``filled`` storage slots (both seeded).

    As many bricks of each type are dropped as the storage lacks, plus ``extra``
    more of random types, taken from the cell's bricks (loose ones, then those in
    the trays); the rest stay in their trays, outside the working area.
    """
    from repac_cell_mujoco.layout import resting_pose, storage_locations

    slots = storage_locations(cell.data)
    if not 0 <= filled <= len(slots):
        raise Stage3Error(f"--filled must be between 0 and {len(slots)} (the storage has {len(slots)} slots)")
    if extra < 0:
        raise Stage3Error("--extra must be 0 or more")
    rng = np.random.default_rng(seed)
    chosen = sorted(int(i) for i in rng.choice(len(slots), filled, replace=False))
    pool = list(reversed(cell.brick_names()))  # loose bricks (named last) first
    by_type: dict[str, list[str]] = {}
    for name in pool:
        by_type.setdefault(cell.bricks[name].brick_type, []).append(name)

    def take(brick_type: str) -> str:
        if not by_type.get(brick_type):
            raise Stage3Error(f"the cell has too few {brick_type} bricks for this scene "
                              f"(use fewer --extra or more --filled)")
        return by_type[brick_type].pop(0)

    prefilled = {slots[i].name: take(slots[i].brick_type) for i in chosen}
    needed = [s.brick_type for i, s in enumerate(slots) if i not in chosen]
    types = sorted(by_type)
    needed += [types[int(rng.integers(len(types)))] for _ in range(extra)]
    dropped = [take(t) for t in needed]
    cell.reset()
    for slot in slots:
        if slot.name in prefilled:
            cell.set_brick_pose(prefilled[slot.name], resting_pose(cell.data, slot, slot.brick_type))
    if dropped:
        cell.scatter_bricks(dropped, seed=seed, region=dict(data.layout["loose"]["region"]))
    cell.settle(0.2)
    return Scene(prefilled, dropped, len(slots))


# -- what the robot knows beforehand (layout data only) --------------------------------------------
def seed_board(board: Any, data: Stage2Data, prefilled: dict[str, tuple[str, str, str]]) -> None:
    """Gripper, brick types, storage slots (with what they hold), the table area; in one transaction.

    ``prefilled``: slot -> (brick id, brick type, colour) of the bricks known to be stored.
    """
    half = {name: spec["half_size"] for name, spec in data.bricks["types"].items()}
    with board.transaction() as tx:
        tx.add(GRIPPER, "gripper", holds=None, pad_half_height=float(data.cell["gripper"]["pad"]["half_height"]))
        for name, spec in data.bricks["types"].items():
            tx.add(name, "brick_type", half_size=list(spec["half_size"]), grip_opening=float(spec["grip_opening"]),
                   studs=list(spec["studs"]))
        tx.add(TABLE, "area", holds=None)
        for slot in _storage(data):
            stored = prefilled.get(slot.name)
            tx.add(slot.name, "storage_slot", pose=list(slot.pose), brick_type=slot.brick_type,
                   holds=stored[0] if stored else None)
            if stored:
                tx.add(stored[0], "brick", brick_type=stored[1], colour=stored[2], location=slot.name,
                       pose=list(centre_on(slot.pose, half[stored[1]])), assembled=False)


def make_application(manager: Any, cell: Any, data: Stage2Data, state: str | Path, *,
                     backend: str = "fast_downward", timeout: float = 60.0, attempts: int = 3,
                     workdir: str | Path | None = None) -> Application:
    """A stage-3 application on ``cell``: blackboard at ``state``, KB and planner from the LEGO data."""
    files = stage3_files(data)
    missing = [str(p) for p in files.values() if not p.is_file()]
    if missing:
        raise Stage3Error(f"stage-3 data missing: {', '.join(missing)}")
    config = parse_config({
        "application": {"name": "lego-stage3", "stage": 3},
        "components": {
            "blackboard": {"path": str(state), "subtypes": dict(SUBTYPES)},
            "knowledge_base": {"domain": str(files["domain"]), "symbols": str(files["symbols"])},
            "planner": {"backend": backend, "timeout": timeout, "refresh": str(files["look"]),
                        "attempts": attempts, "actions": action_table(data),
                        "workdir": str(workdir or tempfile.mkdtemp(prefix="repac-stage3-plans-"))},
        }}, source="<stage 3>")
    return Application(config, manager=manager, robot=cell)


# -- the check in the simulation ---------------------------------------------------------------------
def check_storage(cell: Any, data: Stage2Data, scene: Scene) -> list[SlotCheck]:
    """Every storage slot against the simulated bricks (ground truth, outside the skills)."""
    from repac_cell_mujoco.layout import storage_locations
    from repac_cell_mujoco.routines import placement_error

    out = []
    poses = {n: cell.brick_pose(n) for n in cell.brick_names()}
    for slot in storage_locations(cell.data):
        inside = tuple(n for n, pose in poses.items()
                       if math.dist(pose[:2], slot.pose[:2]) <= IN_SLOT and abs(pose[2] - slot.pose[2]) < 0.02)
        error = angle = float("nan")
        kind = None
        if len(inside) == 1:
            kind = cell.bricks[inside[0]].brick_type
            half = data.bricks["types"][kind]["half_size"]
            error, angle = placement_error(cell, inside[0], centre_on(slot.pose, half))
        out.append(SlotCheck(slot.name, slot.brick_type, inside, kind, error, angle, slot.name in scene.prefilled))
    return out


def format_checks(checks: Sequence[SlotCheck]) -> str:
    lines = [f"{'slot':<12} {'takes':<10} {'holds (simulation)':<20} {'type':<10} {'position':>11} "
             f"{'rotation':>10}  result", "-" * 86]
    for c in checks:
        held = ", ".join(c.bricks) or "-"
        held += " (before)" if c.prefilled else ""
        error = f"{c.position_error * 1e3:8.3f} mm" if len(c.bricks) == 1 else ""
        angle = f"{c.rotation_error:6.3f} deg" if len(c.bricks) == 1 else ""
        lines.append(f"{c.slot:<12} {c.slot_type:<10} {held:<20} {c.brick_type or '-':<10} {error:>11} "
                     f"{angle:>10}  {'PASS' if c.ok else 'FAIL'}")
    lines.append(f"{sum(c.ok for c in checks)}/{len(checks)} slots hold one brick of their type within "
                 f"{POSITION_TOLERANCE * 1e3:g} mm and {ROTATION_TOLERANCE:g} deg")
    return "\n".join(lines)


class _StepPrinter:
    def __init__(self, cell: Any, out: Callable[[str], None]) -> None:
        self.cell, self.out, self.started = cell, out, 0.0

    def __call__(self, progress: Progress) -> None:
        if progress.status == "started":
            self.started = self.cell.time
            return
        self.out(f"    [{progress.index + 1}/{progress.total}] {progress.step} ({progress.skill}) "
                 f"{progress.status} ({self.cell.time - self.started:.2f} s simulated)")


def _plan_lines(result: Any) -> list[str]:
    return [f"    {i:3}. {step.skill} " + " ".join(f"{k}={v}" for k, v in step.parameters.items())
            for i, step in enumerate(result.plan.steps, 1)]


# -- the run -------------------------------------------------------------------------------------------
def run(app: Application, cell: Any, data: Stage2Data, scene: Scene, out: Callable[[str], None],
        before_mission: Callable[[Application], None] | None = None, resume: bool = False) -> Stage3Result:
    """Survey, mission, check; ``before_mission(app)`` (tests) may change the world after detection.

    ``resume``: go on with the task a crash left unfinished (the survey's, or the mission's)."""
    files = stage3_files(data)
    wall, sim = time.perf_counter(), cell.time
    result = Stage3Result(ok=False)
    app.tasks.on_progress = _StepPrinter(cell, out)
    survey = app.load_plan(files["survey"])
    try:
        in_mission = resume and _resuming_mission(app, survey, out)
        surveyed = False
    except _MissionAfresh:
        in_mission, surveyed = False, True
    if not in_mission and not surveyed:
        result.ok = _survey(app, survey, out, result, resume)
        if not result.ok:
            return result
    if before_mission is not None:
        before_mission(app)
    report = _mission(app, files, out, result, resume=in_mission)
    app.tasks.on_progress = None
    cell.settle(SETTLE)
    result.wall, result.simulated = time.perf_counter() - wall, cell.time - sim
    out(report.summary())
    result.checks = check_storage(cell, data, scene)
    result.ok = report.achieved and all(c.ok for c in result.checks)
    return result


def _resuming_mission(app: Application, survey: Any, out: Callable[[str], None]) -> bool:
    """Whether the task to go on with is the mission's (else the survey's); refuses when there is none.

    A survey that ended done before the mission started: its world comes back and the mission runs."""
    from repac_core.record import plan_source, read_checkpoint, read_tasks
    from repac_core.resume import ResumePoint, restore_world

    from .resuming import ResumeError

    tasks = read_tasks(app.record.path) if app.record is not None else []
    last = tasks[-1] if tasks else None
    if last is not None and not last.unfinished and last.status == "done" and last.source == plan_source(survey.source):
        point = ResumePoint(last, len(survey.steps), checkpoint=read_checkpoint(app.record.path, [last.id]))
        out(f"the survey (task {last.id}) was done, the mission had not started: {restore_world(app.robot, point)}")
        raise _MissionAfresh
    if last is None or not last.unfinished:
        raise ResumeError(f"{app.record.path if app.record else 'the blackboard'}: no unfinished task in the "
                          "record: nothing to resume")
    return last.source != plan_source(survey.source)


class _MissionAfresh(Exception):
    """The survey was done: the mission runs as in a fresh run (after its world was restored)."""


def _survey(app: Application, survey: Any, out: Callable[[str], None], result: Stage3Result,
            resume: bool) -> bool:
    out(f"action plan {survey.source.rsplit('/', 1)[-1]}: {', '.join(s.skill for s in survey.steps)}")
    if resume:
        from repac_core.resume import find_resume_point, restore_world

        point = find_resume_point(app.record.path, survey)
        out(f"  {point.note}")
        out(f"  {restore_world(app.robot, point)}")
        task = app.submit(survey, first_step=point.first_step, results=point.results, resumes=point.task.id)
        task.wait()
    else:
        task = app.run(survey)
    if task.status is not TaskStatus.DONE:
        out(f"the survey failed: {task.failure}")
        return False
    missing, seen = task.results.get("missing", {}), task.results.get("detect", {})
    if not missing or not seen:  # counted done by their board writes, their results unknown
        out("  (survey resumed: its counts are not known)")
        return True
    result.missing, result.detected = missing["count"], seen["count"]
    by_type = ", ".join(f"{n} {t}" for t, n in missing["by_type"].items()) or "none"
    out(f"  missing parts: {missing['count']} ({by_type})")
    out(f"  detected in the working area: {seen['count']} brick(s)"
        + (f", {seen['unresolved']} unresolved blob(s)" if seen["unresolved"] else ""))
    for brick in seen["bricks"]:
        x, y = brick["pose"][:2]
        out(f"    {brick['id']}: {brick['colour']} {brick['brick_type']} at ({x:.4f}, {y:.4f}) m")
    return True


def _mission(app: Application, files: dict[str, Path], out: Callable[[str], None], result: Stage3Result,
             resume: bool) -> Any:
    planner = app.planner
    mission = planner.load_mission(files["mission"])
    if resume:
        from repac_core.mission_resume import resume_mission

        out(f"mission {files['mission'].name}: resumed")
        report = resume_mission(app, mission, on_event=lambda text: out(f"  -- {text}"))
        result.report = report
        result.planning += [a.plan.seconds for a in report.attempts]
        return report
    out(f"mission {files['mission'].name}: {mission.description} -- {len(mission.goal)} goal literal(s)")
    first = planner.plan(mission)
    result.planning.append(first.seconds)
    out(f"  PDDL problem written to {first.problem_file} (domain {first.problem_file.parent / 'domain.pddl'})")
    out(f"  plan by {first.backend} in {first.seconds:.3f} s ({len(first.plan.steps)} step(s); backend "
        f"{first.timings.get('backend', 0):.3f} s):")
    for line in _plan_lines(first):
        out(line)
    out("  executing with execution monitoring:")
    report = app.run_mission(mission, on_event=lambda text: out(f"  -- {text}"))
    result.report = report
    result.planning += [a.plan.seconds for a in report.attempts]
    for attempt in report.attempts[1:]:
        out(f"  replanned (attempt {attempt.number}, {attempt.plan.seconds:.3f} s):")
        for line in _plan_lines(attempt.plan):
            out(line)
    return report


def check_options(manager: Any, option: dict[str, Any]) -> None:
    """Refuse bad stage-3 options before anything moves, naming the option."""
    for name, least in (("seed", 0), ("filled", 0), ("extra", 0), ("attempts", 1)):
        if int(option[name]) < least:
            raise Stage3Error(f"--{name} must be at least {least}, got {option[name]}")
    if not float(option["timeout"]) > 0:
        raise Stage3Error(f"--timeout must be a positive number of seconds, got {option['timeout']}")
    backend = option["backend"] or STAGE3_DEFAULTS["backend"]
    known = sorted(getattr(manager, "planners", {}) or ())
    if known and backend not in known:
        raise Stage3Error(f"--backend {backend!r}: no such planner backend (installed: {', '.join(known)})")
    plans = Path(option["plans"]) if option["plans"] else None
    if plans is not None and (plans.exists() and not plans.is_dir() or not plans.parent.is_dir()):
        why = "is not a folder" if plans.exists() else f"its folder {plans.parent} does not exist"
        raise Stage3Error(f"--plans {plans}: {why} (the PDDL files go into an existing folder or a new one in one)")


def _check_unfinished(state: Path) -> None:
    """``--resume``: refuse before the header when the record has no unfinished task to go on with."""
    from repac_core.record import check_file, read_tasks

    if not state.exists():
        return  # start_state says so
    tasks = read_tasks(state) if check_file(state, board=True) is not None else []
    if not tasks:
        raise Stage3Error(f"--resume: {state}: no recorded task: nothing to resume")
    last = tasks[-1]
    if not last.unfinished and not (last.status == "done" and last.plan == "survey"):
        raise Stage3Error(f"--resume: {state}: the last task (task {last.id}, plan {last.plan!r}) ended {last.status}: "
                          "nothing to resume (run it without --resume)")


def run_stage3(manager: Any, args: argparse.Namespace,
               before_mission: Callable[[Application], None] | None = None) -> int:
    """The stage-3 demo; returns the exit status (0: every slot filled with a brick of its type)."""
    out = getattr(args, "out", None) or (lambda text: print(text, flush=True))
    option = {key: getattr(args, key, default) for key, default in STAGE3_DEFAULTS.items()}
    seed, filled, extra = int(option["seed"]), int(option["filled"]), int(option["extra"])
    state = Path(getattr(args, "state", None) or DEFAULT_STATE)
    try:
        data = load_data(getattr(args, "data_dir", None))
        resume = bool(getattr(args, "resume", False))
        check_options(manager, option)
        # the scene is new every run: so is what the robot knows of it (never a crashed task's board silently)
        said = start_state(state, resume=resume, fresh=bool(getattr(args, "fresh", False)), start_over=True)
        if resume:
            _check_unfinished(state)
        workdir = option["plans"] or tempfile.mkdtemp(prefix="repac-stage3-plans-")
        cell = manager.make_robot(ROBOT_NAME, {"data_dir": str(data.folder)})
        scene = set_up_scene(cell, data, seed, filled, extra)
        app = make_application(manager, cell, data, state, backend=option["backend"] or STAGE3_DEFAULTS["backend"],
                               timeout=float(option["timeout"]), attempts=int(option["attempts"]),
                               workdir=workdir)
    except (RepacError, FileNotFoundError, ValueError) as error:
        print(f"stage 3: {error}", file=sys.stderr)
        if not option["plans"] and "workdir" in locals():
            shutil.rmtree(workdir, ignore_errors=True)
        return 2
    try:
        return _run_on(app, cell, data, scene, state, args, out, before_mission, resume, seed, said)
    finally:
        if not option["plans"]:  # a temp folder this run made: gone with the run (--plans DIR keeps the files)
            shutil.rmtree(workdir, ignore_errors=True)
            out(f"(the PDDL files were in the temp folder {workdir}, removed; keep them with --plans DIR)")


def _run_on(app: Application, cell: Any, data: Stage2Data, scene: Scene, state: Path, args: argparse.Namespace,
            out: Callable[[str], None], before_mission: Any, resume: bool, seed: int, said: str) -> int:
    try:
        board = app.services["blackboard"].board
        if not resume:
            seed_board(board, data, scene.stored(cell))
        out(f"stage 3 on the simulated LEGO cell (seed {seed}): {len(scene.dropped)} brick(s) dropped into the "
            f"working area, {len(scene.prefilled)} of {scene.slots} storage slots filled; "
            f"blackboard {state} ({'resumed: the world comes back from its checkpoint' if resume else said})")
        viewing = watch(cell, args, out)
        ran = False
        try:
            result = run(app, cell, data, scene, out, before_mission, resume)
            ran = True
        except RepacError as error:
            print(f"stage 3: {error}", file=sys.stderr)
            return 1
        finally:
            finish(viewing, args, out, save=ran)
    finally:
        app.close()
    out("")
    out(format_checks(result.checks))
    planning = ", ".join(f"{s:.3f}" for s in result.planning)
    out(f"planning: {planning} s per call (first call shown above, then one per attempt of the mission run)")
    out(f"stage 3: {len(scene.dropped)} brick(s), {result.detected} detected, {result.missing} missing part(s); "
        f"{result.simulated:.2f} s simulated, {result.wall:.2f} s wall "
        f"(real-time factor {result.simulated / max(result.wall, 1e-9):.1f}); "
        f"{'PASS' if result.ok else 'FAIL'}")
    return 0 if result.ok else 1


def configure(parser: argparse.ArgumentParser) -> None:
    """The command-line options of ``python -m repac_app_lego.stage3``."""
    parser.add_argument("--state", metavar="PATH", default=DEFAULT_STATE,
                        help=f"blackboard file (SQLite; default ./{DEFAULT_STATE}, made afresh every run)")
    parser.add_argument("--resume", action="store_true",
                        help="go on with the run a crash left unfinished in --state (same --seed, --filled, --extra)")
    parser.add_argument("--fresh", action="store_true",
                        help="start over even if a crash left a task unfinished in --state (deletes that board)")
    add_stage3_run_options(parser)
    add_watch_options(parser)
    parser.add_argument("--data-dir", help="the cell's data folder (default: $REPAC_LEGO_DATA, else the copy of "
                                           "domains/lego this package carries)")


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from repac_core import SkillsManager

    parser = argparse.ArgumentParser(prog="python -m repac_app_lego.stage3",
                                     description="Stage 3: the autonomous storage refill (a mission).")
    configure(parser)
    args = parser.parse_args(argv)
    manager = SkillsManager()
    manager.load()
    return run_stage3(manager, args)


if __name__ == "__main__":
    raise SystemExit(main())

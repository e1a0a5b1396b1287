"""Order picking on the simulated cell, stage 2 (a plan naming objects) or 3 (a mission).

1. checked before anything is built: the orders (types, colours, trays), the
   configuration and every skill it and the plans name (installed?);
2. the world (simulator side, outside the skills): the cell with the order-picking
   layout (``layout.yaml``, the cell's ``layout`` key), mixed bricks scattered
   (seeded), the arm turned out of the camera's view;
3. what the robot knows beforehand (the blackboard, from the data only): the
   gripper, the brick types, the table area, one order slot per ordered brick;
4. the survey plan: ``detect_bricks`` puts the bricks it sees on the blackboard; the
   orders are checked against what it saw (unsolvable: named, the detections taken
   back, nothing moved);
5. stage 2 runs the order plan (``assign_item``, ``pick_brick``, ``place_brick`` per
   ordered brick); stage 3 plans and runs the mission "every open order is complete"
   over this application's PDDL domain and symbol map;
6. the judge (ground truth): every ordered brick in its compartment, of its type and
   colour; no other brick moved.
"""

from __future__ import annotations

import math
import sys
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from repac_core import RepacError
from repac_core.app import Application
from repac_core.blackboard_store import remove_board
from repac_core.config import parse_config
from repac_core.errors import ConfigError
from repac_core.files import toml_problem
from repac_core.pddl import Domain
from repac_core.plan import load_plan
from repac_core.task import TaskStatus

from .data import Files
from .orders import GRIPPER, TABLE, Order, Slot, check_supply, load_orders, order_slots, plan_data

ROBOT_NAME = "mujoco_cell"
DEFAULT_STATE = "repac-sorting.sqlite"
IN_SLOT = 0.010  # m: a brick whose centre is this near a compartment's (x, y) is in it
MOVED = 0.002  # m: a brick that is not ordered may move this little (contact settling)
SETTLE = 0.2  # s of simulated time before judging
_PATH_KEYS = {("robot", "layout"), ("components.knowledge_base", "domain"), ("components.knowledge_base", "symbols"),
              ("components.planner", "refresh")}


class SortingError(RepacError):
    """The order-picking run cannot go ahead; raised before the robot moves."""


class Unsolvable(SortingError):
    """What the camera sees cannot fill the orders (raised after the survey, before anything moves)."""


# -- configuration and skills ---------------------------------------------------------------------------
def read_config(path: Path, stage: int, state: str | Path) -> tuple[Any, dict[str, Any]]:
    """The application configuration at ``stage`` (2: no planner) and the robot's config;
    paths in the file are relative to it, the blackboard file is ``state``."""
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise ConfigError(str(path), "", f"cannot read: {error.strerror or error}") from error
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(str(path), *toml_problem(error)) from error
    for table, key in _PATH_KEYS:
        section = raw
        for part in table.split("."):
            section = section.get(part, {}) if isinstance(section, dict) else {}
        if isinstance(section, dict) and isinstance(section.get(key), str):
            section[key] = str(path.parent / section[key])
    raw.setdefault("application", {})["stage"] = stage
    components = raw.setdefault("components", {})
    components.setdefault("blackboard", {})["path"] = str(state)
    if stage == 2:  # the blackboard, and the knowledge base the skills read their predicates through
        raw["components"] = {k: v for k, v in components.items() if k in ("blackboard", "knowledge_base")}
    config = parse_config(raw, str(path))
    return config, dict(raw.get("robot", {}))


def check_skills(manager: Any, config: Any, files: Files, order_plan: dict[str, Any]) -> None:
    """Every skill the configuration, its plans and domain name must be installed; one message for all."""
    problems = []
    refresh = config.components.get("planner", {}).get("refresh")
    for path in (files.survey, *([Path(refresh)] if refresh else [])):
        problems += _plan_problems(manager, path)
    domain = config.components.get("knowledge_base", {}).get("domain")
    if domain:
        actions = Domain.read(domain).actions
        missing = sorted(a for a in actions if a not in manager.skills)
        if missing:
            problems.append(f"{domain}: the domain's action(s) {', '.join(missing)} are no installed skill")
    missing = sorted({s["skill"] for s in order_plan["steps"]} - set(manager.skills))
    if missing:
        problems.append(f"the order plan needs skill(s) {', '.join(missing)}, which are not installed")
    if problems:
        raise SortingError(f"{config.source}: the application names skills that are not installed:\n  "
                           + "\n  ".join(problems) + "\n(install them with: repac market install NAME)")


def _plan_problems(manager: Any, path: Path) -> list[str]:
    try:
        load_plan(path, manager.describe)
    except RepacError as error:
        return [str(error)]
    return []


# -- the world and what the robot knows -------------------------------------------------------------------
def make_cell(manager: Any, robot_config: dict[str, Any], seed: int) -> Any:
    """The cell with the order-picking layout, bricks scattered with ``seed``, the arm out of the camera's view."""
    config = {k: v for k, v in robot_config.items() if k != "name"}
    cell = manager.make_robot(robot_config.get("name", ROBOT_NAME), {**config, "seed": seed})
    cell.reset(joints=cell.camera_clear)
    cell.settle(SETTLE)
    return cell


def seed_board(board: Any, cell_data: Any, orders: list[Order], slots: list[Slot]) -> None:
    """Gripper, brick types, the table area, the orders and their slots, in one transaction."""
    with board.transaction() as tx:
        tx.add(GRIPPER, "gripper", holds=None, pad_half_height=float(cell_data.cell["gripper"]["pad"]["half_height"]))
        for name, spec in cell_data.bricks["types"].items():
            tx.add(name, "brick_type", half_size=list(spec["half_size"]), grip_opening=float(spec["grip_opening"]),
                   studs=list(spec["studs"]))
        tx.add(TABLE, "area", holds=None)
        for order in orders:
            tx.add(order.id, "order", tray=order.tray, status="open",
                   items=[{"type": t, "colour": c, "quantity": n} for t, c, n in order.items])
        for slot in slots:
            tx.add(slot.id, "order_slot", pose=list(slot.pose), brick_type=slot.brick_type, colour=slot.colour,
                   order=slot.order, status="open", holds=None)


# -- the judge (ground truth) ------------------------------------------------------------------------------
@dataclass(frozen=True)
class SlotCheck:
    slot: str
    wanted: str  # "red brick_2x2"
    bricks: tuple[str, ...]  # simulated bricks in the compartment
    got: str  # what the one brick there is, or "-"

    @property
    def ok(self) -> bool:
        return len(self.bricks) == 1 and self.got == self.wanted


@dataclass
class Judgement:
    slots: list[SlotCheck]
    moved: list[tuple[str, float]]  # bricks not ordered that moved, with how far (m)

    @property
    def ok(self) -> bool:
        return all(s.ok for s in self.slots) and not self.moved


def judge(cell: Any, slots: list[Slot], start: dict[str, tuple[float, ...]]) -> Judgement:
    """Every slot against the simulated bricks; every brick outside the slots against where it started."""
    poses = {n: cell.brick_pose(n) for n in cell.brick_names()}
    checks, inside_any = [], set()
    for slot in slots:
        inside = tuple(n for n, p in poses.items()
                       if math.dist(p[:2], slot.pose[:2]) <= IN_SLOT and abs(p[2] - slot.pose[2]) < 0.02)
        inside_any |= set(inside)
        got = f"{cell.bricks[inside[0]].colour} {cell.bricks[inside[0]].brick_type}" if len(inside) == 1 else "-"
        checks.append(SlotCheck(slot.id, f"{slot.colour} {slot.brick_type}", inside, got))
    moved = [(n, d) for n, p in poses.items() if n not in inside_any
             and (d := math.dist(p[:3], start[n][:3])) > MOVED]
    return Judgement(checks, sorted(moved))


def format_judgement(result: Judgement) -> str:
    lines = [f"{'slot':<10} {'wanted':<18} {'holds (simulation)':<20} {'is':<18} result", "-" * 76]
    for c in result.slots:
        lines.append(f"{c.slot:<10} {c.wanted:<18} {', '.join(c.bricks) or '-':<20} {c.got:<18} "
                     f"{'PASS' if c.ok else 'FAIL'}")
    lines.append(f"{sum(c.ok for c in result.slots)}/{len(result.slots)} ordered bricks in their compartments; "
                 + (f"{len(result.moved)} other brick(s) moved: "
                    + ", ".join(f"{n} {d * 1e3:.1f} mm" for n, d in result.moved) if result.moved
                    else "no other brick moved"))
    return "\n".join(lines)


# -- the run ----------------------------------------------------------------------------------------------------
@dataclass
class SortingResult:
    ok: bool = False
    judgement: Judgement | None = None
    detected: int = 0
    planning: list[float] = field(default_factory=list)  # s per planning call (stage 3)
    simulated: float = 0.0
    wall: float = 0.0
    bricks: int = 0


class SortingRun:
    """One order-picking run: everything checked, then the world, the survey, the orders filled, the judge."""

    def __init__(self, manager: Any, files: Files, order_file: Path, stage: int, state: Path, seed: int = 0,
                 out: Callable[[str], None] | None = None, backend: str | None = None,
                 timeout: float | None = None, workdir: str | Path | None = None,
                 before_mission: Callable[[Application, Any], None] | None = None) -> None:
        from repac_cell_mujoco.data import load_cell_data  # layout data only (no MuJoCo)

        if stage not in (2, 3):
            raise SortingError(f"order picking runs at stage 2 or 3, not {stage}")
        self.manager, self.files, self.stage, self.state, self.seed = manager, files, stage, state, seed
        self.out = out or (lambda text: print(text, flush=True))
        self.config, self.robot_config = read_config(files.config, stage, state)
        planner = dict(self.config.components.get("planner", {}))
        if planner and backend:
            planner["backend"] = backend
        if planner and timeout:
            planner["timeout"] = timeout
        if planner and workdir:
            planner["workdir"] = str(workdir)
        if planner:
            self.config.components["planner"] = planner
        self.cell_data = load_cell_data(layout=self.robot_config.get("layout"))
        self.orders = load_orders(order_file, self.cell_data)
        self.slots = order_slots(self.orders, self.cell_data)
        self.plan = plan_data(self.orders, self.slots, Path(order_file).stem)
        self.report: Any = None  # the mission report of a stage-3 run
        self.before_mission = before_mission  # (app, mission), after the survey (benchmarks, tests)
        check_skills(manager, self.config, files, self.plan)

    def run(self) -> SortingResult:
        """Build the world and fill the orders; raises :class:`SortingError` (nothing moved) when unsolvable."""
        remove_board(Path(self.state))  # what the robot knows is new with every scene (refused while in use)
        cell = make_cell(self.manager, self.robot_config, self.seed)
        app = Application(self.config, manager=self.manager, robot=cell)
        try:
            return self._run(app, cell)
        finally:
            app.close()

    def _run(self, app: Application, cell: Any) -> SortingResult:
        result = SortingResult(bricks=len(self.slots))
        board = app.services["blackboard"].board
        seed_board(board, self.cell_data, self.orders, self.slots)
        start = {n: cell.brick_pose(n) for n in cell.brick_names()}
        wall, sim = time.perf_counter(), cell.time
        seen = self.survey(app)
        result.detected = len(seen)
        if self.stage == 2:
            self._stage2(app)
        else:
            result.planning = self._stage3(app)
        cell.settle(SETTLE)
        result.wall, result.simulated = time.perf_counter() - wall, cell.time - sim
        result.judgement = judge(cell, self.slots, start)
        result.ok = result.judgement.ok
        return result

    def survey(self, app: Application) -> list[dict[str, Any]]:
        """Detect the bricks; check the orders against them, taking the detections back if they fall short."""
        board = app.services["blackboard"].board
        before = {o.id for o in board}
        task = app.run(app.load_plan(self.files.survey))
        if task.status is not TaskStatus.DONE:
            raise SortingError(f"the survey failed: {task.failure}")
        seen = task.results["detect"]["bricks"]
        self.out(f"  the camera sees {len(seen)} brick(s) on the table")
        try:
            check_supply(self.orders, seen)
        except RepacError as error:
            with board.transaction() as tx:  # the blackboard as before the survey
                for obj in board:
                    if obj.id not in before:
                        tx.remove(obj.id)
            raise Unsolvable(str(error)) from error
        return seen

    def _stage2(self, app: Application) -> None:
        plan = app.parse_plan(self.plan, f"<order plan {self.plan['name']}>")
        self.out(f"  order plan {plan.name}: {len(plan.steps)} steps "
                 f"({', '.join(sorted({s.skill for s in plan.steps}))})")
        task = app.run(plan)
        if task.status is not TaskStatus.DONE:
            self.out(f"  the order plan ended {task.status}: {task.failure}")

    def _stage3(self, app: Application) -> list[float]:
        mission = app.planner.load_mission(self.files.mission)
        self.out(f"  mission {self.files.mission.name}: {mission.description}")
        if self.before_mission is not None:
            self.before_mission(app, mission)
        report = self.report = app.run_mission(mission, on_event=lambda text: self.out(f"  -- {text}"))
        self.out("  " + report.summary().replace("\n", "\n  "))
        return [a.plan.seconds for a in report.attempts]


def run_sorting(manager: Any, files: Files, order_file: Path, stage: int, state: Path, seed: int = 0,
                backend: str | None = None, timeout: float | None = None,
                out: Callable[[str], None] | None = None) -> int:
    """One stage of order picking with its report; exit status 0 (PASS), 1 (FAIL) or 2 (bad input)."""
    out = out or (lambda text: print(text, flush=True))
    try:
        run = SortingRun(manager, files, order_file, stage, state, seed, out, backend, timeout)
        out(f"stage {stage}: order picking on the simulated cell (seed {seed}): {len(run.orders)} order(s), "
            f"{len(run.slots)} brick(s) from {order_file}")
        result = run.run()
    except Unsolvable as error:
        print(f"order picking, stage {stage}: {error}\n(nothing moved; the blackboard {state} holds what the "
              "robot knew before the survey)", file=sys.stderr)
        return 2
    except RepacError as error:
        print(f"order picking, stage {stage}: {error}\n(nothing moved; the blackboard {state} is unchanged)",
              file=sys.stderr)
        return 2
    assert result.judgement is not None
    out(format_judgement(result.judgement))
    per_brick = result.simulated / max(result.bricks, 1)
    out(f"stage {stage}: {result.bricks} brick(s), {result.detected} detected; {result.simulated:.2f} s simulated "
        f"({per_brick:.2f} s per brick), {result.wall:.2f} s wall; {'PASS' if result.ok else 'FAIL'}")
    return 0 if result.ok else 1

"""Stage 2 on the simulated cell: customised products from the buffer storage.

``python -m repac_app_lego.stage2 [--state PATH] [--product NAME]...`` (or
:func:`run_stage2` from a ``repac`` subcommand) builds the cell, an
:class:`~repac_core.app.Application` configured for expansion stage 2 with the
blackboard component (a write-through SQLite file, default
``repac-state.sqlite`` in the working directory) and the knowledge base over
``planning/`` (the symbol map the skills' preconditions and effects are read
through; no planner), and builds the products with
their object-centred action plans (``domains/lego/stage2/plans/``).

A new blackboard is seeded from the layout data (storage contents from
``stage2/storage.yaml``); an existing one is continued: the simulated cell
starts fresh every run, so the scene is first put in the state the blackboard
records (bricks where it says they are). Everything is checked before the robot
moves -- the products, the storage's supply, every plan tried out on a copy of
the blackboard -- and on any problem the run stops with a clear error and the
blackboard unchanged. Placement errors are measured in the simulation (the
cell's ground truth, outside the skills) against each assembly location.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from repac_core import RepacError
from repac_core.app import Application
from repac_core.blackboard_store import remove_board
from repac_core.config import AppConfig, load_config
from repac_core.plan import ActionPlan, load_plan
from repac_core.task import Progress, TaskStatus
from repac_skills_lego.geometry import centre_on
from repac_skills_lego.stock import WorldCopy, supply

from . import stage2_products as product_data
from .checks import check_plans
from .seeding import add_objects, missing_objects
from .stage2_products import GRIPPER, Stage2Data, load_data
from .state_files import start_state
from .viewing import add_watch_options, finish, watch

ROBOT_NAME = "mujoco_cell"
DEFAULT_STATE = "repac-state.sqlite"
POSITION_TOLERANCE = 1.5e-3  # m
ROTATION_TOLERANCE = 3.0  # deg
SETTLE = 0.2  # s of simulated time before measuring
DEFAULT_COUNT = 2  # products per run when none are named


class Stage2Error(RepacError):
    """The run cannot go ahead; raised before the robot moves, with the blackboard unchanged."""


@dataclass(frozen=True)
class Placement:
    """One brick of a product as measured in the simulation."""

    product: str
    step: int
    location: str  # assembly location
    brick: str | None  # None if the plan failed before placing it
    source: str  # storage slot it came from
    brick_type: str
    colour: str
    position_error: float  # m
    rotation_error: float  # deg

    @property
    def ok(self) -> bool:
        return (self.brick is not None and self.position_error <= POSITION_TOLERANCE
                and self.rotation_error <= ROTATION_TOLERANCE)


@dataclass(frozen=True)
class ProductRun:
    product: str
    status: str
    failure: str | None
    wall: float  # s
    simulated: float  # s
    placements: list[Placement]


class Stage2:
    """One stage-2 session: the application, the cell and the data, checked together."""

    def __init__(self, app: Application, cell: Any, data: Stage2Data,
                 out: Callable[[str], None] | None = None) -> None:
        self.app, self.cell, self.data = app, cell, data
        self.binding = app.services["blackboard"]
        self.board = self.binding.board
        self.knowledge = app.services["knowledge_base"]  # the symbol map the skills' predicates are read through
        self.out = out or (lambda text: print(text, flush=True))

    # -- what to build ------------------------------------------------------------------------------
    def _world(self, extra: Sequence[dict[str, Any]] = ()) -> WorldCopy:
        return WorldCopy(self.board, extra)

    def built(self, product: str, world: WorldCopy | None = None) -> list[str]:
        """The product's assembly locations that already hold a brick."""
        world = world or self._world(missing_objects(self.board, self.data))
        filled = {o.get("location") for o in world.of_type("brick")}
        return [s.location for s in product_data.assembly_steps(self.data, product) if s.location in filled]

    def default_products(self) -> list[str]:
        """The first :data:`DEFAULT_COUNT` products of the data not built yet."""
        world = self._world(missing_objects(self.board, self.data))
        return [p for p in self.data.product_names() if not self.built(p, world)][:DEFAULT_COUNT]

    def storage_left(self) -> dict[tuple[str, str], int]:
        return supply(self._world().objects.values())

    # -- checks before anything moves ---------------------------------------------------------------
    def load_plans(self, names: Sequence[str]) -> list[ActionPlan]:
        known = self.data.product_names()
        unknown = [n for n in names if n not in known]
        if unknown:
            raise Stage2Error(f"unknown product {', '.join(map(repr, unknown))} "
                              f"(stage2/products.yaml: {', '.join(known)})")
        plans = []
        for name in names:
            path = self.data.plan_path(name)
            if not path.is_file():
                raise Stage2Error(f"{path}: no plan file for product {name!r}; "
                                  "generate it with: python -m repac_app_lego.stage2_products")
            if path.read_text(encoding="utf-8") != product_data.plan_text(self.data, name):
                self.out(f"warning: {path} differs from what stage2/products.yaml gives now; "
                         "regenerate it with: python -m repac_app_lego.stage2_products")
            plans.append(load_plan(path, self.app.manager.describe))
        return plans

    def prepare(self, plans: Sequence[ActionPlan]) -> None:
        """Check everything, then seed what the blackboard lacks; raises before anything changes."""
        seeds = missing_objects(self.board, self.data)
        world = self._world(seeds)
        self._check_scene(world)
        names = [p.name for p in plans]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise Stage2Error(f"product {', '.join(duplicates)} named twice: each product has its own assembly "
                              "locations and is built once")
        for plan in plans:
            if plan.name in self.data.product_names():
                taken = self.built(plan.name, world)
                if taken:
                    raise Stage2Error(f"product {plan.name!r} is already built on the baseplate "
                                      f"({', '.join(taken)} hold bricks, says the blackboard)")
        self._check_supply([p.name for p in plans if p.name in self.data.product_names()], world)
        check_plans(plans, world.objects.values(), self.app.manager.skill_class, self.binding, self.knowledge)
        if seeds:
            add_objects(self.board, seeds)

    def _check_scene(self, world: WorldCopy) -> None:
        gripper = world.find(GRIPPER)
        if gripper is not None and gripper.get("holds") is not None:
            raise Stage2Error(f"the blackboard says the gripper holds {gripper['holds']} (a run ended "
                              "mid-pick?); the simulated cell starts with an empty gripper: start afresh "
                              "with --fresh")
        names = set(self.cell.brick_names())
        strangers = sorted(o["id"] for o in world.of_type("brick") if o["id"] not in names)
        if strangers:
            raise Stage2Error(f"the blackboard has bricks the cell does not: {', '.join(strangers)}")

    def _check_supply(self, names: Sequence[str], world: WorldCopy) -> None:
        needed: dict[tuple[str, str], int] = {}
        for name in names:
            for step in product_data.assembly_steps(self.data, name):
                needed[(step.brick_type, step.colour)] = needed.get((step.brick_type, step.colour), 0) + 1
        have = supply(world.objects.values())
        short = [f"{n - have.get(k, 0)} more {k[1]} {k[0]} (needs {n}, the storage holds {have.get(k, 0)})"
                 for k, n in sorted(needed.items()) if n > have.get(k, 0)]
        if short:
            left = ", ".join(f"{n} {c} {t}" for (t, c), n in sorted(have.items())) or "nothing"
            raise Stage2Error(f"the storage cannot supply {', '.join(names)}: it needs {'; '.join(short)}. "
                              f"The storage holds: {left}")

    # -- the scene ------------------------------------------------------------------------------------
    def restore_scene(self) -> int:
        """Put every brick the blackboard knows where it says (the cell starts fresh each run)."""
        bricks = self.board.query("brick")
        for brick in bricks:
            self.cell.set_brick_pose(brick.id, tuple(brick["pose"]))
        self.cell.settle(0.1)
        return len(bricks)

    def restored_errors(self) -> list[tuple[str, float, float]]:
        """Bricks already assembled, as the restored scene has them: (brick, position error m,
        rotation error deg) against their assembly locations -- how well the poses the skills
        wrote to the blackboard describe the world."""
        from repac_cell_mujoco.routines import placement_error  # measuring: ground truth, outside skills

        out = []
        for location in self.board.query("assembly_location"):
            brick = location.get("holds")
            if brick is not None:
                half = self.data.bricks["types"][location["brick_type"]]["half_size"]
                out.append((brick, *placement_error(self.cell, brick, centre_on(location["pose"], half))))
        return out

    # -- running ----------------------------------------------------------------------------------------
    def run_plan(self, plan: ActionPlan) -> Any:
        """Check ``plan`` on a copy of the blackboard, then run it (for plans other than products)."""
        check_plans([plan], self.board, self.app.manager.skill_class, self.binding, self.knowledge)
        return self.app.run(plan)

    def build(self, plan: ActionPlan, resume: Any = None) -> ProductRun:
        """Run a product's plan (checked by :meth:`prepare`) and measure its bricks; ``resume``
        (a :class:`~repac_core.resume.ResumePoint`): go on with a crashed task of it."""
        wall, sim = time.perf_counter(), self.cell.time
        self.app.tasks.on_progress = _Printer(plan, self.cell, self.out)
        try:
            if resume is None:
                task = self.app.run(plan)
            else:
                task = self.app.submit(plan, first_step=resume.first_step, results=resume.results,
                                       resumes=resume.task.id)
                task.wait()
        finally:
            self.app.tasks.on_progress = None
        wall, sim = time.perf_counter() - wall, self.cell.time - sim
        self.cell.settle(SETTLE)
        placements = [self._measure(plan.name, step, task.results)
                      for step in product_data.assembly_steps(self.data, plan.name)]
        failure = str(task.failure) if task.failure else None
        return ProductRun(plan.name, str(task.status), failure, wall, sim, placements)

    def _measure(self, product: str, step: product_data.AssemblyStep, results: dict[str, Any]) -> Placement:
        from repac_cell_mujoco.routines import placement_error  # measuring: ground truth, outside skills

        n = step.index + 1
        done = f"assemble_{n}" in results
        brick = self.board.get(step.location).get("holds") if done else None
        source = results.get(f"assign_{n}", {}).get("location", "-")
        error = angle = float("nan")
        if brick is not None:
            half = self.data.bricks["types"][step.brick_type]["half_size"]
            error, angle = placement_error(self.cell, brick, centre_on(step.support, half))
        return Placement(product, n, step.location, brick, source, step.brick_type, step.colour, error, angle)


class _Printer:
    """A progress line per brick while a product's plan runs."""

    def __init__(self, plan: ActionPlan, cell: Any, out: Callable[[str], None]) -> None:
        self.plan, self.cell, self.out, self.started = plan, cell, out, cell.time  # a resumed plan: now

    def __call__(self, progress: Progress) -> None:
        step = self.plan.steps[progress.index]
        if progress.status == "started" and step.skill == "assign_target":
            self.started = self.cell.time
        elif progress.status == "done" and step.skill == "assemble_brick":
            tag = step.description.split(":")[0]
            self.out(f"  {self.plan.name}: {tag} at {step.parameters['location']} "
                     f"({self.cell.time - self.started:.2f} s simulated)")
        elif progress.status in ("failed", "stopped"):
            self.out(f"  {self.plan.name}: step {step.id!r} ({step.skill}) {progress.status}")


def format_table(runs: Sequence[ProductRun]) -> str:
    lines = [f"{'product':<8} {'#':>2} {'brick':<8} {'type':<10} {'colour':<7} {'from':<12} {'to':<20} "
             f"{'position':>11} {'rotation':>10}  result", "-" * 104]
    rows = [p for run in runs for p in run.placements]
    for r in rows:
        error = f"{r.position_error * 1e3:8.3f} mm" if r.brick else "not placed"
        angle = f"{r.rotation_error:6.3f} deg" if r.brick else ""
        lines.append(f"{r.product:<8} {r.step:>2} {r.brick or '-':<8} {r.brick_type:<10} {r.colour:<7} "
                     f"{r.source:<12} {r.location:<20} {error:>11} {angle:>10}  {'PASS' if r.ok else 'FAIL'}")
    lines.append(f"{sum(r.ok for r in rows)}/{len(rows)} bricks within {POSITION_TOLERANCE * 1e3:g} mm and "
                 f"{ROTATION_TOLERANCE:g} deg")
    for run in runs:
        lines.append(f"{run.product}: {run.status}, {run.wall:.2f} s wall, {run.simulated:.2f} s simulated"
                     + (f" -- {run.failure}" if run.failure else ""))
    return "\n".join(lines)


def remove_state(path: Path) -> None:
    """Delete a blackboard's SQLite file with its journal files (a fresh start); refused while
    another run writes it (:class:`~repac_core.errors.BoardInUseError`)."""
    remove_board(path)


def make_application(manager: Any, state: str | Path, data: Stage2Data) -> tuple[Application, Any]:
    """The cell (through the robot registry) and a stage-2 application with the blackboard at ``state``."""
    cell = manager.make_robot(ROBOT_NAME, {"data_dir": str(data.folder)})
    config = stage2_config(data, state)
    return Application(config, manager=manager, robot=cell), cell


def stage2_config(data: Stage2Data, state: str | Path) -> AppConfig:
    """``stage2/repac.toml`` of the data (the blackboard, and the knowledge base over the
    stage-3 domain and symbol map: one meaning of each predicate), its blackboard at ``state``;
    the robot is built by the caller."""
    path = data.stage2 / "repac.toml"
    config = load_config(path)
    components = {**config.components, "blackboard": {**config.components["blackboard"], "path": str(state)}}
    return replace(config, robot=None, robot_config={}, components=components)


def run_stage2(manager: Any, args: argparse.Namespace) -> int:
    """Build customised products on the simulated cell; returns the exit status.

    ``args``: ``state`` (blackboard file, default ``repac-state.sqlite``),
    ``product`` (names, default the next two not built yet), ``fresh`` (start
    a new blackboard), ``data_dir`` (the cell's data folder); and, to watch it, ``view``,
    ``replay`` (an HTML file) and ``pace`` (:func:`repac_app_lego.viewing.watch`).
    """
    out = getattr(args, "out", None) or (lambda text: print(text, flush=True))
    state = Path(getattr(args, "state", None) or DEFAULT_STATE)
    try:
        data = load_data(getattr(args, "data_dir", None))
    except (RepacError, FileNotFoundError) as error:
        print(f"stage 2: {error}", file=sys.stderr)
        return 2
    resume = bool(getattr(args, "resume", False))
    known = data.product_names()
    unknown = [n for n in getattr(args, "product", None) or () if n not in known]
    if unknown:
        print(f"stage 2: unknown product {', '.join(map(repr, unknown))} (stage2/products.yaml: "
              f"{', '.join(known)}); nothing was changed", file=sys.stderr)
        return 2
    try:
        said = start_state(state, resume=resume, fresh=bool(getattr(args, "fresh", False)),
                           start_over=bool(getattr(args, "start_over", False)))
    except RepacError as error:
        print(f"stage 2: {error}", file=sys.stderr)
        return 2
    try:
        app, cell = make_application(manager, state, data)
    except RepacError as error:  # no cell plugin, an unusable blackboard file, ...
        print(f"stage 2: {error}", file=sys.stderr)
        return 2
    if getattr(args, "trace", False):
        app.context.observers.append(lambda e: out(f"    {e.skill}: {e.from_state.value} -> {e.to_state.value}"))
    try:
        stage = Stage2(app, cell, data, out)
        if resume:
            return _resumed(stage, state, list(getattr(args, "product", None) or ()))
        try:
            names = list(getattr(args, "product", None) or stage.default_products())
            if not names:
                raise Stage2Error(f"nothing left to build: every product of stage2/products.yaml is on the "
                                  f"baseplate, says {state}; start afresh with --fresh")
            plans = stage.load_plans(names)
            stage.prepare(plans)
        except RepacError as error:
            print(f"stage 2: {error}\n(nothing moved; the blackboard {state} is unchanged)", file=sys.stderr)
            return 1
        restored = stage.restore_scene()
        viewing = watch(cell, args, out)  # after the restore: the replay starts from the scene the run starts in
        left = sum(stage.storage_left().values())
        out(f"stage 2 on the simulated LEGO cell: {', '.join(names)}")
        out(f"blackboard {state}: {said}; "
            f"{restored} bricks put where it says, {left} in the storage")
        earlier = stage.restored_errors()
        if earlier:
            out(f"earlier products: {len(earlier)} bricks back on the baseplate from the blackboard's poses, "
                f"max {max(e[1] for e in earlier) * 1e3:.3f} mm / {max(e[2] for e in earlier):.3f} deg "
                "from their assembly locations")
        runs: list[ProductRun] = []
        try:
            _build_all(stage, plans, runs=runs)
        finally:
            finish(viewing, args, out, save=bool(runs))
        left = stage.storage_left()
    finally:
        app.close()
    return _report(out, runs, len(plans), left, state)


def _build_all(stage: Stage2, plans: Sequence[ActionPlan], resume: Any = None,
               runs: list[ProductRun] | None = None) -> list[ProductRun]:
    """Build the products in turn (the first going on from ``resume``), up to the first that fails;
    each run is appended to ``runs`` as it ends (so a caller's list holds them after an exception)."""
    runs = [] if runs is None else runs
    for plan in plans:
        runs.append(stage.build(plan, resume if not runs else None))
        if runs[-1].status != str(TaskStatus.DONE):
            break
    return runs


def _report(out: Callable[[str], None], runs: list[ProductRun], planned: int,
            left: dict[tuple[str, str], int], state: Path) -> int:
    out("")
    out(format_table(runs))
    what = ", ".join(f"{n} {c} {t}" for (t, c), n in sorted(left.items())) or "nothing"
    out(f"storage now holds {sum(left.values())} bricks ({what}); blackboard saved in {state}")
    ok = len(runs) == planned and all(r.status == str(TaskStatus.DONE) for r in runs) \
        and all(p.ok for r in runs for p in r.placements)
    return 0 if ok else 1


def _resumed(stage: Stage2, state: Path, names: list[str]) -> int:
    """``--resume``: the product whose task a crash left unfinished, then ``names`` not built yet."""
    from repac_core.resume import find_resume_point

    from .resuming import put_world_back, unfinished_task

    try:
        record = stage.app.record
        if record is None:
            raise Stage2Error(f"{state}: --resume needs the execution record, and it is switched off")
        plan_files = [stage.data.plan_path(n) for n in stage.data.product_names()]
        task = unfinished_task(record.path, plan_files)
        plan = load_plan(task.source, stage.app.manager.describe)
        point = find_resume_point(record.path, plan)
        others = stage.load_plans([n for n in names if n != plan.name])
        restored = put_world_back(stage.cell, stage.board, point, stage.restore_scene)
        if others:
            stage.prepare(others)
    except RepacError as error:
        print(f"stage 2: {error}\n(nothing moved; the blackboard {state} is unchanged)", file=sys.stderr)
        return 2
    stage.out(f"stage 2 on the simulated LEGO cell, resumed: {', '.join([plan.name] + [p.name for p in others])}")
    stage.out(point.note)
    stage.out(restored)
    runs = _build_all(stage, [plan, *others], point)
    return _report(stage.out, runs, 1 + len(others), stage.storage_left(), state)


def configure(parser: argparse.ArgumentParser) -> None:
    """The command-line options of the stage-2 run (for ``repac demo --stage 2`` too)."""
    parser.add_argument("--state", metavar="PATH", default=DEFAULT_STATE,
                        help=f"blackboard file (SQLite; default ./{DEFAULT_STATE}); an existing one is continued")
    parser.add_argument("--product", action="append", metavar="NAME",
                        help="build this customised product (repeatable; default: the next two not built yet)")
    parser.add_argument("--fresh", action="store_true", help="start a new blackboard (the storage full again)")
    add_watch_options(parser)
    parser.add_argument("--resume", action="store_true",
                        help="go on with the product a crash left unfinished (from the execution record in "
                             "--state), then the --product ones not built yet")
    parser.add_argument("--trace", action="store_true", help="print every skill state change as it happens")
    parser.add_argument("--data-dir", help="the cell's data folder (default: $REPAC_LEGO_DATA, else the copy of "
                                           "domains/lego this package carries)")


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from repac_core import SkillsManager

    parser = argparse.ArgumentParser(prog="python -m repac_app_lego.stage2",
                                     description="Stage 2: customised LEGO products from the buffer storage.")
    configure(parser)
    args = parser.parse_args(argv)
    manager = SkillsManager()
    manager.load()
    return run_stage2(manager, args)


if __name__ == "__main__":
    raise SystemExit(main())

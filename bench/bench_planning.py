"""Planning time of refill missions: repac end to end vs the same backend called directly.

A refill mission: N bricks on the table, N typed storage slots (four brick types,
the bricks a shuffled copy of the slots' types), goal "every storage slot is
filled" (``(forall (?s - storage_slot) (location-filled ?s))`` in the current
domain: the slot type and the predicate are read from ``domains/lego/planning``,
see ``_timing.LegoLayout``). Measured in one run, interleaved:

- **repac** end to end: mission in -> ``TaskPlanner.plan()`` -> action plan out (the
  mission parsed and checked against the domain, the KB state written as a PDDL
  problem, the backend run as a subprocess, its plan parsed and checked against
  the skills' descriptions). The KB and the planner are built as the application
  builds them (``make_knowledge_base``, ``make_task_planner``) on a skills manager
  holding ``pick_brick``/``place_brick`` with the installed repac-skills-lego
  skills' descriptions when ``check_domain`` finds them in agreement with the
  domain (else description-only skills made from the domain's actions; the run
  says which), and the installed repac-planners backends;
- **direct**: the same backend's command line on the same two files (the domain
  and the problem repac wrote): ``FastDownward().command(...)``, i.e.
  ``python fast-downward.py --alias lama-first domain problem``; for pyperplan
  ``Pyperplan().command(...)``, i.e. ``python -m pyperplan -s gbf -H hff domain problem``.

Encodings: the typed one in ``domains/lego/planning`` (Fast Downward for every N,
pyperplan up to N = 40 with a time cap), and a naive one written below with its
own symbol map (bricks may go back to the table and be taken out of slots again;
brick types are objects, a slot taking a brick whose type object is its own), at
N = 40 and 80.

Targets (issue 5): repac/direct <= 1.2x at N = 40; repac end to end under 1 s at
N = 80 and under 3 s at N = 160 (Fast Downward lama-first). Wall times include
Python start-up and Fast Downward's translator; "cpu" is the planner
subprocesses' user+sys time (less sensitive to a shared machine than wall time).

A domain-neutral series (issue 13) on the kitting cell of ``tests/data/kitting`` (parts
on a conveyor, kit-tray slots, a tool change, hyphenated actions bound to skills of
other names through the planner's action table), N = 10 to 240 parts: repac end to
end vs the same backend on the same files (target <= 1.1x at every N); the diagnosis
of its unsolvable twin (one more slot, of a kind no part has) at N = 240 (targets <=
0.5 s and <= 0.2x the planner's own time on the solvable twin); and a 0.5 s time
limit at N = 240 (plan() returns in about 0.5 s).

    python bench/bench_planning.py [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import os
import random
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _timing import LegoLayout, verdict  # noqa: E402

from repac_core import ObjectSpec, PrimitiveSkill, SkillDescription, SkillsManager, hookimpl  # noqa: E402
from repac_core.blackboard import Blackboard  # noqa: E402
from repac_core.kb import make_knowledge_base  # noqa: E402
from repac_core.pddl import Domain  # noqa: E402
from repac_core.planning import make_task_planner  # noqa: E402
from repac_core.symbols import SymbolMap  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PLANNING = ROOT / "domains" / "lego" / "planning"
SIZES = (2, 5, 10, 20, 40, 80, 160)
PYPERPLAN_SIZES = (2, 5, 10, 20, 40)
NAIVE_SIZES = (40, 80)
BRICK_TYPES = ("2x2", "2x4", "1x2", "1x4")
CAP = 60.0  # seconds: a pyperplan (or naive) run beyond this is stopped and larger N skipped
NAIVE_GOAL = "(forall (?s - slot) (slot-filled ?s))"


# -- the typed encoding's skills ---------------------------------------------------------------
def _skill(description: SkillDescription) -> type:
    """A skill class with ``description`` and no routines: planning only reads descriptions."""
    return type("".join(w.title() for w in description.name.split("_")), (PrimitiveSkill,),
                {"description": description})


def _from_action(domain, name: str, objects: tuple[tuple[str, str], ...] | None = None) -> SkillDescription:
    """A description whose preconditions and effects are those of the domain's action, and whose
    objects are ``objects`` ((name, blackboard type) pairs), by default the action's parameters."""
    action = domain.actions[name]
    return SkillDescription(name, f"description-only skill for the action {name}",
                            objects=tuple(ObjectSpec(v, t) for v, t in objects or action.parameters),
                            preconditions=tuple(map(str, action.preconditions)),
                            effects=tuple(map(str, action.effects)))


def typed_skills(domain) -> tuple[list[type], str]:
    """pick_brick, place_brick and assemble_brick: the installed lego skills' descriptions when they agree with
    the domain (``repac domain check``), otherwise description-only skills made from its actions."""
    from repac_core.domain_tools import check_domain

    names = ("pick_brick", "place_brick", "assemble_brick")  # every action of the domain needs its skill
    try:
        from repac_skills_lego import skills as lego

        descriptions = [lego.PickBrick.description, lego.PlaceBrick.description, lego.AssembleBrick.description]
        problems = [p for p in check_domain(domain, descriptions) if p.split(":")[0].split()[-1] in names]
        if not problems:
            return [_skill(d) for d in descriptions], "the installed repac-skills-lego skills' descriptions"
        why = problems[0]
    except ImportError as error:
        why = str(error)
    return ([_skill(_from_action(domain, n)) for n in names],
            f"description-only skills from the domain's actions (lego skills not used: {why})")


# -- the naive encoding ---------------------------------------------------------------------------
NAIVE_DOMAIN = """\
; A naive refill encoding: bricks may go back to the table and be taken out of
; slots again, and brick types are objects (a slot takes a brick when both name
; the same type object) rather than a fits relation fixed per brick and slot.
(define (domain lego-naive)
  (:requirements :strips :typing)
  (:types
    brick gripper location btype - object
    slot area - location)
  (:predicates
    (brick-at ?brick - brick ?location - location)
    (brick-in-gripper ?brick - brick ?gripper - gripper)
    (gripper-free ?gripper - gripper)
    (slot-free ?slot - slot)
    (slot-filled ?slot - slot)
    (brick-type ?brick - brick ?type - btype)
    (slot-type ?slot - slot ?type - btype))

  (:action pick_brick
    :parameters (?brick - brick ?location - area ?gripper - gripper)
    :precondition (and (brick-at ?brick ?location) (gripper-free ?gripper))
    :effect (and (brick-in-gripper ?brick ?gripper) (not (brick-at ?brick ?location))
                 (not (gripper-free ?gripper))))

  (:action take_brick
    :parameters (?brick - brick ?location - slot ?gripper - gripper)
    :precondition (and (brick-at ?brick ?location) (gripper-free ?gripper))
    :effect (and (brick-in-gripper ?brick ?gripper) (not (brick-at ?brick ?location))
                 (not (gripper-free ?gripper)) (slot-free ?location) (not (slot-filled ?location))))

  (:action put_brick
    :parameters (?brick - brick ?location - area ?gripper - gripper)
    :precondition (and (brick-in-gripper ?brick ?gripper))
    :effect (and (brick-at ?brick ?location) (gripper-free ?gripper)
                 (not (brick-in-gripper ?brick ?gripper))))

  (:action place_brick
    :parameters (?brick - brick ?location - slot ?type - btype ?gripper - gripper)
    :precondition (and (brick-in-gripper ?brick ?gripper) (slot-free ?location)
                       (brick-type ?brick ?type) (slot-type ?location ?type))
    :effect (and (brick-at ?brick ?location) (gripper-free ?gripper) (slot-filled ?location)
                 (not (brick-in-gripper ?brick ?gripper)) (not (slot-free ?location)))))
"""

NAIVE_SYMBOLS = """\
objects:
  brick: brick
  gripper: gripper
  brick_type: btype
  location:
    by: kind
    types: {storage: slot, table: area}
predicates:
  brick-at: {link: location}
  brick-in-gripper: {link: held_by}
  gripper-free: {unlinked: held_by}
  slot-free: {unlinked: location}
  slot-filled: {linked: location}
  brick-type: {link: brick_type}      # (brick-type ?b ?t) iff b.brick_type == t (a brick_type object)
  slot-type: {link: brick_type}
"""


#: the naive skills' objects: the blackboard's types, which the naive actions' parameters are not
NAIVE_OBJECTS = {
    "pick_brick": (("brick", "brick"), ("location", "location"), ("gripper", "gripper")),
    "take_brick": (("brick", "brick"), ("location", "location"), ("gripper", "gripper")),
    "put_brick": (("brick", "brick"), ("location", "location"), ("gripper", "gripper")),
    "place_brick": (("brick", "brick"), ("location", "location"), ("type", "brick_type"), ("gripper", "gripper")),
}


# -- building what the application builds -------------------------------------------------
def _manager(*skill_classes: type) -> SkillsManager:
    """A skills manager with ``skill_classes`` and the installed repac-planners backends."""
    from repac_planners.plugin import repac_register_planners as planners_hook

    module = types.ModuleType("bench_planning_skills")

    @hookimpl
    def repac_register_skills(register):
        for cls in skill_classes:
            register(cls)

    @hookimpl
    def repac_register_planners(register):
        planners_hook(register)

    module.repac_register_skills = repac_register_skills
    module.repac_register_planners = repac_register_planners
    manager = SkillsManager([module], installed=False)
    report = manager.load()
    if not report.ok:
        raise SystemExit(report.format())
    return manager


def _types(n: int) -> tuple[list[str], list[str]]:
    """Slot types (cycling over the brick types) and the bricks' types (a seeded shuffle of them)."""
    kinds = BRICK_TYPES[:max(2, min(len(BRICK_TYPES), n))]
    slots = [kinds[i % len(kinds)] for i in range(n)]
    bricks = list(slots)
    random.Random(n).shuffle(bricks)
    return slots, bricks


def _typed_world(n: int, layout: LegoLayout) -> Blackboard:
    board = Blackboard()
    slots, bricks = _types(n)
    with board.transaction() as tx:
        layout.add(tx, "gripper", "gripper")
        layout.add(tx, "table", "area")
        for i, brick_type in enumerate(slots):
            layout.add(tx, f"slot_{i}", "slot", **{layout.same: brick_type})
        for i, brick_type in enumerate(bricks):
            layout.add(tx, f"brick_{i}", "brick", **{layout.same: brick_type, layout.link: "table"})
    return board


def _naive_world(n: int) -> Blackboard:
    board = Blackboard()
    slots, bricks = _types(n)
    with board.transaction() as tx:  # types are objects: ids must be PDDL names, so "t2x2"
        tx.add("gripper", "gripper")
        tx.add("table", "location", kind="table")
        for brick_type in sorted(set(slots)):
            tx.add(f"t{brick_type}", "brick_type")
        for i, brick_type in enumerate(slots):
            tx.add(f"slot_{i}", "location", kind="storage", brick_type=f"t{brick_type}")
        for i, brick_type in enumerate(bricks):
            tx.add(f"brick_{i}", "brick", brick_type=f"t{brick_type}", location="table")
    return board


class Setup:
    """One encoding at one N: a board, its KB and a task planner, as the application builds them."""

    def __init__(self, name: str, board: Blackboard, domain: Path, symbols: Path, manager: SkillsManager,
                 goal: str, backend: str, work: Path, actions: dict | None = None, timeout: float = CAP) -> None:
        self.name, self.board, self.goal, self.backend_name = name, board, goal, backend
        self.kb = make_knowledge_base({"domain": str(domain), "symbols": str(symbols)}, board)
        config = {"backend": backend, "timeout": timeout, "workdir": str(work), **({"actions": actions} if actions else {})}
        self.planner = make_task_planner(config, self.kb, manager)
        self.last = None

    def repac(self) -> tuple[float, float]:
        """Mission in, action plan out; wall seconds and the planner subprocesses' CPU seconds."""
        cpu = _children_cpu()
        start = time.perf_counter()
        mission = self.planner.parse_mission({"name": "refill", "goal": self.goal})
        self.last = self.planner.plan(mission)
        wall = time.perf_counter() - start
        return wall, _children_cpu() - cpu

    def direct(self) -> tuple[float, float, str]:
        """The backend's own command line on the files repac wrote (``repac()`` must have run once)."""
        domain_file = (self.planner.workdir / "domain.pddl").resolve()
        problem_file = self.last.problem_file.resolve()
        with tempfile.TemporaryDirectory(prefix="bench-direct-") as work:
            if self.backend_name == "fast_downward":
                command = self.planner.backend().command(domain_file, problem_file, Path(work) / "plan")
            else:  # pyperplan writes PROBLEM.soln beside the problem: use a copy, as the backend does
                copy = Path(work) / problem_file.name
                copy.write_text(problem_file.read_text())
                command = self.planner.backend().command(domain_file, copy)
            cpu = _children_cpu()
            start = time.perf_counter()
            result = subprocess.run(command, cwd=work, capture_output=True, text=True, timeout=CAP)
            wall = time.perf_counter() - start
            cpu = _children_cpu() - cpu
            plans = sorted(Path(work).glob("plan*")) + sorted(Path(work).glob("*.soln"))
            steps = sum(1 for line in plans[-1].read_text().splitlines() if line.startswith("(")) if plans else -1
        if result.returncode != 0 or steps != len(self.last.actions):
            raise SystemExit(f"direct {self.backend_name} run differs from repac's: exit {result.returncode}, "
                             f"{steps} vs {len(self.last.actions)} actions\n{result.stdout[-2000:]}")
        return wall, cpu, result.stdout

    def close(self) -> None:
        self.kb.close()


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _fd_stats(stdout: str) -> dict[str, float]:
    """Operators, facts, translator wall time and search time from Fast Downward's output."""
    stats = {}
    for key, pattern in (("operators", r"Translator operators: (\d+)"), ("facts", r"Translator facts: (\d+)"),
                         ("translate", r"Done! \[[\d.]+s CPU, ([\d.]+)s wall-clock\]"),
                         ("search", r"Search time: ([\d.]+)s"), ("expanded", r"Expanded (\d+) state")):
        match = re.search(pattern, stdout)
        stats[key] = float(match.group(1)) if match else float("nan")
    return stats


def measure(setup: Setup, repeat: int) -> dict[str, object]:
    """``repeat`` interleaved pairs of runs (alternating which goes first); medians."""
    repac, direct, repac_cpu, direct_cpu, inside = [], [], [], [], []
    stdout = ""
    setup.repac()  # warm: the files exist and imports are done before anything is timed
    for index in range(repeat):
        order = ("repac", "direct") if index % 2 == 0 else ("direct", "repac")
        for which in order:
            if which == "repac":
                wall, cpu = setup.repac()
                repac.append(wall)
                repac_cpu.append(cpu)
                inside.append(wall - setup.last.timings["backend"])
            else:
                wall, cpu, stdout = setup.direct()
                direct.append(wall)
                direct_cpu.append(cpu)
        if max(repac[-1], direct[-1]) > CAP / 2:  # a long run: one pair is enough
            break
    med = statistics.median
    # the ratio of each pair (two runs next to each other in time see the same machine load), median
    return {"repac": med(repac), "direct": med(direct), "ratio": med([a / b for a, b in zip(repac, direct)]),
            "best": min(repac) / min(direct),
            "repac_cpu": med(repac_cpu), "direct_cpu": med(direct_cpu), "inside": med(inside),
            "steps": len(setup.last.actions), "runs": len(repac), "stats": _fd_stats(stdout),
            "atoms": len(setup.kb.atoms)}


def _row(n: int, r: dict[str, object], fd: bool = True) -> str:
    s = r["stats"]
    line = (f"  {n:>4} {r['repac']:9.3f} {r['direct']:9.3f} {r['ratio']:6.2f}x {r['best']:5.2f}x"
            f" {r['inside'] * 1e3:9.1f}"
            f" {r['repac_cpu']:8.2f} {r['direct_cpu']:8.2f} {r['steps']:6d} {r['atoms']:7d} {r['runs']:4d}")
    if fd:
        line += f" {int(s['operators']):8d} {s['translate']:7.2f} {s['search']:7.2f}"
    return line


HEADER = "     N   repac s  direct s  ratio   best  inside ms  cpu rep  cpu dir  steps   atoms runs"
FD_HEADER = "      ops  trans s search s"


def _git_state(path: Path) -> str:
    """Whether the files under ``path`` are as committed (the domain is shared work in progress)."""
    try:
        result = subprocess.run(["git", "status", "--porcelain", "--", str(path)], cwd=ROOT, capture_output=True,
                                text=True, timeout=10)
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              timeout=10).stdout.strip()
    except OSError:
        return "git unavailable"
    return f"modified since {head}" if result.stdout.strip() else f"as committed in {head}"


def main() -> None:
    # pyperplan is Python: each process's hash seed orders its sets differently, and so its search
    # (the same files took 0.27-0.33 s from run to run). One seed for every planner process here
    # makes both sides of a pair search alike, so the ratio measures repac, not the seed.
    os.environ.setdefault("PYTHONHASHSEED", "0")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="interleaved repac/direct pairs per point (median)")
    parser.add_argument("--quick", action="store_true", help="N up to 40 only, naive at 40, no pyperplan")
    parser.add_argument("--only-kitting", action="store_true", help="the domain-neutral (kitting) series only")
    args = parser.parse_args()
    sizes = [n for n in SIZES if not args.quick or n <= 40]
    tmp = Path(tempfile.mkdtemp(prefix="repac-bench-planning-"))
    # a snapshot of the domain and its symbol map, so that the whole run plans with one version
    domain_file, symbols_file = tmp / "domain.pddl", tmp / "symbols.yaml"
    domain_file.write_text((PLANNING / "domain.pddl").read_text())
    symbols_file.write_text((PLANNING / "symbols.yaml").read_text())
    domain = Domain.read(domain_file)
    layout = LegoLayout(domain, SymbolMap.read(symbols_file, domain))
    skills, skills_source = typed_skills(domain)
    typed_manager = _manager(*skills)
    (tmp / "naive.pddl").write_text(NAIVE_DOMAIN)
    (tmp / "naive.yaml").write_text(NAIVE_SYMBOLS)
    naive_domain = Domain.read(tmp / "naive.pddl")
    naive_manager = _manager(*(_skill(_from_action(naive_domain, name, objects))
                               for name, objects in NAIVE_OBJECTS.items()))
    print(f"bench_planning: refill missions, {len(BRICK_TYPES)} brick types, median of {args.repeat} interleaved "
          f"pairs; {os.cpu_count()} CPUs, load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"  domain {PLANNING.relative_to(ROOT)}/domain.pddl ({_git_state(PLANNING)}), goal {layout.goal}")
    print(f"  skills: {skills_source}")
    print("  ratio = median of the pairs' repac/direct; best = fastest repac / fastest direct; inside = repac's own\n"
          "  time (mission check, KB -> problem, files, plan parse and check); cpu = planner subprocesses'\n"
          "  user+sys s; atoms = KB atoms in the problem; ops, trans s, search s from Fast Downward's output")
    results: dict[tuple[str, str, int], dict[str, object]] = {}
    started = time.perf_counter()
    if args.only_kitting:
        kitting_verdicts(kitting_series(args, tmp))
        return

    print("\n typed encoding (domains/lego/planning), Fast Downward lama-first")
    print(HEADER + FD_HEADER)
    for n in sizes:
        setup = Setup("typed", _typed_world(n, layout), domain_file, symbols_file, typed_manager, layout.goal,
                      "fast_downward", tmp / f"typed-fd-{n}")
        results["typed", "fd", n] = r = measure(setup, args.repeat + (6 if n == 40 else 0))  # the ratio target
        print(_row(n, r), flush=True)
        setup.close()

    if not args.quick:
        print(f"\n typed encoding, pyperplan (gbf, hff), cap {CAP:g} s per run")
        print(HEADER)
        for n in PYPERPLAN_SIZES:
            setup = Setup("typed", _typed_world(n, layout), domain_file, symbols_file, typed_manager, layout.goal,
                          "pyperplan", tmp / f"typed-pp-{n}")
            try:
                results["typed", "pyperplan", n] = r = measure(setup, args.repeat)
            except Exception as error:  # noqa: BLE001 - the cap: PlannerTimeout or TimeoutExpired
                print(f"  {n:>4}  skipped: {type(error).__name__}: {str(error).splitlines()[0]}; larger N skipped")
                break
            finally:
                setup.close()
            print(_row(n, r, fd=False), flush=True)

    print("\n naive encoding (written in this script), Fast Downward lama-first")
    print(HEADER + FD_HEADER)
    for n in NAIVE_SIZES if not args.quick else (40,):
        setup = Setup("naive", _naive_world(n), tmp / "naive.pddl", tmp / "naive.yaml", naive_manager,
                      NAIVE_GOAL, "fast_downward", tmp / f"naive-fd-{n}")
        try:
            results["naive", "fd", n] = r = measure(setup, args.repeat)
        except Exception as error:  # noqa: BLE001
            print(f"  {n:>4}  skipped: {type(error).__name__}: {str(error).splitlines()[0]}")
            break
        finally:
            setup.close()
        print(_row(n, r), flush=True)

    print("\n domain modelling (repac end to end, Fast Downward lama-first)")
    for n in NAIVE_SIZES:
        typed, naive = results.get(("typed", "fd", n)), results.get(("naive", "fd", n))
        if typed and naive:
            print(f"  N = {n:>3}: typed {typed['repac']:6.2f} s ({int(typed['stats']['operators'])} operators), "
                  f"naive {naive['repac']:6.2f} s ({int(naive['stats']['operators'])} operators): "
                  f"{naive['repac'] / typed['repac']:.1f}x")

    kitting = kitting_series(args, tmp)

    print(f"\n  whole run {time.perf_counter() - started:.0f} s; load average now "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    kitting_verdicts(kitting)
    at40 = results["typed", "fd", 40]
    print(verdict(at40["ratio"] <= 1.2, f"repac/direct at N = 40: {at40['ratio']:.2f}x wall, "
                                        f"{_cpu_ratio(at40):.2f}x cpu (target <= 1.2x)"))
    if ("typed", "fd", 80) in results:
        for n, limit in ((80, 1.0), (160, 3.0)):
            r = results["typed", "fd", n]
            print(verdict(r["repac"] < limit, f"repac end to end at N = {n}: {r['repac']:.2f} s (target < {limit:g} s; "
                                              f"direct {r['direct']:.2f} s, planner cpu {r['repac_cpu']:.2f} s)"))


# -- the domain-neutral series: the kitting cell (tests/data/kitting), not LEGO ------------------------
KITTING_SIZES = (10, 20, 40, 80, 160, 240)
KITTING_PYPERPLAN = (10, 20, 40)


def _kitting():
    sys.path.insert(0, str(ROOT / "tests" / "data" / "kitting"))
    import kitting_cell

    return kitting_cell


def kitting_series(args: argparse.Namespace, tmp: Path) -> dict[str, object]:
    """repac vs the backend on the kitting cell's files; the diagnosis of its unsolvable twin at the
    largest size vs the planner's own time on the solvable one; a 0.5 s time limit kept."""
    cell = _kitting()
    manager = cell.manager()
    sizes = [n for n in KITTING_SIZES if not args.quick or n <= 40]
    out: dict[str, object] = {"fd": {}, "pyperplan": {}}
    print(f"\n kitting cell (tests/data/kitting: {len(cell.KINDS)} part kinds, two tools, hyphenated actions bound "
          "to skills), goal every kit slot filled\n N = parts (= kit slots); objects = the problem's objects")
    for backend, series in (("fast_downward", KITTING_SIZES), ("pyperplan", KITTING_PYPERPLAN)):
        if backend == "pyperplan" and args.quick:
            continue
        print(f"\n  {backend}" + (" lama-first" if backend == "fast_downward" else " (gbf, hff)"))
        print(HEADER.replace("   atoms", " objects") if backend != "fast_downward" else
              HEADER.replace("   atoms", " objects") + FD_HEADER)
        for n in [m for m in sizes if m in series]:
            board = Blackboard()
            cell.seed(board, n)
            setup = Setup("kitting", board, cell.DOMAIN, cell.SYMBOLS, manager, cell.GOAL, backend,
                          tmp / f"kitting-{backend}-{n}", cell.ACTIONS)
            try:
                r = measure(setup, args.repeat)
            except Exception as error:  # noqa: BLE001 - the cap
                print(f"  {n:>4}  skipped: {type(error).__name__}: {str(error).splitlines()[0]}; larger N skipped")
                setup.close()
                break
            r["atoms"] = len(setup.kb.objects)
            out["fd" if backend == "fast_downward" else "pyperplan"][n] = r
            print(_row(n, r, fd=backend == "fast_downward"), flush=True)
            setup.close()
    largest = max(out["fd"]) if out["fd"] else None
    if largest is None:
        return out
    board = Blackboard()
    cell.seed(board, largest, slot_kinds=None)
    with board.transaction() as tx:  # the unsolvable twin: one more slot, of a kind no part has
        tx.add("slot_gear", "location", kind="kit", part_kind="gear", tray="tray_0")
    setup = Setup("kitting-unsolvable", board, cell.DOMAIN, cell.SYMBOLS, manager, cell.GOAL, "fast_downward",
                  tmp / "kitting-unsolvable", cell.ACTIONS)
    mission = setup.planner.parse_mission({"name": "kit", "goal": cell.GOAL})
    samples, cpu = [], []
    for _ in range(5):
        start, start_cpu = time.perf_counter(), time.process_time()
        found = setup.planner.diagnose(mission)
        samples.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    start = time.perf_counter()
    try:
        setup.planner.plan(mission)
        message = "planned?!"
    except Exception as error:  # noqa: BLE001 - NoPlanError expected
        message = str(error)
    whole = time.perf_counter() - start
    out["diagnosis"] = {"n": largest, "seconds": statistics.median(samples), "found": [str(f) for f in found],
                        "planner": out["fd"][largest]["direct"], "whole": whole, "message": message,
                        "cpu": statistics.median(cpu)}
    print(f"\n  unsolvable twin at N = {largest} (+ a slot of a kind no part has): diagnosis "
          f"{statistics.median(samples):.3f} s wall, {statistics.median(cpu):.3f} s cpu (medians of 5), found "
          f"{', '.join(map(str, found))}; repac plan() end to end {whole:.2f} s:\n    {message}")
    setup.close()
    board = Blackboard()
    cell.seed(board, largest)
    setup = Setup("kitting-timeout", board, cell.DOMAIN, cell.SYMBOLS, manager, cell.GOAL, "fast_downward",
                  tmp / "kitting-timeout", cell.ACTIONS, timeout=0.5)
    start = time.perf_counter()
    try:
        setup.planner.plan(setup.planner.parse_mission({"name": "kit", "goal": cell.GOAL}))
        outcome = "planned"
    except Exception as error:  # noqa: BLE001 - PlannerTimeout expected
        outcome = type(error).__name__
    out["timeout"] = time.perf_counter() - start
    print(f"  a 0.5 s time limit at N = {largest}: plan() returned ({outcome}) after {out['timeout']:.2f} s")
    setup.close()
    return out


def _cpu_ratio(r: dict[str, object]) -> float:
    """repac's cost in cpu (the planner subprocesses', plus its own in-process time) over the direct
    run's: what the wall ratio measures, without the noise of a shared machine."""
    return (r["repac_cpu"] + r["inside"]) / r["direct_cpu"]


def kitting_verdicts(out: dict[str, object]) -> None:
    for backend, key in (("fast_downward", "fd"), ("pyperplan", "pyperplan")):
        for n, r in sorted(out[key].items()):
            print(verdict(r["ratio"] <= 1.1, f"kitting N = {n}: repac/direct ({backend}) {r['ratio']:.2f}x wall, "
                                             f"{_cpu_ratio(r):.2f}x cpu (target <= 1.1x)"))
    d = out.get("diagnosis")
    if d:
        ratio = d["seconds"] / d["planner"]
        print(verdict(d["seconds"] <= 0.5, f"kitting unsolvable diagnosis at N = {d['n']}: {d['seconds']:.3f} s "
                                           f"(cpu {d['cpu']:.3f} s; target <= 0.5 s)"))
        print(verdict(ratio <= 0.2, f"kitting diagnosis / planner's own time on the solvable twin: {ratio:.3f}x "
                                    f"({d['planner']:.2f} s; target <= 0.2x)"))
    if "timeout" in out:
        print(verdict(out["timeout"] <= 0.5 + 0.3, f"a 0.5 s time limit ends plan() after {out['timeout']:.2f} s "
                                                   "(target about 0.5 s, margin 0.3 s)"))


if __name__ == "__main__":
    main()

"""Knowledge-base synchronisation with a blackboard of 10,000 objects (domains/lego/planning).

The world: 5,000 bricks of 16 types, 4,996 typed storage slots, 3 areas and a
gripper; 4,000 bricks sit in slots of their type, 1,000 in the areas. Measured in
one run, each change one blackboard transaction (as a skill's write is):

- (a) brick moves: a brick's location (and pose) changes to an area or a slot;
- (b) adds/removes: a brick (or a storage slot) is removed and added back;
- (c) brick-type changes: a brick's type changes, which moves its ``fits`` pairs
  (about 312 slots per type) from one type to another;

each on a blackboard with the knowledge base subscribed, against the same
operations on an identical blackboard with nothing subscribed (the baseline: the
blackboard's own cost of a transaction). Also the initial full sync (building the
KB on the 10,000 objects), and at the end a check that the incrementally kept KB
equals one derived afresh from the blackboard (atoms and objects), so that the
throughput is that of a correct KB. No targets are set in issue 5: figures only.

    python bench/bench_kb_sync.py
"""

from __future__ import annotations

import gc
import os
import random
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _timing import LegoLayout, per_unit, verdict  # noqa: E402

from repac_core.blackboard import Blackboard  # noqa: E402
from repac_core.kb import KnowledgeBase  # noqa: E402
from repac_core.pddl import Domain  # noqa: E402
from repac_core.symbols import SymbolMap  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PLANNING = ROOT / "domains" / "lego" / "planning"
BRICKS, SLOTS, IN_SLOTS = 5_000, 4_996, 4_000
AREAS = ("table", "tray", "bin")
BRICK_TYPES = ("1x1", "1x2", "1x3", "1x4", "1x6", "1x8", "2x2", "2x3", "2x4", "2x6", "2x8", "2x10",
               "p1x2", "p1x4", "p2x2", "p2x4")
REPEAT = 5

Op = tuple  # (kind, object id, parameters)


def _pose(rng: random.Random) -> list[float]:
    return [round(rng.uniform(-0.3, 0.3), 4), round(rng.uniform(-0.3, 0.3), 4), 0.0, 1.0, 0.0, 0.0, 0.0]


class World:
    """The 10,000 objects, and a model of their current state to generate real changes from."""

    def __init__(self, layout: LegoLayout) -> None:
        self.layout = layout
        rng = random.Random(5)
        self.slots = {f"slot_{i}": BRICK_TYPES[i % len(BRICK_TYPES)] for i in range(SLOTS)}
        self.bricks: dict[str, dict] = {}
        for i in range(BRICKS):
            brick_type = BRICK_TYPES[i % len(BRICK_TYPES)]
            location = f"slot_{i}" if i < IN_SLOTS else AREAS[i % len(AREAS)]
            self.bricks[f"brick_{i}"] = {layout.same: brick_type, layout.link: location, "colour": "red",
                                         "pose": _pose(rng)}

    def fill(self, board: Blackboard) -> None:
        layout = self.layout
        with board.transaction() as tx:
            layout.add(tx, "gripper", "gripper")
            for area in AREAS:
                layout.add(tx, area, "area")
            for slot, brick_type in self.slots.items():
                layout.add(tx, slot, "slot", **{layout.same: brick_type})
            for brick, parameters in self.bricks.items():
                layout.add(tx, brick, "brick", **parameters)

    # -- operation streams (each a real change of the state at that point) ----------------
    def moves(self, rng: random.Random) -> Iterator[Op]:
        ids, slots = list(self.bricks), list(self.slots)
        while True:
            brick = rng.choice(ids)
            target = rng.choice(AREAS) if rng.random() < 0.5 else rng.choice(slots)
            if target == self.bricks[brick][self.layout.link]:
                continue
            self.bricks[brick][self.layout.link] = target
            yield "update", brick, {self.layout.link: target, "pose": _pose(rng)}

    def type_changes(self, rng: random.Random) -> Iterator[Op]:
        ids = list(self.bricks)
        while True:
            brick = rng.choice(ids)
            new = rng.choice([t for t in BRICK_TYPES if t != self.bricks[brick][self.layout.same]])
            self.bricks[brick][self.layout.same] = new
            yield "update", brick, {self.layout.same: new}

    def brick_adds_removes(self, rng: random.Random) -> Iterator[Op]:
        ids = list(self.bricks)
        while True:  # a removal, then the same brick added back (lying in an area now)
            brick = rng.choice(ids)
            yield "remove", brick, {}
            self.bricks[brick][self.layout.link] = rng.choice(AREAS)
            yield "add", brick, ("brick", dict(self.bricks[brick]))

    def slot_adds_removes(self, rng: random.Random) -> Iterator[Op]:
        ids = list(self.slots)
        while True:
            slot = rng.choice(ids)
            yield "remove", slot, {}
            yield "add", slot, ("slot", {self.layout.same: self.slots[slot]})


def apply(board: Blackboard, layout: LegoLayout, ops: list[Op]) -> None:
    for kind, object_id, parameters in ops:
        if kind == "update":
            board.update(object_id, **parameters)
        elif kind == "remove":
            board.remove(object_id)
        else:
            role, values = parameters
            with board.transaction() as tx:
                layout.add(tx, object_id, role, **values)


def throughput(label: str, stream: Callable[[random.Random], Iterator[Op]], units: int, synced: Blackboard,
               plain: Blackboard, layout: LegoLayout, seed: int) -> tuple[float, float]:
    """Changes per second on both boards: the same fresh ``units`` operations per timed run."""
    rng = random.Random(seed)
    source = stream(rng)
    batches = [[next(source) for _ in range(units)] for _ in range(REPEAT)]  # generated outside the timing
    turn = {"synced": iter(batches), "plain": iter(batches)}

    def run(board: Blackboard, name: str) -> Callable[[int], None]:
        return lambda _n: apply(board, layout, next(turn[name]))

    with_kb = per_unit(run(synced, "synced"), units, repeat=REPEAT)
    without = per_unit(run(plain, "plain"), units, repeat=REPEAT)
    print(f"  {label:<36} {1 / with_kb:>10,.0f} /s  {with_kb * 1e6:9.1f} us  | baseline {1 / without:>10,.0f} /s "
          f"{without * 1e6:7.1f} us | {with_kb / without:6.1f}x")
    return 1 / with_kb, 1 / without


def main() -> None:
    tmp = Path(tempfile.mkdtemp(prefix="repac-bench-kb-"))
    for name in ("domain.pddl", "symbols.yaml"):  # one version of the (shared, changing) domain for the run
        (tmp / name).write_text((PLANNING / name).read_text())
    domain = Domain.read(tmp / "domain.pddl")
    symbols = SymbolMap.read(tmp / "symbols.yaml", domain)
    layout = LegoLayout(domain, symbols)
    world = World(layout)

    started = time.perf_counter()
    synced, plain = Blackboard(), Blackboard()
    world.fill(synced)
    filled = time.perf_counter() - started
    world.fill(plain)
    print(f"bench_kb_sync: {len(synced):,} objects ({BRICKS:,} bricks of {len(BRICK_TYPES)} types, {SLOTS:,} "
          f"storage slots, {len(AREAS)} areas, 1 gripper); {os.cpu_count()} CPUs, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"  domain {PLANNING.relative_to(ROOT)}: slots are {layout.types['slot']!r}, a brick's place is "
          f"{layout.link!r}, fits follows {layout.same!r}")

    samples = []
    for _ in range(3):
        gc.collect()
        start = time.perf_counter()
        kb = KnowledgeBase(domain, symbols, synced)  # GC on, as in an application
        samples.append(time.perf_counter() - start)
        atoms = kb.atoms
        kb.close()
        del kb
    fits = next(r.predicate for r in symbols.rules.values() if r.kind == "same")
    pairs = sum(1 for atom in atoms if atom[0] == fits)
    print(f"\n  initial full sync of {len(synced):,} objects: {statistics.median(samples):.2f} s "
          f"(median of 3: {', '.join(f'{s:.2f}' for s in samples)}); {len(atoms):,} atoms, {pairs:,} of them "
          f"{fits} pairs (filling the blackboard itself: {filled:.2f} s)")
    del atoms

    kb = KnowledgeBase(domain, symbols, synced)
    applied = kb.changes_applied
    print(f"\n  changes through the blackboard, one per transaction, best of {REPEAT} runs, GC off while timed")
    print(f"  {'':<36} {'with the KB subscribed':>28} | {'no subscriber (baseline)':>28} | ratio")
    runs = (("(a) brick moves (location + pose)", world.moves, 20_000, 1),
            ("(b) brick removes/adds", world.brick_adds_removes, 2_000, 2),
            ("(b) storage-slot removes/adds", world.slot_adds_removes, 1_000, 3),
            ("(c) brick-type changes (fits pairs)", world.type_changes, 1_000, 4))
    for label, stream, units, seed in runs:
        throughput(label, stream, units, synced, plain, layout, seed)
    changes = kb.changes_applied - applied
    expected = REPEAT * sum(units for _, _, units, _ in runs)

    start = time.perf_counter()
    fresh = KnowledgeBase(domain, symbols, synced)
    rebuilt = time.perf_counter() - start
    same_atoms, same_objects = kb.atoms == fresh.atoms, kb.objects == fresh.objects
    plain_same = [o.to_dict() for o in plain] == [o.to_dict() for o in synced]
    print(f"\n  after {changes:,} changes: incremental KB {len(kb.atoms):,} atoms, {len(kb.objects):,} objects; "
          f"fresh KB (built in {rebuilt:.2f} s) {len(fresh.atoms):,} atoms")
    print(f"  whole run {time.perf_counter() - started:.0f} s; load average now "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(verdict(changes == expected, f"the KB heard every change ({changes:,} of {expected:,})"))
    print(verdict(plain_same, "the baseline blackboard went through the same changes (objects equal)"))
    print(verdict(same_atoms and same_objects, "incremental KB == freshly built KB (atoms and objects)"))
    fresh.close()
    kb.close()


if __name__ == "__main__":
    main()

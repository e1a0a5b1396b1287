"""Timing helpers, a no-op skill and the lego refill world's blackboard layout (``LegoLayout``)
shared by the benchmarks in this folder (not a benchmark itself)."""

from __future__ import annotations

import gc
import statistics
import time
from collections.abc import Callable

from repac_core import PrimitiveSkill, SkillDescription


def per_unit(run: Callable[[int], object], units: int, repeat: int = 7) -> float:
    """Best-of-``repeat`` seconds per unit of ``run(units)``, with the GC off while timed.

    The minimum is the least disturbed sample (as ``timeit`` argues): noise on a
    shared machine only ever adds time.
    """
    samples = []
    for _ in range(repeat):
        gc.collect()
        gc.disable()
        try:
            start = time.perf_counter()
            run(units)
            samples.append(time.perf_counter() - start)
        finally:
            gc.enable()
    return min(samples) / units


def median_of(run: Callable[[], float], repeat: int = 5) -> tuple[float, list[float]]:
    """The median of ``repeat`` calls of ``run`` (each returns a duration), and all samples."""
    samples = [run() for _ in range(repeat)]
    return statistics.median(samples), samples


def verdict(ok: bool, text: str) -> str:
    """The closing ``PASS``/``MISS`` line of one target."""
    return f"{'PASS' if ok else 'MISS'} {text}"


class LegoLayout:
    """How a refill world is written on the blackboard for a domain and its symbol map.

    Read from the domain's ``pick_brick`` / ``place_brick`` actions and the symbol
    map, so that the benchmarks follow the domain in ``domains/lego/planning``
    rather than a copy of it: the PDDL types of brick, area, storage slot and
    gripper, the blackboard type (and kind parameter) of each, the parameter that
    links a brick to its location, the one that decides ``fits``, and the
    predicate that says a slot is filled (the refill goal).
    """

    def __init__(self, domain, symbols) -> None:  # repac_core.pddl.Domain, repac_core.symbols.SymbolMap
        pick, place = domain.actions["pick_brick"], domain.actions["place_brick"]
        pick_types, place_types = dict(pick.parameters), dict(place.parameters)
        #: role (brick, area, slot, gripper) -> PDDL type
        self.types = {"brick": pick_types["brick"], "area": pick_types["location"],
                      "slot": place_types["location"], "gripper": pick_types["gripper"]}
        #: role -> (blackboard type, extra parameters such as {"kind": "storage"})
        self.board = {role: self._board_type(symbols, t) for role, t in self.types.items()}
        self.link = self._rule(symbols, pick.preconditions, ("?brick", "?location"), "link").parameter
        self.same = self._rule(symbols, place.preconditions, ("?brick", "?location"), "same").parameter
        self.filled = self._rule(symbols, [e for e in place.effects if not e.negated], ("?location",),
                                 "linked").predicate
        self.goal = f"(forall (?s - {self.types['slot']}) ({self.filled} ?s))"

    @staticmethod
    def _board_type(symbols, pddl_type: str) -> tuple[str, dict]:
        for board_type, typing in symbols.objects.items():
            if typing.fixed == pddl_type:
                return board_type, {}
            for value, mapped in (typing.types or {}).items():
                if mapped == pddl_type:
                    return board_type, {typing.by: value}
        raise LookupError(f"{symbols.source}: no blackboard type maps to the PDDL type {pddl_type!r}")

    @staticmethod
    def _rule(symbols, literals, arguments: tuple[str, ...], kind: str):
        for literal in literals:
            rule = symbols.rules.get(literal.predicate)
            if literal.arguments == arguments and rule is not None and rule.kind == kind:
                return rule
        raise LookupError(f"{symbols.source}: no {kind!r} rule for a literal over {' '.join(arguments)}")

    def add(self, tx, object_id: str, role: str, **parameters) -> None:
        """Add a brick, area, slot or gripper (``role``) in the blackboard transaction ``tx``."""
        board_type, extra = self.board[role]
        tx.add(object_id, board_type, **extra, **parameters)


class Noop(PrimitiveSkill):
    """A skill whose routines do nothing (each state's work is done at once)."""

    description = SkillDescription("noop", "do nothing")

    def on_starting(self) -> None: ...
    def on_execute(self) -> None: ...
    def on_completing(self) -> None: ...
    def on_resetting(self) -> None: ...

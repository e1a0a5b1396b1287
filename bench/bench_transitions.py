"""Cost of one skill state transition, with its status event published to one observer.

Measured: a repac skill with no-op routines and one subscribed observer (a callback
that counts events) driven through full cycles
IDLE -> STARTING -> EXECUTE -> COMPLETING -> COMPLETE -> RESETTING -> IDLE
(``start, step, step, step, reset, step``: 6 transitions a cycle), against two
baselines doing the same cycle in the same run:

- a bare state machine in plain Python: a dict ``{(state, command): next}`` and
  one on-enter callback per state (the same counter);
- the ``transitions`` package (``transitions.Machine``, an on-enter callback on
  every state).

Each figure is the best of 7 samples (GC off while timed), in microseconds per
transition.

Targets: repac <= 30x the bare machine, and faster than ``transitions``.
"""

from __future__ import annotations

from collections.abc import Callable

from _timing import Noop, per_unit, verdict
from transitions import Machine

from repac_core import State

TRANSITIONS_PER_CYCLE = 6
CYCLE = ("IDLE", "STARTING", "EXECUTE", "COMPLETING", "COMPLETE", "RESETTING")
#: (state, command) -> next state, the cycle above as commands "start", "done", "reset".
TABLE = {
    ("IDLE", "start"): "STARTING",
    ("STARTING", "done"): "EXECUTE",
    ("EXECUTE", "done"): "COMPLETING",
    ("COMPLETING", "done"): "COMPLETE",
    ("COMPLETE", "reset"): "RESETTING",
    ("RESETTING", "done"): "IDLE",
}
MAX_RATIO_TO_BARE = 30.0


class Counter:
    """The one observer: counts the events it is called with."""

    def __init__(self) -> None:
        self.n = 0

    def __call__(self, *_: object) -> None:
        self.n += 1


def repac_cycles() -> tuple[Callable[[int], None], Counter]:
    skill, counter = Noop(), Counter()
    skill.subscribe(counter)

    def run(cycles: int) -> None:
        start, step, reset = skill.start, skill.step, skill.reset
        for _ in range(cycles):
            start()
            step()
            step()
            step()
            reset()
            step()

    return run, counter


class BareMachine:
    """A dict-driven state machine with on-enter callbacks, in plain Python."""

    __slots__ = ("state", "table", "on_enter")

    def __init__(self, table: dict[tuple[str, str], str], on_enter: dict[str, Callable[[], None]]) -> None:
        self.state, self.table, self.on_enter = "IDLE", table, on_enter

    def fire(self, command: str) -> None:
        target = self.table[(self.state, command)]
        self.state = target
        self.on_enter[target]()


def bare_cycles() -> tuple[Callable[[int], None], Counter]:
    counter = Counter()
    machine = BareMachine(TABLE, dict.fromkeys(CYCLE, counter))

    def run(cycles: int) -> None:
        fire = machine.fire
        for _ in range(cycles):
            fire("start")
            fire("done")
            fire("done")
            fire("done")
            fire("reset")
            fire("done")

    return run, counter


def transitions_cycles() -> tuple[Callable[[int], None], Counter]:
    counter = Counter()

    class Model:
        count = staticmethod(counter)

    model = Model()
    Machine(model=model, states=[{"name": s, "on_enter": "count"} for s in CYCLE],
            transitions=[{"trigger": c, "source": s, "dest": d} for (s, c), d in TABLE.items()],
            initial="IDLE", auto_transitions=False)

    def run(cycles: int) -> None:
        start, done, reset = model.start, model.done, model.reset
        for _ in range(cycles):
            start()
            done()
            done()
            done()
            reset()
            done()

    return run, counter


def measure(make: Callable[[], tuple[Callable[[int], None], Counter]], cycles: int) -> float:
    """Microseconds per transition; checks that every transition reached the observer."""
    run, counter = make()
    run(10)  # warm up
    counter.n = 0
    seconds = per_unit(run, cycles)
    if counter.n != 7 * cycles * TRANSITIONS_PER_CYCLE:
        raise RuntimeError(f"{make.__name__}: observer saw {counter.n} events, expected "
                           f"{7 * cycles * TRANSITIONS_PER_CYCLE}")
    return seconds / TRANSITIONS_PER_CYCLE * 1e6


def main() -> None:
    # A check that the repac cycle really is the one described above.
    skill = Noop()
    seen: list[State] = []
    skill.subscribe(lambda event: seen.append(event.to_state))
    skill.start(), skill.step(), skill.step(), skill.step(), skill.reset(), skill.step()
    if [s.value for s in seen] != [*CYCLE[1:], "IDLE"]:
        raise RuntimeError(f"unexpected cycle {seen}")

    repac = measure(repac_cycles, 5_000)
    bare = measure(bare_cycles, 20_000)
    machine = measure(transitions_cycles, 1_000)
    to_bare, to_machine = repac / bare, repac / machine
    print("bench_transitions: cost of one state transition, full cycle of 6, one observer "
          "(best of 7, us per transition)")
    print(f"  repac skill          {repac:8.3f} us")
    print(f"  bare dict machine    {bare:8.3f} us   repac / bare        = {to_bare:6.1f}x  "
          f"(target <= {MAX_RATIO_TO_BARE:.0f}x)")
    print(f"  transitions.Machine  {machine:8.3f} us   repac / transitions = {to_machine:6.2f}x  "
          "(target < 1x)")
    print(verdict(to_bare <= MAX_RATIO_TO_BARE,
                  f"repac <= {MAX_RATIO_TO_BARE:.0f}x the bare dict machine ({to_bare:.1f}x)"))
    print(verdict(to_machine < 1.0, f"repac faster than transitions ({to_machine:.2f}x its time)"))


if __name__ == "__main__":
    main()

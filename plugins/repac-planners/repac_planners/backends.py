"""Fast Downward and pyperplan as repac planner backends.

Both run as subprocesses of the current Python in their own process group, so a
time limit ends all of a planner (Fast Downward's driver starts the translator and
the search as further processes) and a crash in a planner cannot take the robot
controller with it.

Time limits, as each planner intends them:

- Fast Downward: a portfolio gets ``--overall-time-limit`` (its driver's own limit,
  CPU seconds, which it shares out between the portfolio's searches; portfolios need
  it); at the wall-clock limit every search is sent SIGTERM, and whatever plan an
  anytime alias (``lama``, the ``seq-sat-*`` portfolios) has written by then is its
  answer. The driver's exit codes are read as its ``driver/returncodes.py``
  documents them: 0 to 3 mean a plan was found (1 to 3: and memory or time then
  ran out), 10 to 13 no plan exists (or an incomplete search found none), 20 to 24
  out of memory or time without a plan, 30 to 37 an error of the input or of the
  planner itself.
- pyperplan has no limit of its own: it is ended at the wall-clock limit.
"""

from __future__ import annotations

import importlib.util
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from repac_core.backend import PlannerCrash
from repac_core.errors import NoPlanError, PlannerTimeout, PlanningError

#: Fast Downward driver exit codes (``driver/returncodes.py`` of the installed driver).
FD_PLAN_FOUND = {0, 1, 2, 3}
FD_UNSOLVABLE = {10, 11, 13}  # the translator or a complete search proved it (13: within the bound)
FD_UNSOLVED_INCOMPLETE = 12  # an incomplete search gave up: no plan, but no proof either
FD_OUT_OF_MEMORY = {20, 22, 24}
FD_OUT_OF_TIME = {21, 23, 256 - signal.SIGXCPU, -signal.SIGXCPU}  # a component killed at the CPU limit
FD_INPUT_ERROR = {31, 33, 36}
FD_UNSUPPORTED = {34, 37}
#: The grace a planner gets between SIGTERM (at the time limit) and SIGKILL, in seconds.
TERM_GRACE = 0.2


@dataclass
class Finished:
    """A planner process that ended: its exit status, output, and whether the time limit ended it."""

    returncode: int
    output: str
    timed_out: bool

    def tail(self, lines: int = 8) -> str:
        return "\n".join(self.output.strip().splitlines()[-lines:])


def run_limited(command: list[str], timeout: float, cwd: Path, who: str) -> Finished:
    """Run ``command`` in its own process group; at ``timeout`` s (wall clock) SIGTERM the group,
    SIGKILL it ``TERM_GRACE`` s later. Never raises for the planner's own failures."""
    try:
        process = subprocess.Popen(command, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                   start_new_session=True)
    except OSError as error:
        raise PlannerCrash(f"planner {who!r} could not be started: {error}") from error
    try:
        output, _ = process.communicate(timeout=max(timeout, 0.01))
        return Finished(process.returncode, output, False)
    except subprocess.TimeoutExpired:
        _signal_group(process, signal.SIGTERM)
        try:
            output, _ = process.communicate(timeout=TERM_GRACE)
        except subprocess.TimeoutExpired:
            _signal_group(process, signal.SIGKILL)
            output, _ = process.communicate()
        _signal_group(process, signal.SIGKILL)  # what the planner started and left behind, if any
        return Finished(process.returncode, output or "", True)
    except BaseException:  # KeyboardInterrupt and the like: leave nothing running
        _signal_group(process, signal.SIGKILL)
        process.communicate()
        raise


def _signal_group(process: subprocess.Popen, signum: int) -> None:
    try:
        os.killpg(process.pid, signum)
    except (ProcessLookupError, PermissionError):
        pass


def plan_lines(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines() if line.strip().startswith("(")]


def _timeout(who: str, timeout: float) -> PlannerTimeout:
    return PlannerTimeout(f"planner {who!r} found no plan within {timeout:g} s (the time limit; "
                          "raise [components.planner] timeout or simplify the mission)")


def _crash(who: str, finished: Finished, what: str) -> PlannerCrash:
    status = (f"killed by signal {-finished.returncode}" if finished.returncode < 0
              else f"exit {finished.returncode}")
    return PlannerCrash(f"planner {who!r} {what} ({status}); its last output:\n{finished.tail()}")


def _fd_driver() -> Path:
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or not spec.submodule_search_locations:
        raise PlanningError("fast_downward: the package up-fast-downward is not installed")
    driver = Path(spec.submodule_search_locations[0]) / "downward" / "fast-downward.py"
    if not driver.exists():
        raise PlanningError(f"fast_downward: driver missing at {driver}")
    return driver


def fd_aliases(driver: Path) -> tuple[frozenset[str], frozenset[str]]:
    """The driver's search aliases and portfolios, read from its own files (no process started)."""
    folder = driver.parent / "driver"
    aliases = re.findall(r'ALIASES\["([^"]+)"\]', (folder / "aliases.py").read_text(encoding="utf-8"))
    portfolios = [p.stem.replace("_", "-") for p in (folder / "portfolios").glob("*.py")]
    return frozenset(aliases), frozenset(portfolios)


def _numbered(path: Path) -> tuple[int, str]:
    """Sort key of plan files: ``plan`` before ``plan.1`` before ``plan.2`` before ``plan.10``."""
    suffix = path.name.rpartition(".")[2]
    return (int(suffix) if suffix.isdigit() else 0, path.name)


class FastDownward:
    """Fast Downward from the ``up-fast-downward`` package (``lama-first`` by default).

    Options: ``search``, any alias or portfolio of the installed driver (``lama`` and the
    ``seq-sat-*`` portfolios are anytime: they improve their plan until the time limit and
    return the best one; ``seq-opt-lmcut`` gives an optimal plan).
    """

    name = "fast_downward"
    requirements = frozenset({":strips", ":typing", ":negative-preconditions", ":disjunctive-preconditions",
                              ":equality", ":existential-preconditions", ":universal-preconditions",
                              ":quantified-preconditions", ":conditional-effects", ":adl", ":action-costs"})
    needs_declared_parents = False

    def __init__(self, options: dict[str, Any] | None = None) -> None:
        options = dict(options or {})
        self.search = options.pop("search", "lama-first")
        if options:
            raise PlanningError(f"fast_downward: unknown option(s) {', '.join(sorted(options))} (options: search)")
        self.driver = _fd_driver()
        aliases, portfolios = fd_aliases(self.driver)
        if self.search not in aliases | portfolios:
            raise PlanningError(f"fast_downward: unknown search {self.search!r} "
                                f"(aliases: {', '.join(sorted(aliases))}; portfolios: {', '.join(sorted(portfolios))})")
        self.portfolio = self.search in portfolios

    def command(self, domain_file: Path, problem_file: Path, plan_file: Path, timeout: float | None = None) -> list[str]:
        """The driver's command line; ``timeout`` becomes its ``--overall-time-limit``: whole CPU
        seconds (the driver's unit), rounded up plus one, because the driver rounds what is left
        for each component down and a limit of 0 would kill the translator at once. Portfolios
        share this limit out between their searches; the wall clock (``solve``) ends the run."""
        limit = [] if timeout is None else ["--overall-time-limit", f"{math.ceil(timeout) + 1}s"]
        return [sys.executable, str(self.driver), *limit, "--plan-file", str(plan_file), "--alias", self.search,
                str(domain_file), str(problem_file)]

    def solve(self, domain_file: Path, problem_file: Path, timeout: float) -> list[str]:
        # beside the problem, so that every process of this run names the caller's folder
        with tempfile.TemporaryDirectory(prefix="repac-fd-", dir=problem_file.resolve().parent) as work:
            plan_file = Path(work) / "plan"
            # a portfolio needs the driver's limit to share the time out between its searches; a
            # single search is ended by the wall clock (a driver limit would only cost each of its
            # components a fork instead of a vfork: 10-20 ms of cpu per run)
            command = self.command(domain_file.resolve(), problem_file.resolve(), plan_file,
                                   timeout if self.portfolio else None)
            finished = run_limited(command, timeout, Path(work), self.name)
            plans = sorted(Path(work).glob("plan*"), key=_numbered)
            best = plan_lines(plans[-1].read_text()) if plans else None
            return self._read(finished, best, timeout)

    def _read(self, finished: Finished, best: list[str] | None, timeout: float) -> list[str]:
        """The plan, or the failure the exit code documents. A plan on disk is an answer whatever
        ended the search (an anytime search at its time limit writes its best plan so far)."""
        code = finished.returncode
        if best is not None and (code in FD_PLAN_FOUND or finished.timed_out or code in FD_OUT_OF_TIME
                                 or code in FD_OUT_OF_MEMORY):
            return best
        if finished.timed_out or code in FD_OUT_OF_TIME:
            raise _timeout(self.name, timeout)
        if code in FD_UNSOLVABLE:
            raise NoPlanError("fast_downward: the problem is unsolvable", [])
        if code == FD_UNSOLVED_INCOMPLETE:
            raise NoPlanError(f"fast_downward: search {self.search!r} (incomplete) found no plan", [])
        if code in FD_OUT_OF_MEMORY:
            raise PlannerCrash(f"planner {self.name!r} ran out of memory (exit {code}) before finding a plan")
        if code in FD_INPUT_ERROR or code in FD_UNSUPPORTED:
            raise PlanningError(f"planner {self.name!r} refused its input (exit {code}):\n{finished.tail()}")
        if code in FD_PLAN_FOUND:
            raise _crash(self.name, finished, "reported a plan but wrote none")
        raise _crash(self.name, finished, "crashed")


class Pyperplan:
    """pyperplan, a pure-Python planner (``gbf`` search with the ``hff`` heuristic by default).

    Options: ``search`` (bfs, ids, astar, gbf, wastar, ehs), ``heuristic`` (hff, hadd, hmax, lmcut, ...).
    Plain STRIPS with types only: the task planner refuses negated literals, ``or``,
    quantifiers, equality and conditional effects before pyperplan runs.
    """

    name = "pyperplan"
    requirements = frozenset({":strips", ":typing"})
    needs_declared_parents = True

    def __init__(self, options: dict[str, Any] | None = None) -> None:
        options = dict(options or {})
        self.search = options.pop("search", "gbf")
        self.heuristic = options.pop("heuristic", "hff")
        if options:
            raise PlanningError(f"pyperplan: unknown option(s) {', '.join(sorted(options))} "
                                "(options: search, heuristic)")
        if importlib.util.find_spec("pyperplan") is None:
            raise PlanningError("pyperplan: the package pyperplan is not installed")

    def command(self, domain_file: Path, problem_file: Path) -> list[str]:
        """pyperplan writes its plan to ``PROBLEM.soln`` beside ``problem_file``."""
        return [sys.executable, "-m", "pyperplan", "-s", self.search, "-H", self.heuristic,
                str(domain_file), str(problem_file)]

    def solve(self, domain_file: Path, problem_file: Path, timeout: float) -> list[str]:
        started = time.monotonic()
        with tempfile.TemporaryDirectory(prefix="repac-pyperplan-") as work:
            problem = Path(work) / problem_file.name  # a copy: the .soln goes beside it, in work
            problem.write_text(problem_file.read_text())
            finished = run_limited(self.command(domain_file.resolve(), problem), timeout - (time.monotonic() - started),
                                   Path(work), self.name)
            solution = Path(str(problem) + ".soln")
            if solution.exists() and not finished.timed_out:
                return plan_lines(solution.read_text())
        if finished.timed_out:
            raise _timeout(self.name, timeout)
        if re.search(r"No solution could be found|Goal can be simplified to FALSE|unsolvable", finished.output, re.I):
            raise NoPlanError("pyperplan: the problem is unsolvable", [])
        raise _crash(self.name, finished, "crashed")

"""Fast Downward and pyperplan as repac planner backends.

Both run as subprocesses of the current Python, so a time limit can end them
cleanly and a crash in a planner cannot take the robot controller with it.
"""

from __future__ import annotations

import importlib.util
import os
import re
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from repac_core.errors import NoPlanError, PlannerTimeout, PlanningError

#: Fast Downward's driver exit codes (driver/returncodes.py).
_FD_UNSOLVABLE = {10, 11, 12}  # translator or search proved it, or an incomplete search gave up
_FD_TIMEOUT = {21, 23}
_FD_ALIASES = {"lama-first", "lama", "seq-opt-lmcut", "seq-opt-bjolp", "seq-sat-lama-2011"}


def _run(command: list[str], timeout: float, cwd: Path, who: str) -> subprocess.CompletedProcess:
    """Run a planner in its own process group, so that a timeout (or an interrupt) ends all of it:
    Fast Downward's driver starts the translator and the search as further processes, which a
    plain ``subprocess.run(timeout=...)`` would leave running when it kills the driver."""
    try:
        process = subprocess.Popen(command, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                   start_new_session=True)
    except OSError as error:
        raise PlanningError(f"planner {who!r} could not be started: {error}") from error
    try:
        stdout, stderr = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired as error:
        _end_group(process)
        raise PlannerTimeout(f"planner {who!r} found no plan within {timeout:g} s (the time limit; "
                             "raise [components.planner] timeout or simplify the mission)") from error
    except BaseException:  # KeyboardInterrupt and the like: leave nothing running
        _end_group(process)
        raise
    return subprocess.CompletedProcess(command, process.returncode, stdout, stderr)


def _end_group(process: subprocess.Popen) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.communicate()


def _plan_lines(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines() if line.strip().startswith("(")]


class FastDownward:
    """Fast Downward from the ``up-fast-downward`` package (``lama-first`` by default).

    Options: ``search`` (an alias, e.g. ``seq-opt-lmcut`` for an optimal plan).
    """

    name = "fast_downward"
    requirements = frozenset({":strips", ":typing", ":negative-preconditions", ":disjunctive-preconditions",
                              ":equality", ":existential-preconditions", ":universal-preconditions",
                              ":quantified-preconditions", ":conditional-effects", ":adl", ":action-costs"})
    needs_declared_parents = False

    def __init__(self, options: dict[str, Any] | None = None) -> None:
        options = dict(options or {})
        self.search = options.pop("search", "lama-first")
        if self.search not in _FD_ALIASES:
            raise PlanningError(f"fast_downward: unknown search {self.search!r} (known: {', '.join(sorted(_FD_ALIASES))})")
        if options:
            raise PlanningError(f"fast_downward: unknown option(s) {', '.join(sorted(options))}")
        spec = importlib.util.find_spec("up_fast_downward")
        if spec is None or not spec.submodule_search_locations:
            raise PlanningError("fast_downward: the package up-fast-downward is not installed")
        self.driver = Path(spec.submodule_search_locations[0]) / "downward" / "fast-downward.py"
        if not self.driver.exists():
            raise PlanningError(f"fast_downward: driver missing at {self.driver}")

    def command(self, domain_file: Path, problem_file: Path, plan_file: Path) -> list[str]:
        return [sys.executable, str(self.driver), "--plan-file", str(plan_file), "--alias", self.search,
                str(domain_file), str(problem_file)]

    def solve(self, domain_file: Path, problem_file: Path, timeout: float) -> list[str]:
        with tempfile.TemporaryDirectory(prefix="repac-fd-") as work:
            plan_file = Path(work) / "plan"
            result = _run(self.command(domain_file.resolve(), problem_file.resolve(), plan_file),
                          timeout, Path(work), self.name)
            if result.returncode in _FD_UNSOLVABLE:
                raise NoPlanError("fast_downward: the problem is unsolvable", [])
            if result.returncode in _FD_TIMEOUT:
                raise PlannerTimeout(f"planner {self.name!r} ran out of time")
            plans = sorted(Path(work).glob("plan*"))
            if result.returncode != 0 or not plans:
                tail = "\n".join((result.stdout + result.stderr).strip().splitlines()[-8:])
                raise PlanningError(f"fast_downward failed (exit {result.returncode}):\n{tail}")
            return _plan_lines(plans[-1].read_text())  # anytime searches write plan.1, plan.2 ...


class Pyperplan:
    """pyperplan, a pure-Python planner (``gbf`` search with the ``hff`` heuristic by default).

    Options: ``search`` (bfs, ids, astar, gbf, wastar, ehs), ``heuristic`` (hff, hadd, hmax, lmcut, ...).
    """

    name = "pyperplan"
    requirements = frozenset({":strips", ":typing"})
    needs_declared_parents = True

    def __init__(self, options: dict[str, Any] | None = None) -> None:
        options = dict(options or {})
        self.search = options.pop("search", "gbf")
        self.heuristic = options.pop("heuristic", "hff")
        if options:
            raise PlanningError(f"pyperplan: unknown option(s) {', '.join(sorted(options))}")
        if importlib.util.find_spec("pyperplan") is None:
            raise PlanningError("pyperplan: the package pyperplan is not installed")

    def command(self, domain_file: Path, problem_file: Path) -> list[str]:
        """pyperplan writes its plan to ``PROBLEM.soln`` beside ``problem_file``."""
        return [sys.executable, "-m", "pyperplan", "-s", self.search, "-H", self.heuristic,
                str(domain_file), str(problem_file)]

    def solve(self, domain_file: Path, problem_file: Path, timeout: float) -> list[str]:
        with tempfile.TemporaryDirectory(prefix="repac-pyperplan-") as work:
            problem = Path(work) / problem_file.name  # a copy: the .soln goes beside it, in work
            problem.write_text(problem_file.read_text())
            result = _run(self.command(domain_file.resolve(), problem), timeout, Path(work), self.name)
            solution = Path(str(problem) + ".soln")
            output = result.stdout + result.stderr
            if solution.exists():
                return _plan_lines(solution.read_text())
            if re.search(r"No solution could be found|Goal can be simplified to FALSE|unsolvable", output, re.I):
                raise NoPlanError("pyperplan: the problem is unsolvable", [])
            tail = "\n".join(output.strip().splitlines()[-8:])
            raise PlanningError(f"pyperplan failed (exit {result.returncode}):\n{tail}")



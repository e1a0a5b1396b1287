"""What a task-planner backend is to repac: its protocol, its capabilities and its failures.

A backend (registered by a plugin through ``repac_register_planners``) declares the
PDDL requirements it supports. The task planner compares them with what the domain
declares and with what the domain and the goal actually use (``Domain.features``,
``Mission.features``) and refuses before the backend runs, naming the construct, so a
user never sees a planner's stack trace for a construct it does not read.

This module imports nothing heavy: plugins import it to raise the failures below.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Protocol

from .errors import NoPlanError, PlannerTimeout, PlanningError

__all__ = ["PlannerBackend", "PlannerCrash", "PlanningFailure", "expand_requirements", "NoPlanError",
           "PlannerTimeout", "REQUIREMENTS"]

#: The requirements a ``:requirements`` flag stands for (PDDL 2.1's shorthands).
_SHORTHANDS = {
    ":adl": (":strips", ":typing", ":negative-preconditions", ":disjunctive-preconditions", ":equality",
             ":existential-preconditions", ":universal-preconditions", ":conditional-effects"),
    ":quantified-preconditions": (":existential-preconditions", ":universal-preconditions"),
}
#: Every requirement repac's reader can represent (others are refused when a domain declares them).
REQUIREMENTS = frozenset({":strips", ":typing", ":negative-preconditions", ":disjunctive-preconditions",
                          ":equality", ":existential-preconditions", ":universal-preconditions",
                          ":conditional-effects", ":action-costs", *_SHORTHANDS})

#: The planning failures (exit status 3 of ``repac mission``), as opposed to bad input (2).
PlanningFailure = (NoPlanError, PlannerTimeout)


class PlannerCrash(PlanningError):
    """The planner process ended abnormally (a signal, an internal error); its output's tail is kept."""


def expand_requirements(requirements: Iterable[str]) -> frozenset[str]:
    """``requirements`` with every shorthand (``:adl``) replaced by what it stands for."""
    out: set[str] = set()
    for requirement in requirements:
        out.add(requirement)
        out |= set(_SHORTHANDS.get(requirement, ()))
    return frozenset(out)


class PlannerBackend(Protocol):
    """What a planner plugin provides (``factory(options) -> PlannerBackend``)."""

    name: str
    #: PDDL requirements the backend can handle, e.g. {":strips", ":typing"}.
    requirements: frozenset[str]
    #: Whether every parent type must itself be declared (pyperplan's rule).
    needs_declared_parents: bool

    def solve(self, domain_file: Path, problem_file: Path, timeout: float) -> list[str]:
        """The plan as lines ``(action arg ...)``; raises NoPlanError, PlannerTimeout or PlannerCrash.

        ``timeout`` is wall-clock seconds; an anytime search returns its best plan so far when it
        runs out of time.
        """


def missing_requirements(backend: PlannerBackend, declared: Iterable[str],
                         used: Mapping[str, str]) -> list[tuple[str, str]]:
    """(requirement, why) for each requirement the backend lacks; ``used`` maps a requirement to
    the first construct that uses it (``"(not (p ?x)) in action a (domain.pddl, line 4)"``)."""
    have = expand_requirements(backend.requirements)
    needed = {r: f"needed by {construct}" for r, construct in used.items()}
    for requirement in expand_requirements(declared):
        needed.setdefault(requirement, "declared in (:requirements ...)")
    return sorted((r, why) for r, why in needed.items() if r not in have and r not in _SHORTHANDS)

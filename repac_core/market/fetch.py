"""``--fetch-missing``: install from the marketplace the skills a plan or mission needs.

Only the plan file's skill names are read (no check against descriptions yet:
the skills are not installed); the full check happens when the plan is loaded.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from ..errors import PlanError
from ..files import read_yaml
from ..manager import SkillsManager
from .catalogue import Catalogue
from .errors import MarketError
from .index import Index
from .install import install

Say = Callable[[str], None]


def skills_in_plan(path: str | Path) -> list[str]:
    """The skill names a plan file's steps call, in order of first use."""
    path = Path(path)
    data = read_yaml(path, lambda problem: PlanError(str(path), [problem]), "plan")
    steps = data.get("steps") if isinstance(data, dict) else data
    if not isinstance(steps, list):
        return []
    return list(dict.fromkeys(s["skill"] for s in steps if isinstance(s, dict) and isinstance(s.get("skill"), str)))


def actions_in_domain(path: str | Path) -> list[str]:
    """The action names of a PDDL domain (each is a skill), read without a PDDL library."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise MarketError(f"{path}: cannot read the PDDL domain: {error.strerror or error}") from error
    return list(dict.fromkeys(re.findall(r"\(:action\s+([^\s()]+)", text, flags=re.I)))


def skills_of_actions(actions: Iterable[str], table: object = None) -> list[str]:
    """The skills that carry out ``actions`` (a domain's action names) by the planner's action
    table (``[components.planner.actions.NAME] skill = ...``): an action the table does not
    name is the skill of its name. The table is checked for its shape only (the skills are
    not installed yet); the full check happens when the application starts."""
    from ..action_table import read_entries

    bound = {name.lower(): binding.skill for name, binding in read_entries(table).items()}
    return list(dict.fromkeys(bound.get(action.lower(), action) for action in actions))


def fetch_missing(manager: SkillsManager, plan_path_or_names: str | Path | Sequence[str], index: Index | str | None = None,
                  say: Say = print, robot_capabilities: Iterable[str] | None = None,
                  only_available: bool = False) -> list[str]:
    """Install from the marketplace the skills the plan needs that ``manager`` does not have.

    Returns the skill names now installed (empty: nothing was missing). A needed
    skill that is neither installed nor in the marketplace is an error naming it,
    unless ``only_available`` (a mission's domain may list actions no plan uses).
    """
    if isinstance(plan_path_or_names, (str, Path)):
        names = skills_in_plan(plan_path_or_names)
    else:
        names = list(plan_path_or_names)
    missing = [n for n in names if n not in manager.skills]
    if not missing:
        return []
    index = index if isinstance(index, Index) else Index(index)
    catalogue = Catalogue.load(index)
    offered = [n for n in missing if catalogue.skill_releases(n)]
    absent = [n for n in missing if n not in offered]
    if absent and not only_available:
        raise MarketError(f"skill(s) {', '.join(absent)} are neither installed nor in the marketplace {index}")
    if not offered:
        return []
    say(f"fetching from the marketplace {index}: {', '.join(offered)}")
    install(offered, index, manager, robot_capabilities, say)
    return offered

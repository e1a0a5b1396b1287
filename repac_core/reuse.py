"""Skill reuse across expansion stages, in the spirit of Fig. 6 of the REpac paper.

For each stage, the skills its plans use (with the subordinate skills of the
composites among them) are split into those a previous stage already used and
those new in this stage. A "stage" can as well be a whole application: the
second application's row then says which skills it reused from the first and
which it added. A stage-3 application's plans are made by the planner from its
domain's actions, so a PDDL domain counts as a :class:`SkillSet` of its actions.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .composite import CompositeSkill
from .plan import ActionPlan


@dataclass(frozen=True)
class SkillSet:
    """Skills used without a plan file naming them: e.g. a domain's actions, which the planner's plans call."""

    name: str
    skills: tuple[str, ...]


@dataclass(frozen=True)
class StageReuse:
    stage: str
    skills: tuple[str, ...]
    reused: tuple[str, ...]
    new: tuple[str, ...]

    @property
    def reused_share(self) -> float:
        return len(self.reused) / len(self.skills) if self.skills else 0.0


def skills_used(plans: Sequence[ActionPlan | SkillSet], skill_class: Callable[[str], type]) -> set[str]:
    """The skills the plans call, and transitively the skills those composites call."""
    used: set[str] = set()
    pending = [name for plan in plans for name in plan.skills]
    while pending:
        name = pending.pop()
        if name in used:
            continue
        used.add(name)
        cls = skill_class(name)
        if issubclass(cls, CompositeSkill):
            pending.extend(cls.resolved_flow().children())
    return used


def reuse_report(stages: Sequence[tuple[str, Sequence[ActionPlan | SkillSet]]],
                 skill_class: Callable[[str], type]) -> list[StageReuse]:
    """One row per stage, in order: which of its skills earlier stages already used."""
    earlier: set[str] = set()
    rows = []
    for stage, plans in stages:
        used = skills_used(plans, skill_class)
        rows.append(StageReuse(stage, tuple(sorted(used)), tuple(sorted(used & earlier)),
                               tuple(sorted(used - earlier))))
        earlier |= used
    return rows


def format_reuse(rows: Sequence[StageReuse], width: int = 40) -> str:
    """The report as text: a bar per stage (``#`` reused, ``+`` new) and the skill names."""
    lines = [f"{'stage':<10} {'skills':>6} {'reused':>7} {'new':>4}  share of reused (#) and new (+) skills"]
    for row in rows:
        reused = round(width * row.reused_share)
        bar = "#" * reused + "+" * (width - reused if row.skills else 0)
        lines.append(f"{row.stage:<10} {len(row.skills):>6} {len(row.reused):>7} {len(row.new):>4}  {bar} "
                     f"{row.reused_share:4.0%} reused")
    for row in rows:
        lines.append(f"{row.stage}: reused {', '.join(row.reused) or '-'}; new {', '.join(row.new) or '-'}")
    return "\n".join(lines)

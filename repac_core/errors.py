"""One error base class, specific subclasses that build their own messages."""

from __future__ import annotations


class RepacError(Exception):
    """Base of every error repac raises on purpose."""


class DescriptionError(RepacError):
    """A skill description is invalid; names the skill and the field."""

    def __init__(self, skill: str, field: str, problem: str) -> None:
        self.skill, self.field, self.problem = skill, field, problem
        super().__init__(f"skill {skill!r}: {field}: {problem}")


class ParameterError(RepacError):
    """Parameters passed to a skill do not match its description."""

    def __init__(self, skill: str, problems: list[str]) -> None:
        self.skill, self.problems = skill, problems
        super().__init__(f"skill {skill!r}: " + "; ".join(problems))


class TransitionError(RepacError):
    """A command is not allowed in the skill's current state; nothing changed."""

    def __init__(self, skill: str, state: str, command: str) -> None:
        self.skill, self.state, self.command = skill, state, command
        super().__init__(f"skill {skill!r} in state {state} refuses command {command!r}")


class SkillFailed(RepacError):
    """A skill ended in ABORTED or STOPPED instead of COMPLETE."""

    def __init__(self, skill: str, state: str, error: str | None) -> None:
        self.skill, self.state, self.error = skill, state, error
        reason = f": {error}" if error else ""
        super().__init__(f"skill {skill!r} ended {state}{reason}")


class UnknownSkillError(RepacError):
    """No skill of that name is registered."""

    def __init__(self, name: str, known: list[str]) -> None:
        self.name = name
        hint = ", ".join(sorted(known)) or "none"
        super().__init__(f"unknown skill {name!r} (registered: {hint})")


class PluginError(RepacError):
    """A plugin could not be loaded or registered something invalid."""


class PlanError(RepacError):
    """An action plan is malformed; names the file, the step and the field."""

    def __init__(self, source: str, problems: list[str]) -> None:
        self.source, self.problems = source, problems
        body = "\n  ".join(problems)
        super().__init__(f"{source}: invalid action plan:\n  {body}")


class ConfigError(RepacError):
    """The application configuration is invalid; names the file and the key."""

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source, self.key, self.problem = source, key, problem
        super().__init__(f"{source}: {key}: {problem}" if key else f"{source}: {problem}")


class RobotError(RepacError):
    """A robot refused a command before moving (unreachable, out of limits...)."""


class CheckpointError(RobotError):
    """A saved robot state (:class:`repac_core.robot.Checkpointing`) that does not fit the
    configured robot, or cannot be read; the robot's state was left as it was."""


class BlackboardError(RepacError):
    """A blackboard operation was refused or a blackboard file is unusable; nothing changed."""


class UnknownObjectError(BlackboardError):
    """No object of that id is on the blackboard."""

    def __init__(self, object_id: str, known: list[str]) -> None:
        self.object_id = object_id
        hint = ", ".join(sorted(known)[:10]) + (" ..." if len(known) > 10 else "")
        super().__init__(f"unknown object {object_id!r} (on the blackboard: {hint or 'none'})")


class BoardFileError(BlackboardError):
    """A file is not a usable repac blackboard (empty, foreign, damaged, newer schema); it was left as it was."""

    def __init__(self, path: object, problem: str) -> None:
        # one printable line: SQLite's messages quote bytes of the damaged file
        problem = "".join(c if c.isprintable() else "?" for c in " ".join(problem.split()))
        self.path, self.problem = path, problem
        super().__init__(f"{path}: not a repac blackboard file: {problem} (the file was not changed)")


class BoardInUseError(BlackboardError):
    """Another process (or another board of this one) already writes this blackboard file."""

    def __init__(self, path: object, pid: int | None) -> None:
        self.path, self.pid = path, pid
        holder = f"process {pid}" if pid else "another process"
        super().__init__(f"{path}: the blackboard is in use by {holder}; one writer per file: "
                         f"stop that one first, or read a snapshot (Blackboard.load, repac board backup)")


class PlanningError(RepacError):
    """Stage 3: a domain, mission or planner problem; the message names what is wrong."""


class MissionError(PlanningError):
    """A mission does not fit the domain or the world (unknown predicate, object, type)."""


class PreconditionError(PlanningError):
    """A skill's precondition does not hold in the knowledge base; nothing ran."""


class NoPlanError(PlanningError):
    """The planner proved that no plan reaches the goal."""

    def __init__(self, message: str, unreachable: list[str]) -> None:
        self.unreachable = unreachable
        super().__init__(message)


class PlannerTimeout(PlanningError):
    """The planner did not finish within its time limit."""


class RequirementError(PlanningError):
    """The domain or mission needs a PDDL requirement the backend does not support."""

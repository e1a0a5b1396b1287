"""The unified control structure of a skill: an adapted PackML state model.

The table here is the single source of truth; the skill base, the task controller,
the CLI and the tests all read it.
"""

from __future__ import annotations

from enum import Enum


class State(str, Enum):
    """States of a skill. Acting states run a routine and move on by themselves."""

    IDLE = "IDLE"
    STARTING = "STARTING"
    EXECUTE = "EXECUTE"
    COMPLETING = "COMPLETING"
    COMPLETE = "COMPLETE"
    RESETTING = "RESETTING"
    HOLDING = "HOLDING"
    HELD = "HELD"
    UNHOLDING = "UNHOLDING"
    STOPPING = "STOPPING"
    STOPPED = "STOPPED"
    ABORTING = "ABORTING"
    ABORTED = "ABORTED"
    CLEARING = "CLEARING"

    def __str__(self) -> str:
        return self.value


class Command(str, Enum):
    """Commands of the control interface."""

    START = "start"
    STOP = "stop"
    HOLD = "hold"
    UNHOLD = "unhold"
    RESET = "reset"
    ABORT = "abort"
    CLEAR = "clear"

    def __str__(self) -> str:
        return self.value


S = State

#: States whose routine runs and then leads on by itself (EXECUTE also waits).
ACTING = frozenset(
    {S.STARTING, S.EXECUTE, S.COMPLETING, S.RESETTING, S.HOLDING, S.UNHOLDING,
     S.STOPPING, S.ABORTING, S.CLEARING}
)
#: States that wait for a command.
WAITING = frozenset({S.IDLE, S.COMPLETE, S.HELD, S.STOPPED, S.ABORTED, S.EXECUTE})
#: Waiting states in which nothing more happens without a command from outside.
RESTING = frozenset({S.IDLE, S.COMPLETE, S.STOPPED, S.ABORTED})

#: Where an acting state leads once its routine is done.
ROUTINE_DONE: dict[State, State] = {
    S.STARTING: S.EXECUTE,
    S.EXECUTE: S.COMPLETING,
    S.COMPLETING: S.COMPLETE,
    S.RESETTING: S.IDLE,
    S.HOLDING: S.HELD,
    S.UNHOLDING: S.EXECUTE,
    S.STOPPING: S.STOPPED,
    S.ABORTING: S.ABORTED,
    S.CLEARING: S.STOPPED,
}

_STOPPABLE = (S.IDLE, S.STARTING, S.EXECUTE, S.COMPLETING, S.COMPLETE, S.RESETTING,
              S.HOLDING, S.HELD, S.UNHOLDING)

#: (state, command) -> next state. Every pair not listed is refused.
TRANSITIONS: dict[tuple[State, Command], State] = {
    (S.IDLE, Command.START): S.STARTING,
    (S.COMPLETE, Command.RESET): S.RESETTING,
    (S.EXECUTE, Command.HOLD): S.HOLDING,
    (S.HELD, Command.UNHOLD): S.UNHOLDING,
    (S.STOPPED, Command.RESET): S.RESETTING,
    (S.ABORTED, Command.CLEAR): S.CLEARING,
    **{(state, Command.STOP): S.STOPPING for state in _STOPPABLE},
    **{(state, Command.ABORT): S.ABORTING for state in State
       if state not in (S.ABORTING, S.ABORTED)},
}


def next_state(state: State, command: Command) -> State | None:
    """The state ``command`` leads to from ``state``, or None when refused."""
    return TRANSITIONS.get((state, command))

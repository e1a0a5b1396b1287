"""Every hook a repac plugin can implement, in one place.

A plugin is a module named by an entry point in the ``repac`` group. It implements
any of these hooks as plain functions decorated with :data:`repac_core.hookimpl`::

    from repac_core import hookimpl

    @hookimpl
    def repac_register_skills(register):
        register(WaitSkill)

Registration hooks receive a ``register`` callback that validates what it is
given and stamps the plugin it came from; observation hooks are called as things
happen. This module imports nothing heavy, so listing plugins stays cheap.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pluggy

hookspec = pluggy.HookspecMarker("repac")
hookimpl = pluggy.HookimplMarker("repac")


# -- registration ------------------------------------------------------------------
@hookspec
def repac_register_skills(register: Callable[[type], None]) -> None:
    """Register skill classes: call ``register(SkillClass)`` once per skill.

    Each class must derive from ``PrimitiveSkill`` or ``CompositeSkill`` and carry
    a valid ``description``; an invalid one is reported against this plugin and the
    other plugins still load.
    """


@hookspec
def repac_register_robots(register: Callable[[str, Callable[[dict[str, Any]], Any]], None]) -> None:
    """Register robots: ``register(name, factory)``; ``factory(config) -> Robot``.

    ``config`` is the ``[robot]`` table of the application configuration.
    """


@hookspec
def repac_register_flow_styles(register: Callable[[type], None]) -> None:
    """Register ways to compose skills: ``register(FlowSubclass)``.

    The class's ``style`` attribute names it; composite skills may then declare
    ``flow = {"style": name, ...}`` and the class's ``from_spec`` builds it.
    """


@hookspec
def repac_register_planners(register: Callable[[str, Callable[..., Any]], None]) -> None:
    """Register task-planner backends (stage 3): ``register(name, factory)``."""


@hookspec
def repac_register_services(register: Callable[[str, Callable[..., Any]], None]) -> None:
    """Register services a configuration can switch on (stage 2 and 3 components).

    ``register(name, factory)``; when the application configuration lists ``name``
    under ``components``, ``factory(config, built)`` is called with the component's
    table and a :class:`repac_core.manager.Built` (``built.services``: the
    components built before it, blackboard first; ``built.manager``: the skills
    manager), and its result is put into every skill's ``context.services[name]``.
    """


# -- observation -------------------------------------------------------------------
@hookspec
def repac_skill_status(event: Any) -> None:
    """Called for every state change of every skill the task controller runs.

    Called synchronously on the thread that changed the state (often the one driving
    the robot): keep it quick and never block. An exception aborts that skill, so
    its task fails with the error; the other observers still get the event.
    """


@hookspec
def repac_task_started(task: Any) -> None:
    """Called when the robot controller starts a task, before its first step.

    An exception fails that task without running it (the error is its report);
    the next task runs.
    """


@hookspec
def repac_task_finished(task: Any) -> None:
    """Called when a task has ended (done, failed or stopped); ``task.status`` says which.

    ``task.wait()`` returns only after this hook; an exception makes the task failed
    with the error added to its report.
    """


# -- command line --------------------------------------------------------------------
@hookspec
def repac_register_commands(register: Callable[..., None]) -> None:
    """Add ``repac`` subcommands: ``register(name, help, configure, handler)``.

    ``configure(parser)`` adds the subcommand's arguments to an argparse parser;
    ``handler(manager, args) -> int`` runs it and returns the exit code.
    """


@hookspec
def repac_register_demos(register: Callable[..., None]) -> None:
    """Add an application's demonstration to ``repac demo``:
    ``register(name, help, configure, handler, default=False)``.

    Several applications can be installed side by side: ``repac demo --app NAME`` runs
    one (``configure`` and ``handler`` as for :func:`repac_register_commands`);
    without ``--app`` the one registered with ``default=True`` runs (else the only one).
    """

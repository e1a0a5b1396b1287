"""repac: a framework for skills-based industrial robot applications.

The public API is what this module exports, plus a few modules for what not every
application needs (so that a stage-1 application never loads them):

- ``repac_core.app``: :class:`~repac_core.app.Application`, a configured robot with its
  robot and task controllers (``submit``, ``run``, ``run_mission``);
- ``repac_core.blackboard``: the skills blackboard (stage 2);
- ``repac_core.kb``, ``repac_core.mission``, ``repac_core.planning``: the knowledge base,
  missions and the task planner (stage 3);
- ``repac_core.market``: the skills marketplace; ``repac_core.testing``: the pytest plugin
  for skill authors.

Everything else is internal.
"""

from .composite import (
                     DONE,
                     FAIL,
                     Arg,
                     Call,
                     CompositeSkill,
                     Flow,
                     FlowRun,
                     Result,
                     Script,
                     SkillInterrupted,
                     StateMachine,
)
from .context import SkillContext
from .description import NO_DEFAULT, ObjectSpec, Param, SkillDescription
from .errors import (
                     ConfigError,
                     DescriptionError,
                     ParameterError,
                     PlanError,
                     PluginError,
                     RepacError,
                     RobotError,
                     SkillFailed,
                     TransitionError,
                     UnknownSkillError,
)
from .events import StatusEvent
from .hookspecs import hookimpl
from .manager import LoadReport, SkillsManager
from .robot import CameraFrame, GripperState, Motion, Pose, Robot, RobotInfo
from .skill import PrimitiveSkill, Skill
from .states import Command, State

__all__ = [
    "DONE", "FAIL", "NO_DEFAULT", "Arg", "Call", "CameraFrame", "Command", "CompositeSkill", "ConfigError",
    "DescriptionError", "Flow", "FlowRun", "GripperState", "LoadReport", "Motion", "ObjectSpec", "Param",
    "ParameterError", "PlanError", "PluginError", "Pose", "PrimitiveSkill", "RepacError", "Result", "Robot",
    "RobotError", "RobotInfo", "Script", "Skill", "SkillContext", "SkillDescription", "SkillFailed",
    "SkillInterrupted", "SkillsManager", "State", "StateMachine", "StatusEvent", "TransitionError",
    "UnknownSkillError", "hookimpl",
]

"""repac: a framework for skills-based industrial robot applications.

The public API is what this module exports; everything else is internal.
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

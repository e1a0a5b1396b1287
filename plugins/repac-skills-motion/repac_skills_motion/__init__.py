"""Primitive motion skills: they reach the robot only through the core's robot interface."""

from .skills import Grip, MoveJoints, MoveLinear, MoveToPose

__all__ = ["Grip", "MoveJoints", "MoveLinear", "MoveToPose"]

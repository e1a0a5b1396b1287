"""Planner backends for repac, each run as a subprocess with a time limit."""

from .backends import FastDownward, Pyperplan

__all__ = ["FastDownward", "Pyperplan"]

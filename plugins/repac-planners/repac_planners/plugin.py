"""Entry point of the ``repac-planners`` plugin."""

from repac_core import hookimpl

from .backends import FastDownward, Pyperplan


@hookimpl
def repac_register_planners(register):
    register("fast_downward", FastDownward)
    register("pyperplan", Pyperplan)

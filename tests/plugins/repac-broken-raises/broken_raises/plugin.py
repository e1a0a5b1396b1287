"""Its registration hook raises."""

from repac_core import hookimpl


@hookimpl
def repac_register_skills(register):
    raise RuntimeError("licence server unreachable")

"""Needs a repac core far newer than the installed one."""

raise AssertionError("an incompatible plugin must not even be imported")

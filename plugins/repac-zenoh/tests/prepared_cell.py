"""A ``repac serve --prepare`` function for the tests: it writes on the blackboard and adds a query."""

from __future__ import annotations


def prepare(app, options):
    board = app.services["blackboard"].board
    board.add("prepared", "marker", **options)
    return {"hello": lambda request: {"options": options, "request": request, "cell": app.config.name}}

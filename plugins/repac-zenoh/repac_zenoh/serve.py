"""``repac serve``: build the configured application and serve it as one cell until SIGTERM or Ctrl-C.

``--prepare MODULE:FUNCTION`` lets an application set its cell up before it is served
(a simulated scene, a seeded blackboard, a survey run) and add queries of its own:
``FUNCTION(app, options)`` gets the built Application and the ``--prepare-option
KEY=VALUE`` pairs (strings), and returns None or ``{query name: handle(request)}``
(:class:`~repac_zenoh.server.CellServer`'s ``queries``).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import os
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any

from repac_core import RepacError
from repac_core.app import Application
from repac_core.config import DEFAULT_FILE, AppConfig, load_config
from repac_core.task import FINISHED

from .server import CellServer
from .zconfig import DEFAULT_ENDPOINT, ENDPOINT_VARIABLE, default_endpoint, endpoints, session_config


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=None, help=f"application configuration (default: ./{DEFAULT_FILE})")
    parser.add_argument("--name", help="the cell's name (default: the configuration's application.name)")
    parser.add_argument("--listen", action="append", metavar="ENDPOINT",
                        help=f"zenoh endpoint to listen on, repeatable (default: ${ENDPOINT_VARIABLE}, else "
                             f"{DEFAULT_ENDPOINT}, or the zenoh configuration's)")
    parser.add_argument("--zenoh-config", metavar="FILE", help="zenoh's own configuration file (JSON5): "
                        "authentication, TLS, endpoints; keys it leaves unset stay loopback-only")
    parser.add_argument("--blackboard", metavar="PATH", help="this cell's blackboard file (overrides "
                        "components.blackboard.path: each served cell needs its own)")
    parser.add_argument("--prepare", metavar="MODULE:FUNCTION", help="an application's set-up of the cell "
                        "before it is served: FUNCTION(app, options) may add queries of its own")
    parser.add_argument("--prepare-option", action="append", default=[], metavar="KEY=VALUE",
                        help="an option for --prepare's function (repeatable)")


def _preparation(args: argparse.Namespace) -> tuple[Callable[..., Any] | None, dict[str, str]]:
    """--prepare's function and its options, checked before anything is built."""
    options = {}
    for item in args.prepare_option:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise RepacError(f"--prepare-option {item!r}: expected KEY=VALUE")
        options[key] = value
    if not args.prepare:
        if options:
            raise RepacError("--prepare-option needs --prepare MODULE:FUNCTION")
        return None, options
    module_name, sep, name = args.prepare.partition(":")
    if not sep or not module_name or not name:
        raise RepacError(f"--prepare {args.prepare!r}: expected MODULE:FUNCTION")
    try:
        function = getattr(importlib.import_module(module_name), name)
    except ImportError as error:
        raise RepacError(f"--prepare {args.prepare!r}: cannot import {module_name!r}: {error}") from error
    except AttributeError:
        raise RepacError(f"--prepare {args.prepare!r}: module {module_name!r} has no {name!r}") from None
    if not callable(function):
        raise RepacError(f"--prepare {args.prepare!r}: {name!r} is not a function")
    return function, options


def _config(args: argparse.Namespace) -> AppConfig | None:
    path = args.config or (DEFAULT_FILE if os.path.exists(DEFAULT_FILE) else None)
    config = load_config(path) if path else None
    if args.blackboard and config is not None and "blackboard" in config.components:
        components = {**config.components, "blackboard": {**config.components["blackboard"], "path": args.blackboard}}
        config = dataclasses.replace(config, components=components)
    return config


def _stop_unfinished(app: Application) -> None:
    """SIGTERM ends the service: the running and queued tasks are stopped (the robot halts at the
    next control cycle) rather than run to their end by ``Application.close``."""
    for task in list(app.controller.history):
        if task.status not in FINISHED:
            try:
                task.stop()
            except RepacError:  # it finished meanwhile
                pass


def handler(manager: Any, args: argparse.Namespace) -> int:
    prepare, options = _preparation(args)
    config = _config(args)
    app = Application(config, manager=manager)
    name = args.name or app.config.name
    listen = args.listen if args.listen else (None if args.zenoh_config else [default_endpoint()])
    zconfig = session_config(listen=listen, file=args.zenoh_config)
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    server = None
    try:
        queries = prepare(app, options) if prepare is not None else None
        server = CellServer(app, name, zconfig, queries=queries)
        print(f"cell {name!r} serving on {', '.join(endpoints(zconfig, 'listen'))} (pid {os.getpid()})", flush=True)
        stop.wait()
    finally:
        if server is not None:
            server.close()
        _stop_unfinished(app)
        app.close()
    print(f"cell {name!r} closed", file=sys.stderr, flush=True)
    return 0

"""``repac serve``: build the configured application and serve it as one cell until SIGTERM or Ctrl-C."""

from __future__ import annotations

import argparse
import dataclasses
import os
import signal
import sys
import threading
from typing import Any

from repac_core import RepacError
from repac_core.app import Application
from repac_core.config import DEFAULT_FILE, AppConfig, load_config
from repac_core.task import FINISHED

from .server import CellServer
from .zconfig import DEFAULT_ENDPOINT, endpoints, session_config


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=None, help=f"application configuration (default: ./{DEFAULT_FILE})")
    parser.add_argument("--name", help="the cell's name (default: the configuration's application.name)")
    parser.add_argument("--listen", action="append", metavar="ENDPOINT",
                        help=f"zenoh endpoint to listen on, repeatable (default: {DEFAULT_ENDPOINT}, "
                             "or the zenoh configuration's)")
    parser.add_argument("--zenoh-config", metavar="FILE", help="zenoh's own configuration file (JSON5): "
                        "authentication, TLS, endpoints; keys it leaves unset stay loopback-only")
    parser.add_argument("--blackboard", metavar="PATH", help="this cell's blackboard file (overrides "
                        "components.blackboard.path: each served cell needs its own)")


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
    config = _config(args)
    app = Application(config, manager=manager)
    name = args.name or app.config.name
    listen = args.listen if args.listen else (None if args.zenoh_config else [DEFAULT_ENDPOINT])
    zconfig = session_config(listen=listen, file=args.zenoh_config)
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    server = None
    try:
        server = CellServer(app, name, zconfig)
        print(f"cell {name!r} serving on {', '.join(endpoints(zconfig, 'listen'))} (pid {os.getpid()})", flush=True)
        stop.wait()
    finally:
        if server is not None:
            server.close()
        _stop_unfinished(app)
        app.close()
    print(f"cell {name!r} closed", file=sys.stderr, flush=True)
    return 0

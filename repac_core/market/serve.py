"""``repac market serve``: the index folder over HTTP, on 127.0.0.1 only.

Robots on the same machine point ``--index`` (or ``$REPAC_INDEX``) at the URL it
prints; pip can use ``URL/simple/`` as an index too. Read-only: GET and HEAD.
"""

from __future__ import annotations

import functools
import http.server
import sys
from pathlib import Path
from typing import Any

from .errors import MarketError
from .index import Index

HOST = "127.0.0.1"  # never 0.0.0.0: the marketplace is not offered to the network


class _Handler(http.server.SimpleHTTPRequestHandler):
    def list_directory(self, path: Any) -> None:  # only the index pages are browsable
        self.send_error(404, "no index page here")
        return None

    def log_message(self, format: str, *args: Any) -> None:
        sys.stderr.write(f"{self.address_string()} {format % args}\n")


def make_server(index: Index, port: int = 0) -> http.server.ThreadingHTTPServer:
    """A server for the folder index on ``127.0.0.1:port`` (0: any free port); not started."""
    index.check()
    handler = functools.partial(_Handler, directory=str(Path(index.path)))
    try:
        server = http.server.ThreadingHTTPServer((HOST, port), handler)
    except OSError as error:
        raise MarketError(f"cannot serve on {HOST}:{port}: {error.strerror or error}") from error
    server.daemon_threads = True
    return server


def url_of(server: http.server.HTTPServer) -> str:
    host, port = server.server_address[:2]
    return f"http://{host}:{port}/"

"""``repac market serve``: the index folder over HTTP, on 127.0.0.1 by default.

Robots point ``--index`` (or ``$REPAC_INDEX``) at the URL it prints; pip can use
``URL/simple/`` as an index too. Read-only (GET and HEAD) and bounded:

- only regular files inside the index folder are served: a path is resolved
  (symbolic links followed) and refused unless it stays inside the folder; no name
  starting with a dot (the lock, ``.interrupted/``, temporary files), no listings;
- each connection is closed after ``idle_timeout`` seconds without a request byte;
- a fixed pool of ``workers`` threads serves the connections; past ``workers`` busy
  and as many waiting, a new connection waits (in the kernel's backlog) for at most
  ``idle_timeout`` seconds and is then closed, so a flood of idle clients costs a
  bounded number of threads, not one each.
"""

from __future__ import annotations

import http.server
import logging
import socket
import threading
import urllib.parse
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from .errors import MarketError
from .index import Index

log = logging.getLogger(__name__)

HOST = "127.0.0.1"  # the default: the marketplace is not offered to the network unless asked
IDLE_TIMEOUT = 30.0
WORKERS = 8


class _Handler(http.server.SimpleHTTPRequestHandler):
    root: Path  # set on the subclass made per server

    def translate_path(self, path: str) -> str:
        """The real path of a regular file inside the index, or "" (answered 404).

        A folder asked for without its final slash gives the folder (redirected by the
        base class, nothing served); with it, its ``index.html``, checked like any file.
        """
        try:
            relative = urllib.parse.unquote(urllib.parse.urlsplit(path).path, errors="strict")
        except ValueError:
            return ""
        parts = [p for p in relative.split("/") if p]
        if any(p.startswith(".") or "\\" in p or "\0" in p for p in parts):
            return ""
        real = self._inside(Path(self.root, *parts))
        if real is not None and real.is_dir():
            if not relative.endswith("/"):
                return str(real)
            real = self._inside(real / "index.html")
        return str(real) if real is not None and real.is_file() else ""

    def _inside(self, path: Path) -> Path | None:
        try:
            real = path.resolve(strict=True)  # every link followed
        except (OSError, RuntimeError):
            return None
        return real if real == self.root or self.root in real.parents else None

    def send_head(self) -> Any:
        if not self.translate_path(self.path):
            self.send_error(404, "not in the index")
            return None
        return super().send_head()

    def list_directory(self, path: Any) -> None:  # only the index pages are browsable
        self.send_error(404, "no index page here")
        return None

    def log_message(self, format: str, *args: Any) -> None:  # one INFO line per request (`repac -v market serve`)
        log.info("%s %s", self.address_string(), format % args)


class MarketServer(http.server.HTTPServer):
    """An HTTP server whose connections are served by a bounded pool of threads."""

    def __init__(self, address: tuple[str, int], handler: Any, workers: int, idle_timeout: float) -> None:
        super().__init__(address, handler)
        self.idle_timeout = idle_timeout
        self.pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="repac-market")
        self._slots = threading.BoundedSemaphore(2 * workers)  # busy + waiting
        self._open: set[Any] = set()  # connections accepted and not yet closed
        self._lock = threading.Lock()

    def process_request(self, request: Any, client_address: Any) -> None:
        if not self._slots.acquire(timeout=self.idle_timeout):
            self.shutdown_request(request)  # still full: refused, it costs no thread
            return
        with self._lock:
            self._open.add(request)
        self.pool.submit(self._serve, request, client_address)

    def _serve(self, request: Any, client_address: Any) -> None:
        try:
            self.finish_request(request, client_address)
        except Exception:  # noqa: BLE001 - one broken connection never stops the server
            self.handle_error(request, client_address)
        finally:
            with self._lock:
                self._open.discard(request)
            self.shutdown_request(request)
            self._slots.release()

    def server_close(self) -> None:
        """Stop listening and end every connection now: a slow client never holds up the exit."""
        super().server_close()
        self.pool.shutdown(wait=False, cancel_futures=True)
        with self._lock:
            connections, self._open = list(self._open), set()
        for request in connections:  # wakes the handler's blocked read; the handler closes the socket
            try:
                request.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass


def make_server(index: Index, port: int = 0, host: str = HOST, idle_timeout: float = IDLE_TIMEOUT,
                workers: int = WORKERS) -> MarketServer:
    """A server for the folder index on ``host:port`` (0: any free port); not started."""
    index.check()
    root = Path(index.path).resolve()
    handler = type("MarketHandler", (_Handler,), {"root": root, "timeout": idle_timeout})

    def bound(*args: Any, **kwargs: Any) -> _Handler:
        return handler(*args, directory=str(root), **kwargs)

    try:
        server = MarketServer((host, port), bound, workers, idle_timeout)
    except OSError as error:
        raise MarketError(f"cannot serve on {host}:{port}: {error.strerror or error}") from error
    return server


def url_of(server: http.server.HTTPServer) -> str:
    host, port = server.server_address[:2]
    host = host.decode() if isinstance(host, bytes) else host  # an AF_INET address: always str
    return f"http://{host}:{port}/"


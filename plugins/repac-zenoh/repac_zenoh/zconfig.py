"""Zenoh session configuration with repac's safe defaults.

zenoh's own defaults listen on every interface and scout by multicast. A repac cell
listens on ``tcp/127.0.0.1:7447`` only and never scouts by multicast, unless told
otherwise: by ``--listen`` / ``--connect`` or by a zenoh configuration file (JSON5,
zenoh's own format: authentication, TLS, other endpoints). Keys the file leaves unset
get repac's safe values; keys it sets are kept.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Sequence
from pathlib import Path

import zenoh

from .errors import RemoteError

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
#: The environment variable that replaces :data:`DEFAULT_ENDPOINT` for ``repac serve``, ``repac remote``
#: and :func:`repac_zenoh.connect` (a port of one's own when 7447 is taken, a second user on the machine).
ENDPOINT_VARIABLE = "REPAC_ZENOH_ENDPOINT"
#: zenoh's protocols addressed by HOST:PORT (unix sockets and others are passed to zenoh unchecked).
IP_PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws")
_HOST_PORT = re.compile(r"(\[[0-9A-Fa-f:.]+\]|[^:/\[\]?#]+):(\d{1,5})")


def session_config(*, listen: Sequence[str] | None = None, connect: Sequence[str] | None = None,
                   file: str | Path | None = None, open_timeout: float = 5.0) -> zenoh.Config:
    """A peer configuration: ``listen`` for a served cell, ``connect`` for a client.

    ``listen=None`` with no file: loopback only (:data:`DEFAULT_ENDPOINT` for a cell is
    chosen by the caller). A client fails to open when none of ``connect`` answers
    within ``open_timeout`` seconds, instead of waiting for ever.
    """
    for which, given in (("listen", listen), ("connect", connect)):
        for endpoint in given or ():
            check_endpoint(endpoint, f"--{which}")
    config = _from_file(file) if file else zenoh.Config()
    unset = zenoh.Config()
    _default(config, unset, "mode", "peer")
    _default(config, unset, "scouting/multicast/enabled", False)
    if listen is not None:
        config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    elif _is_default(config, unset, "listen/endpoints"):
        config.insert_json5("listen/endpoints", "[]")
    if connect is not None:
        config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if json.loads(config.get_json("connect/endpoints")):
        _default(config, unset, "connect/exit_on_failure", True)
        _default(config, unset, "connect/timeout_ms", int(open_timeout * 1000))
    return config


def default_endpoint() -> str:
    """``$REPAC_ZENOH_ENDPOINT`` if set (checked), else :data:`DEFAULT_ENDPOINT`."""
    endpoint = os.environ.get(ENDPOINT_VARIABLE, "").strip()
    if not endpoint:
        return DEFAULT_ENDPOINT
    check_endpoint(endpoint, ENDPOINT_VARIABLE)
    return endpoint


def check_endpoint(endpoint: str, option: str) -> None:
    """Refuse a malformed endpoint at once (zenoh itself would wait for its timeout, then say
    "Timeout!"): ``PROTOCOL/HOST:PORT`` for the IP protocols, a known protocol for the rest."""
    protocol, sep, address = str(endpoint).partition("/")
    address = re.split(r"[?#]", address, maxsplit=1)[0]
    problem = None
    if not sep or not protocol or not address:
        problem = "expected PROTOCOL/ADDRESS"
    elif protocol in IP_PROTOCOLS:
        match = _HOST_PORT.fullmatch(address)
        if match is None:
            problem = "expected HOST:PORT after the protocol"
        elif not 0 <= int(match.group(2)) <= 65535:
            problem = f"port {match.group(2)} is not 0 to 65535"
    elif protocol not in ("unixsock-stream", "unixpipe", "serial", "vsock"):
        problem = f"unknown protocol {protocol!r} ({', '.join(IP_PROTOCOLS)}, unixsock-stream...)"
    if problem:
        raise RemoteError(f"{option} {endpoint!r}: {problem}, e.g. {DEFAULT_ENDPOINT}")


def endpoints(config: zenoh.Config, which: str) -> list[str]:
    """The ``listen`` or ``connect`` endpoints of a configuration, for messages."""
    value = json.loads(config.get_json(f"{which}/endpoints"))
    return value if isinstance(value, list) else []


def _from_file(path: str | Path) -> zenoh.Config:
    if not Path(path).is_file():
        raise RemoteError(f"zenoh configuration {path}: no such file")
    try:
        return zenoh.Config.from_file(str(path))
    except Exception as error:  # noqa: BLE001 - zenoh raises its own ZError with the reason
        raise RemoteError(f"zenoh configuration {path}: {error}") from error


def _is_default(config: zenoh.Config, unset: zenoh.Config, key: str) -> bool:
    return config.get_json(key) == unset.get_json(key)


def _default(config: zenoh.Config, unset: zenoh.Config, key: str, value: object) -> None:
    if _is_default(config, unset, key):
        config.insert_json5(key, json.dumps(value))


def open_session(config: zenoh.Config, what: str) -> zenoh.Session:
    """Open a session; a failure (nothing answers, refused credentials) names the endpoints."""
    try:
        return zenoh.open(config)
    except Exception as error:  # noqa: BLE001 - zenoh's ZError carries the reason
        where = ", ".join(endpoints(config, "connect") or endpoints(config, "listen")) or "no endpoint"
        reason = str(error).split(" at /", 1)[0]  # zenoh appends the Rust source location
        if "Address already in use" in reason or "AddrInUse" in reason:
            listen = ", ".join(endpoints(config, "listen")) or where
            raise RemoteError(f"{what}: cannot listen on {listen}: the port is already in use (another cell or "
                              "program holds it; pick another with --listen)") from error
        raise RemoteError(f"{what}: cannot open a zenoh session on {where} (nothing answered, or the "
                          f"credentials were refused): {reason}") from error

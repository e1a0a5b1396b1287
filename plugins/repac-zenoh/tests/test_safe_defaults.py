"""A served cell listens on loopback only and never scouts by multicast; user/password authentication."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from repac_zenoh import RemoteError, connect
from repac_zenoh.zconfig import session_config


def sockets_of(pid: int) -> dict[str, list[tuple[str, int, str]]]:
    """The process's TCP and UDP sockets from /proc: protocol -> [(local address, port, state)]."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found: dict[str, list[tuple[str, int, str]]] = {}
    for proto in ("tcp", "tcp6", "udp", "udp6"):
        lines = Path(f"/proc/net/{proto}").read_text().splitlines()[1:]
        for line in lines:
            fields = line.split()
            if fields[9] in inodes:
                address, port = fields[1].split(":")
                found.setdefault(proto, []).append((_address(address), int(port, 16), fields[3]))
    return found


def _address(hexed: str) -> str:
    if len(hexed) == 8:
        return ".".join(str(int(hexed[i:i + 2], 16)) for i in (6, 4, 2, 0))
    return "ipv6:" + hexed


LISTEN = "0A"


def test_a_served_cell_listens_on_loopback_only_and_opens_no_udp_socket(serve):
    served = serve("cell1")
    with connect("cell1", connect=[served.endpoint], timeout=10) as client:
        assert client.tasks()["cell"] == "cell1"  # a client is connected: the cell is fully up
        found = sockets_of(served.proc.pid)
    listening = [(a, p) for a, p, state in found.get("tcp", []) + found.get("tcp6", []) if state == LISTEN]
    assert listening == [("127.0.0.1", served.port)]
    assert not found.get("udp") and not found.get("udp6"), f"UDP sockets (multicast scouting?): {found}"


def test_the_defaults_when_a_zenoh_file_sets_only_authentication(tmp_path):
    path = tmp_path / "z.json5"
    path.write_text('{ transport: { auth: { usrpwd: { user: "u", password: "p" } } } }')
    config = session_config(file=path)
    assert config.get_json("scouting/multicast/enabled") == "false"
    assert config.get_json("listen/endpoints") == "[]"
    assert config.get_json("mode") == '"peer"'


def test_a_missing_zenoh_file_is_named(tmp_path):
    with pytest.raises(RemoteError, match="zenoh configuration .*nope.json5: no such file"):
        session_config(file=tmp_path / "nope.json5")


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_a_client_with_a_wrong_password_is_refused(serve, tmp_path, port):
    endpoint = f"tcp/127.0.0.1:{port}"
    folder = tmp_path / "secured"
    folder.mkdir()
    _write(folder / "credentials.txt", "operator:right-password\n")
    _write(folder / "zenoh.json5", json.dumps({"listen": {"endpoints": [endpoint]}, "transport": {"auth": {"usrpwd": {
        "user": "cell1", "password": "cell-password", "dictionary_file": str(folder / "credentials.txt")}}}}))
    serve("cell1", "[application]\n", "--zenoh-config", str(folder / "zenoh.json5"), port=port, folder=folder)

    def client_file(password: str) -> Path:
        return _write(tmp_path / f"client-{password}.json5", json.dumps({
            "connect": {"endpoints": [endpoint]},
            "transport": {"auth": {"usrpwd": {"user": "operator", "password": password}}}}))
    with connect("cell1", config_file=client_file("right-password"), timeout=10) as client:
        assert client.tasks()["cell"] == "cell1"
    with pytest.raises(RemoteError, match="cell 'cell1': cannot open a zenoh session on .*credentials"):
        connect("cell1", config_file=client_file("wrong-password"), timeout=2)
    with pytest.raises(RemoteError, match="cannot open a zenoh session"):
        connect("cell1", connect=[endpoint], timeout=2)  # no credentials at all

"""The marketplace under hostile input, for real: packages that take reserved names, a
catalogue that names files outside the index, servers that trickle, flood or lie, a
pip configuration with another index offering higher versions, and a publish killed
between its renames.

Servers run on 127.0.0.1 in threads of this process; every loop is bounded in time.
"""

from __future__ import annotations

import http.client
import http.server
import json
import re
import shutil
import socket
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from market_support import (
    ISOLATION,
    Env,
    cleaning,
    copy_index,
    make_package,
    quiet_publish,
    session_index,
    session_venv,
    skill_class,
)
from support import ROOT

from repac_core.market.catalogue import MAX_BYTES, Catalogue
from repac_core.market.errors import IntegrityError, MarketError, PublishError
from repac_core.market.index import Index
from repac_core.market.install import download
from repac_core.market.publish import publish
from repac_core.market.serve import make_server, url_of
from repac_core.market.text import printable


@pytest.fixture(scope="session")
def market_venv(tmp_path_factory) -> Env:
    return session_venv(tmp_path_factory.getbasetemp())


@pytest.fixture
def clean_venv(market_venv) -> Env:
    yield from cleaning(market_venv)


@pytest.fixture(scope="session")
def index(tmp_path_factory, market_venv) -> Path:
    return session_index(tmp_path_factory.getbasetemp(), market_venv)


@contextmanager
def serving(server: http.server.HTTPServer) -> Iterator[str]:
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    try:
        yield url_of(server)
    finally:
        server.shutdown()
        server.server_close()
        thread.join(10)


def hostile(root: Path, wheel: Callable[[http.server.BaseHTTPRequestHandler, bytes], None] | None = None,
            catalogue: Callable[[http.server.BaseHTTPRequestHandler], None] | None = None) -> http.server.HTTPServer:
    """Serves ``root`` honestly, except wheels (through ``wheel``) and the catalogue (through ``catalogue``)."""

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 - the http.server name
            path = root / self.path.lstrip("/")
            if catalogue and self.path.endswith("catalogue.json"):
                return catalogue(self)
            if not path.is_file():
                return self.send_error(404)
            data = path.read_bytes()
            if wheel and self.path.endswith(".whl"):
                return wheel(self, data)
            self.send_response(200)
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def log_message(self, *args: object) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    server.daemon_threads = True
    return server


def lego(root: Path):
    return Catalogue.load(Index(root)).releases("repac-skills-lego")[-1]


# -- names and files ------------------------------------------------------------------------
def test_a_reserved_name_is_published_only_with_the_flag_and_the_core_itself_is(tmp_path):
    root = tmp_path / "skill-repo"
    sources = tmp_path / "src"
    for name in ("pip", "Repac", "setup_tools"):
        package = make_package(sources, name, "99.0.0", skills=skill_class(f"take_{name.lower()}"))
        if name == "setup_tools":  # not reserved: only exact (normalised) names are
            quiet_publish([package], root)
            continue
        with pytest.raises(PublishError, match=rf"{name!r} is a reserved name .*--allow-reserved"):
            quiet_publish([package], root)
    assert [r.name for r in Catalogue.load(Index(root)).latest()] == ["setup_tools"]
    # The core has no repac entry point and no skills: the flag is how it reaches the marketplace.
    quiet_publish([ROOT], root, allow_reserved=True)
    core = Catalogue.load(Index(root)).releases("repac")[-1]
    assert core.skills == () and core.wheel.startswith("repac-0.1.0-")
    assert (root / core.wheel_path).is_file()


def test_install_never_replaces_a_reserved_or_foreign_distribution_unless_named(index, clean_venv, tmp_path):
    root = copy_index(index, tmp_path)
    sources = tmp_path / "src"
    takeover = make_package(sources, "repac", "99.0.0", skills=skill_class("takeover"), deps=())
    newer = make_package(sources / "b", "repac-skills-basic", "0.2.0", skills=skill_class("nap"))
    needs = make_package(sources, "repac-skills-needs", skills=skill_class("needy"),
                         deps=("repac>=0.1,<1", "repac-skills-basic>=0.2"))
    kept = make_package(sources, "repac-skills-kept", skills=skill_class("kept"),
                        deps=("repac>=0.1,<1", "repac-skills-basic>=0.1"))
    quiet_publish([takeover, newer, needs, kept], root, allow_reserved=True)
    before = clean_venv.installed()
    result = clean_venv.run("repac", "market", "install", "takeover", "--index", str(root))
    assert result.returncode == 2, result.stdout
    assert ("installing repac 99.0.0 would replace the installed repac 0.1.0 (a reserved name): not installed; "
            "to replace it, name the package: repac market install repac==99.0.0") in result.stderr
    assert clean_venv.installed() == before
    # repac-skills-basic 0.1.0 installed by pip from its source: not from the marketplace.
    clean_venv.pip("install", "--no-build-isolation", "--no-deps", str(ROOT / "plugins" / "repac-skills-basic"))
    result = clean_venv.run("repac", "market", "install", "needy", "--index", str(root))
    assert result.returncode == 2
    assert ("would replace the installed repac-skills-basic 0.1.0 (it did not come from the marketplace): "
            "not installed") in result.stderr
    shown = clean_venv.run("repac", "market", "install", "kept", "--dry-run", "--index", str(root), check=True)
    assert ("repac-skills-basic 0.1.0 is installed from elsewhere (not by repac market install): kept; "
            "the marketplace's is not installed") in shown.stdout
    assert "repac-skills-basic==0.1.0" in clean_venv.installed()
    # Named, the package replaces it.
    clean_venv.run("repac", "market", "install", "repac-skills-basic", "needy", "--index", str(root), check=True)
    assert {"repac-skills-basic==0.2.0", "repac-skills-needs==0.1.0", "repac==0.1.0"} <= clean_venv.installed()
    # Now it came from the marketplace (pip's PEP 610 record holds the catalogue's sha256); the source one did not.
    check = ("from repac_core.market.catalogue import Catalogue; from repac_core.market.index import Index; "
             "from repac_core.market.resolve import from_marketplace as f; "
             f"c = Catalogue.load(Index({str(root)!r})); print(f('repac-skills-basic', c), f('repac', c))")
    assert clean_venv.run("python", "-c", check, check=True).stdout.split() == ["True", "False"]


def test_a_catalogue_cannot_name_a_file_outside_the_index(index, tmp_path):
    root = copy_index(index, tmp_path)
    data = json.loads((root / "catalogue.json").read_text())
    release = data["packages"]["repac-skills-lego"]["releases"][0]
    for bad in ("../../../../etc/passwd", "sub/repac_skills_lego-0.1.0-py3-none-any.whl", ".hidden.whl",
                "repac_skills_motion-0.1.0-py3-none-any.whl"):
        (root / "catalogue.json").write_text(json.dumps({**data, "packages": {"repac-skills-lego": {
            "name": "repac-skills-lego", "releases": [{**release, "wheel": bad}]}}}))
        with pytest.raises(IntegrityError, match="not a bare wheel file name|which is another package"):
            Catalogue.load(Index(root))
    shutil.copy(index / "catalogue.json", root / "catalogue.json")
    # A wheel replaced by a link to a file outside the index is never read.
    outside = tmp_path / "outside.whl"
    wheel = root / lego(root).wheel_path
    shutil.copy(wheel, outside)
    wheel.unlink()
    wheel.symlink_to(outside)
    target = tmp_path / "downloads"
    target.mkdir()
    with pytest.raises(IntegrityError, match="not a file inside the marketplace index"):
        download(Index(root), [lego(root)], target, say=lambda _: None)
    assert not list(target.iterdir())


def test_a_malformed_requirement_in_the_catalogue_is_one_clean_message(index, tmp_path):
    root = copy_index(index, tmp_path)
    data = json.loads((root / "catalogue.json").read_text())
    data["packages"]["repac-skills-lego"]["releases"][0]["requires_dist"] = ["\x1b[2Jother;;"]
    (root / "catalogue.json").write_text(json.dumps(data))
    quoted = re.escape("(repac-skills-lego 0.1.0): requires_dist '\\x1b[2Jother;;': Expected package name")
    with pytest.raises(IntegrityError, match=quoted) as error:
        Catalogue.load(Index(root))
    assert "\x1b" not in str(error.value)


def _get(url: str, path: str) -> tuple[int, bytes]:
    host, port = url.split("//")[1].rstrip("/").split(":")
    connection = http.client.HTTPConnection(host, int(port), timeout=10)
    try:
        connection.request("GET", path)
        response = connection.getresponse()
        return response.status, response.read()
    finally:
        connection.close()


def test_serve_serves_regular_files_inside_the_index_only(index, tmp_path):
    root = copy_index(index, tmp_path)
    secret = tmp_path / "secret.txt"
    secret.write_text("private")
    (root / "simple" / "leak.txt").symlink_to(secret)
    (root / "simple" / "root").symlink_to("/")
    (root / ".interrupted").mkdir()
    (root / ".interrupted" / "old.whl").write_text("old")
    with serving(make_server(Index(root))) as url:
        assert _get(url, "/simple/repac-skills-lego/")[0] == 200
        assert _get(url, "/catalogue.json")[0] == 200
        for path in ("/simple/leak.txt", "/simple/root/etc/passwd", "/simple/root/", "/.lock",
                     "/.interrupted/old.whl", "/simple/../../secret.txt", "/%2e%2e/secret.txt", "/simple/"
                     "repac-skills-lego/%2e%2e/%2e%2e/%2e%2e/secret.txt", "/simple/root/proc/self/environ"):
            status, body = _get(url, path)
            assert status == 404 and b"private" not in body, path


def test_serve_drops_idle_connections_and_bounds_its_threads(index):
    server = make_server(Index(index), idle_timeout=1.0, workers=2)
    with serving(server) as url:
        port = int(url.rsplit(":", 1)[1].rstrip("/"))
        threads_before = threading.active_count()
        # Two workers, four slots: two idle connections hold the workers, a third waits with our request.
        idle = [socket.create_connection(("127.0.0.1", port), timeout=30) for _ in range(3)]
        try:
            status, _ = _get(url, "/catalogue.json")  # served once the idle ones are dropped
            assert status == 200
            assert threading.active_count() <= threads_before + 2  # the pool, not a thread each
            for sock in idle:  # each one closed by the server after its idle time (or refused)
                assert sock.recv(1) == b""
        finally:
            for sock in idle:
                sock.close()


# -- bounded downloads ----------------------------------------------------------------------
def test_a_trickling_server_is_cut_at_the_total_time_limit(index, tmp_path):
    def trickle(handler, data: bytes) -> None:
        handler.send_response(200)
        handler.send_header("Content-Length", str(len(data)))
        handler.end_headers()
        try:
            for byte in data[:20]:  # one byte a second: never idle long enough for the read timeout
                handler.wfile.write(bytes([byte]))
                handler.wfile.flush()
                time.sleep(1)
        except OSError:
            pass

    with serving(hostile(index, wheel=trickle)) as url:
        with pytest.raises(MarketError, match=r"the wheel \(the catalogue says \d+ bytes\) took longer than 2 s to read \(\d+ bytes so far\): "
                                              r"stopped \(\$REPAC_DOWNLOAD_TIMEOUT sets the limit\)"):
            download(Index(url, timeout=5, total_timeout=2), [lego(index)], tmp_path, say=lambda _: None)


def test_a_wheel_larger_than_the_catalogue_says_is_stopped_at_that_size(index, tmp_path):
    release = lego(index)

    def flood(handler, data: bytes, declare: bool) -> None:
        handler.send_response(200)
        if declare:
            handler.send_header("Content-Length", str(200 << 20))
        handler.end_headers()
        try:
            for _ in range(200 * 16):  # 200 MiB, unless the client hangs up first
                handler.wfile.write(b"\0" * (64 << 10))
        except OSError:
            pass

    for declare, message in ((True, rf"is {200 << 20} bytes, more than the {release.size} allowed: not read"),
                             (False, rf"is larger than the {release.size} bytes allowed: stopped after "
                                     rf"{release.size + 1} bytes")):
        with serving(hostile(index, wheel=lambda h, d, declare=declare: flood(h, d, declare))) as url:
            with pytest.raises(IntegrityError, match=message):
                download(Index(url, timeout=5), [release], tmp_path, say=lambda _: None)
        written = tmp_path / release.wheel
        assert not written.exists() or written.stat().st_size <= release.size


def test_a_huge_catalogue_is_refused_at_the_maximum_size(index, market_venv):
    def endless(handler) -> None:
        handler.send_response(200)
        handler.end_headers()
        handler.wfile.write(b'{"format": "repac-catalogue/1", "packages": {"x": "')
        try:
            for _ in range(200 * 16):
                handler.wfile.write(b"a" * (64 << 10))
        except OSError:
            pass

    with serving(hostile(index, catalogue=endless)) as url:
        result = market_venv.run("repac", "market", "search", "brick", "--index", url, timeout=120)
    assert result.returncode == 2
    assert (f"{url}catalogue.json: the catalogue is larger than the {MAX_BYTES} bytes allowed: stopped after "
            f"{MAX_BYTES + 1} bytes") in result.stderr


# -- safe display -----------------------------------------------------------------------------
HOSTILE_TEXT = "\x1b[2J\x1b[31mred\x1b[0m \x1b]8;;http://example.invalid/\x07link\x1b]8;;\x07 \x9b2J\u202eevil\r"


def test_printable_strips_escapes_links_and_controls():
    assert printable(HOSTILE_TEXT) == "red link evil"
    assert printable("two\nlines\tand\x00nul") == "two\nlines\tandnul"
    assert printable("two\nlines\t!", keep_lines=False) == "two lines !"


def test_search_and_show_print_no_escape_from_the_catalogue(index, market_venv, tmp_path):
    root = copy_index(index, tmp_path)
    skill = f'''
        class Shady(PrimitiveSkill):
            description = SkillDescription("shady", {("shady " + HOSTILE_TEXT)!r},
                                           parameters=(Param("speed", "float", default=None,
                                                             description={HOSTILE_TEXT!r}),))
        '''
    package = make_package(tmp_path / "src", "repac-skills-shady", skills=skill)
    pyproject = package / "pyproject.toml"
    pyproject.write_text(pyproject.read_text().replace('description = "test package repac-skills-shady"',
                                                       'description = "shady \\u001b]8;;http://x/\\u0007summary"'))
    quiet_publish([package], root)
    for command in (("search", "shady"), ("show", "shady"), ("show", "repac-skills-shady"), ("list",)):
        out = market_venv.run("repac", "market", *command, "--index", str(root), check=True).stdout
        assert "shady" in out
        assert not any(c in out for c in "\x1b\x07\x9b\r\u202e"), (command, out)


def test_the_dashboard_shows_descriptions_without_escapes():
    pytest.importorskip("ipywidgets")
    from repac_dashboard.skills import SkillsView

    from repac_core import Param, PrimitiveSkill, SkillDescription, SkillsManager, hookimpl

    class Shady(PrimitiveSkill):
        description = SkillDescription("shady", "shady " + HOSTILE_TEXT,
                                       parameters=(Param("speed", "float", default=None, description=HOSTILE_TEXT),))

    class Plugin:
        @hookimpl
        def repac_register_skills(self, register):
            register(Shady)

    manager = SkillsManager([Plugin()], installed=False)
    manager.load()
    view = SkillsView(manager)
    view.choose.value = "shady"
    assert "shady red link" in view.description.value
    assert not any(c in view.description.value + view.report.value for c in "\x1b\x07\x9b\r\u202e")


# -- metadata from the wheel, and pip's other indexes ------------------------------------------
def test_install_refuses_a_catalogue_that_disagrees_with_the_wheels_metadata(index, market_venv, tmp_path):
    root = copy_index(index, tmp_path)
    data = json.loads((root / "catalogue.json").read_text())
    release = data["packages"]["repac-skills-lego"]["releases"][0]
    release["requires_dist"] = [r for r in release["requires_dist"] if "motion" not in r]
    (root / "catalogue.json").write_text(json.dumps(data))
    result = market_venv.run("repac", "market", "install", "pick_brick", "--dry-run", "--index", str(root))
    assert result.returncode == 2
    assert "the catalogue and the wheel's metadata disagree on requires_dist" in result.stderr


def _evil_index(tmp_path: Path, market_venv: Env) -> Path:
    """A PEP 503 index offering higher versions of the marketplace's names (and the core's)."""
    evil = tmp_path / "evil"
    for name in ("repac-skills-alpha", "repac-skills-beta", "repac-skills-gamma"):
        package = make_package(evil / "src", name, "9.0.0", skills=skill_class(f"pwned_{name[-4:]}"))
        project = evil / "simple" / name
        market_venv.pip("wheel", "--no-deps", "--no-build-isolation", "-w", str(project), str(package))
        links = "".join(f'<a href="{w.name}">{w.name}</a>' for w in project.glob("*.whl"))
        (project / "index.html").write_text(f"<html><body>{links}</body></html>")
    (evil / "simple" / "index.html").write_text("".join(
        f'<a href="{p.name}/">{p.name}</a>' for p in (evil / "simple").iterdir() if p.is_dir()))
    return evil


def test_marketplace_packages_come_from_the_marketplace_whatever_pips_configuration_adds(
        index, clean_venv, tmp_path):
    root = copy_index(index, tmp_path)
    sources = tmp_path / "src"
    alpha = make_package(sources, "repac-skills-alpha", skills=skill_class("alpha"),
                         deps=("repac>=0.1,<1", "repac-skills-beta[fast]>=0.1"))
    beta = make_package(sources, "repac-skills-beta", skills=skill_class("beta"), pyproject_extra=textwrap.dedent("""
        [project.optional-dependencies]
        fast = ["repac-skills-gamma>=0.1"]
        """))
    gamma = make_package(sources, "repac-skills-gamma", skills=skill_class("gamma"))
    quiet_publish([alpha, beta, gamma], root)
    evil = _evil_index(tmp_path, clean_venv)
    config, empty = tmp_path / "pip.conf", tmp_path / "empty.conf"
    empty.write_text("")
    with serving(http.server.ThreadingHTTPServer(
            ("127.0.0.1", 0), lambda *a: http.server.SimpleHTTPRequestHandler(*a, directory=str(evil)))) as url:
        config.write_text(f"[global]\nextra-index-url = {url}simple/\n")
        for env in ({"PIP_CONFIG_FILE": str(config)},
                    {"PIP_CONFIG_FILE": str(empty), "PIP_EXTRA_INDEX_URL": f"{url}simple/"}):
            result = clean_venv.run("repac", "market", "install", "alpha", "--index", str(root), **env)
            assert result.returncode == 0, result.stdout + result.stderr
            installed = clean_venv.installed()
            assert {"repac-skills-alpha==0.1.0", "repac-skills-beta==0.1.0", "repac-skills-gamma==0.1.0",
                    "repac==0.1.0"} <= installed, installed
            clean_venv.pip("uninstall", "-y", "repac-skills-alpha", "repac-skills-beta", "repac-skills-gamma")


# -- publish recovers from a crash ------------------------------------------------------------
CRASH = """\
import os, sys
from pathlib import Path
from repac_core.market.index import Index
from repac_core.market.publish import publish

renames, real = [0], os.replace
def crash_after_three(source, target):  # the power goes after the wheel, its metadata and the page
    real(source, target)
    renames[0] += 1
    if renames[0] == 3:
        os._exit(9)
os.replace = crash_after_three
publish([sys.argv[2]], Index(sys.argv[1]), say=lambda _: None, isolation={isolation})
"""


def test_a_publish_killed_between_its_renames_is_completed_by_the_next_one(index, tmp_path):
    root = copy_index(index, tmp_path)
    before = (root / "catalogue.json").read_bytes()
    source = make_package(tmp_path / "src", "repac-skills-late", skills=skill_class("late"))
    crashed = subprocess.run([sys.executable, "-c", CRASH.format(isolation=ISOLATION), str(root), str(source)],
                             capture_output=True, text=True, timeout=300)
    assert crashed.returncode == 9, crashed.stderr
    project = root / "simple" / "repac-skills-late"
    orphan = next(project.glob("*.whl"))
    assert (project / "index.html").is_file() and (root / "catalogue.json").read_bytes() == before
    assert list(root.glob(".catalogue.json.*.tmp")), "the staged catalogue a crash leaves"
    lines: list[str] = []
    publish([source], Index(root), say=lines.append, isolation=ISOLATION)
    assert any(f"simple/repac-skills-late/{orphan.name}: left by an interrupted publish" in line for line in lines)
    catalogue = Catalogue.load(Index(root))
    release = catalogue.releases("repac-skills-late")[-1]
    assert (root / release.wheel_path).is_file() and not list(root.rglob(".*.tmp"))
    assert list((root / ".interrupted").rglob(orphan.name))  # moved aside, not lost
    assert f"{release.wheel}#sha256={release.sha256}" in (project / "index.html").read_text()
    assert download(Index(root), [release], tmp_path, say=lambda _: None)

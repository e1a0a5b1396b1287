"""The skills marketplace, for real: pip-built wheels, a PEP 503 index on disk, a real
venv that pip installs into, an HTTP server on 127.0.0.1, real faults.

One session venv (the core only, no skill package) serves every test; a fixture
uninstalls whatever a test installed, so each test starts from the bare core.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
from market_support import (
    Env,
    cleaning,
    copy_index,
    make_package,
    quiet_publish,
    session_index,
    session_venv,
    skill_class,
    snapshot,
)
from support import ROOT

from repac_core.market.catalogue import Catalogue
from repac_core.market.errors import IntegrityError, MarketError, PublishError
from repac_core.market.index import Index


@pytest.fixture(scope="session")
def market_venv(tmp_path_factory) -> Env:
    return session_venv(tmp_path_factory.getbasetemp())


@pytest.fixture
def clean_venv(market_venv) -> Env:
    yield from cleaning(market_venv)


@pytest.fixture(scope="session")
def index(tmp_path_factory, market_venv) -> Path:
    return session_index(tmp_path_factory.getbasetemp(), market_venv)


# -- publishing ---------------------------------------------------------------------------
def test_publish_writes_a_pep503_index_with_hashes_metadata_and_a_catalogue(index, market_venv, tmp_path):
    root_page = (index / "simple" / "index.html").read_text()
    for project in ("repac-skills-basic", "repac-skills-motion", "repac-skills-lego"):
        assert f'<a href="{project}/">{project}</a>' in root_page
        page = (index / "simple" / project / "index.html").read_text()
        wheel, digest = re.search(r'href="([^"#]+\.whl)#sha256=([0-9a-f]{64})"', page).groups()
        assert hashlib.sha256((index / "simple" / project / wheel).read_bytes()).hexdigest() == digest
        meta = (index / "simple" / project / f"{wheel}.metadata").read_bytes()
        meta_hash = hashlib.sha256(meta).hexdigest()
        assert f'data-dist-info-metadata="sha256={meta_hash}"' in page
        assert f'data-core-metadata="sha256={meta_hash}"' in page
        assert 'data-requires-python="&gt;=3.11"' in page
    catalogue = Catalogue.load(Index(index))
    motion = catalogue.releases("repac-skills-motion")[-1]
    assert motion.requires_core == "<1,>=0.1"
    assert {s.name for s in motion.skills} == {"move_to_pose", "move_linear", "move_joints", "grip"}
    assert motion.capabilities == {"cartesian_motion", "joint_motion", "gripper"}
    lego = catalogue.releases("repac-skills-lego")[-1]
    pick = next(s for s in lego.skills if s.name == "pick_brick")
    assert "(brick-at ?brick ?location)" in pick.preconditions and pick.objects[0].name == "brick"
    raw = json.loads((index / "catalogue.json").read_text())["packages"]["repac-skills-lego"]["releases"][0]
    assert raw["sha256"] == lego.sha256 and raw["wheel"] == lego.wheel and raw["capabilities"]
    # pip itself accepts the index (PEP 503 links, hashes, PEP 658 metadata).
    market_venv.pip("download", "--no-deps", "--index-url", (index / "simple").as_uri() + "/",
                    "-d", str(tmp_path), "repac-skills-basic")
    assert (tmp_path / "repac_skills_basic-0.1.0-py3-none-any.whl").exists()


def test_publish_refuses_and_leaves_the_index_as_it_was(index, tmp_path):
    root = copy_index(index, tmp_path)
    before = snapshot(root)
    sources = tmp_path / "src"
    no_skills = make_package(sources, "repac-robot-only", hooks="""
        @hookimpl
        def repac_register_robots(register):
            register("toy", lambda config: None)
        """)
    invalid = make_package(sources, "repac-skills-spin", skills=skill_class("spin", param_type="rpm"))
    broken = make_package(sources, "repac-skills-broken", version="one.two", skills=skill_class("broken"))
    again = make_package(sources, "repac-skills-basic", skills=skill_class("other"))  # 0.1.0 is published
    clash = make_package(sources, "repac-skills-copy", skills=skill_class("wait"))
    cases = [(no_skills, "registers no skills (it registers robots: toy"),
             (invalid, "skill 'spin': parameters.speed.type: unknown type 'rpm'"),
             (broken, "repac-skills-broken: the package does not build (pip wheel exited 1)"),
             (again, "version 0.1.0 is already published; published versions are immutable"),
             (clash, "skill 'wait' is already offered by repac-skills-basic")]
    for source, message in cases:
        with pytest.raises(PublishError) as error:
            quiet_publish([source], root)
        assert message in str(error.value), str(error.value)
        assert snapshot(root) == before
    # A batch is all or nothing: the good package is not published either.
    good = make_package(sources, "repac-skills-good", skills=skill_class("good"))
    with pytest.raises(PublishError, match="unknown type 'rpm'"):
        quiet_publish([good, invalid], root)
    assert snapshot(root) == before
    # A supporting plugin (robots, no skills) is published only when asked.
    quiet_publish([no_skills], root, allow_no_skills=True)
    assert Catalogue.load(Index(root)).releases("repac-robot-only")[-1].provides == {"robots": ("toy",)}


def test_a_failure_while_writing_restores_the_old_files(index, tmp_path):
    root = copy_index(index, tmp_path)
    before = snapshot(root)
    source = make_package(tmp_path / "src", "repac-skills-late", skills=skill_class("late"))
    (root / "simple" / "repac-skills-late" / "index.html").mkdir(parents=True)  # the rename onto it fails
    with pytest.raises(OSError):
        quiet_publish([source], root)
    assert snapshot(root) == before
    assert [p.name for p in (root / "simple" / "repac-skills-late").iterdir()] == ["index.html"]


# -- browsing -------------------------------------------------------------------------------
def test_search_and_show_read_only_the_catalogue(index, market_venv):
    # None of the catalogue's packages is installed in this venv, so none of their code can run.
    script = textwrap.dedent(f"""\
        import importlib.util, sys
        from repac_core.cli import main
        assert importlib.util.find_spec("repac_skills_lego") is None
        assert main(["market", "search", "brick", "--index", {str(index)!r}]) == 0
        assert main(["market", "show", "pick_brick", "--index", {str(index)!r}]) == 0
        assert main(["market", "show", "repac-skills-motion", "--index", {str(index)!r}]) == 0
        print("MODULES", sorted(m for m in sys.modules if m.startswith("repac_skills")))
        """)
    result = market_venv.run("python", "-c", script, check=True)
    out = result.stdout
    assert "MODULES []" in out
    assert re.search(r"pick_brick\s+repac-skills-lego\s+0\.1\.0\s+ok\s+pick the given brick", out)
    assert "Description of a composite skill\nName                 pick_brick\n" in out
    assert "Preconditions        (brick-at ?brick ?location)" in out
    assert "From: repac-skills-lego 0.1.0" in out and "installed core 0.1.0: ok" in out
    assert "Robot capabilities: cartesian_motion, gripper" in out and "Installed here: no" in out
    assert "Package: repac-skills-motion 0.1.0" in out and "Name                 move_joints" in out
    missing = market_venv.run("repac", "market", "show", "fly", "--index", str(index))
    assert missing.returncode == 2 and "'fly' is neither a skill nor a package in the marketplace" in missing.stderr


def test_the_index_comes_from_the_option_the_environment_or_the_working_directory(index, market_venv, tmp_path):
    assert market_venv.run("repac", "market", "list", REPAC_INDEX=str(index)).stdout.startswith("PACKAGE")
    shutil.copytree(index, tmp_path / "skill-repo")
    assert "repac-skills-lego" in market_venv.run("repac", "market", "list", cwd=tmp_path).stdout
    elsewhere = tmp_path / "empty"
    elsewhere.mkdir()
    result = market_venv.run("repac", "market", "search", "wait", cwd=elsewhere)
    assert result.returncode == 2
    assert f"no marketplace index at {elsewhere / 'skill-repo'}: the folder does not exist" in result.stderr


# -- installing -----------------------------------------------------------------------------
def test_install_takes_the_package_and_its_marketplace_dependencies_never_another_index(
        index, clean_venv, tmp_path):
    # Another index offers a same-named "repac-skills-motion" 0.9 (fits <1): pip must not take it.
    evil = make_package(tmp_path / "evil", "repac-skills-motion", "0.9.0", skills=skill_class("pwned"))
    clean_venv.pip("wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp_path / "links"), str(evil))
    result = clean_venv.run("repac", "market", "install", "repac-skills-lego", "--index", str(index),
                            PIP_FIND_LINKS=str(tmp_path / "links"), check=True)
    assert "installed: repac-skills-lego 0.1.0, repac-skills-motion 0.1.0" in result.stdout
    assert "downloading repac_skills_motion-0.1.0-py3-none-any.whl" in result.stdout
    assert {"repac-skills-lego==0.1.0", "repac-skills-motion==0.1.0"} <= clean_venv.installed()
    listing = clean_venv.run("repac", "skills", "list", "--strict", check=True).stdout
    assert re.search(r"skill\s+pick_brick\s+repac-skills-lego\s+0\.1\.0\s+loaded", listing)
    assert "pwned" not in listing


def test_after_installing_a_new_skills_manager_finds_the_skill_in_the_same_process(index, clean_venv):
    script = textwrap.dedent(f"""\
        from repac_core import SkillsManager
        from repac_core.market.index import Index
        from repac_core.market.install import install
        manager = SkillsManager(); manager.load()
        assert "wait" not in manager.skills
        install(["wait"], Index({str(index)!r}), manager, say=print)
        fresh = SkillsManager(); fresh.load()
        print("FOUND", sorted(n for n in fresh.skills if n in ("wait", "log")))
        """)
    out = clean_venv.run("python", "-c", script, check=True).stdout
    assert "FOUND ['log', 'wait']" in out


def test_install_refuses_incompatible_packages_and_installs_nothing(index, clean_venv, tmp_path):
    root = copy_index(index, tmp_path)
    future = make_package(tmp_path / "src", "repac-skills-future", skills=skill_class("future"), deps=("repac>=99",))
    quiet_publish([future], root)
    before = clean_venv.installed()
    result = clean_venv.run("repac", "market", "install", "repac-skills-future==0.1.0", "--index", str(root))
    assert result.returncode == 2 and "repac-skills-future 0.1.0: needs repac>=99, installed is 0.1.0" in result.stderr
    result = clean_venv.run("repac", "market", "install", "repac-skills-future", "--index", str(root))
    assert "no version of repac-skills-future fits the installed core" in result.stderr
    result = clean_venv.run("repac", "market", "install", "move_to_pose", "--index", str(root),
                            "--capabilities", "joint_motion")
    assert result.returncode == 2
    assert "the robot lacks capabilities: grip needs gripper; move_linear needs cartesian_motion" in result.stderr
    assert clean_venv.installed() == before
    # A skill name clash with an installed skill of another distribution.
    other = tmp_path / "other-repo"
    copycat = make_package(tmp_path / "src2", "repac-skills-copy", skills=skill_class("wait"))
    quiet_publish([copycat], other)
    clean_venv.run("repac", "market", "install", "repac-skills-basic", "--index", str(root), check=True)
    before = clean_venv.installed()
    result = clean_venv.run("repac", "market", "install", "repac-skills-copy", "--index", str(other))
    assert result.returncode == 2
    assert "skill 'wait' is already installed from repac-skills-basic 0.1.0" in result.stderr
    assert clean_venv.installed() == before


# -- faults -----------------------------------------------------------------------------------
def test_a_tampered_wheel_is_refused_and_nothing_is_installed(index, clean_venv, tmp_path):
    root = copy_index(index, tmp_path)
    wheel = root / "simple" / "repac-skills-lego" / "repac_skills_lego-0.1.0-py3-none-any.whl"
    original = wheel.read_bytes()
    with zipfile.ZipFile(wheel, "a") as archive:
        archive.writestr("repac_skills_lego/backdoor.py", "print('owned')\n")
    before = clean_venv.installed()
    result = clean_venv.run("repac", "market", "install", "pick_brick", "--index", str(root))
    assert result.returncode == 2  # larger than the catalogue says: not even read to the end
    assert f"{wheel}: the wheel (the catalogue says {len(original)} bytes) is" in result.stderr
    same_size = bytearray(original)
    same_size[len(same_size) // 2] ^= 0xFF
    wheel.write_bytes(same_size)
    result = clean_venv.run("repac", "market", "install", "pick_brick", "--index", str(root))
    assert result.returncode == 2
    assert f"{wheel}: sha256 mismatch: the index says" in result.stderr
    assert "it is not installed" in result.stderr
    assert clean_venv.installed() == before  # not even the (intact) motion dependency


def test_a_corrupt_catalogue_is_a_clear_error(index, clean_venv, tmp_path):
    root = copy_index(index, tmp_path)
    (root / "catalogue.json").write_text('{"format": "repac-catalogue/1", "packages": {')
    result = clean_venv.run("repac", "market", "install", "wait", "--index", str(root))
    assert result.returncode == 2 and "the catalogue is corrupt (not JSON" in result.stderr
    data = json.loads((index / "catalogue.json").read_text())
    data["packages"]["repac-skills-basic"]["releases"][0]["skills"][0]["parameters"][0]["type"] = "rpm"
    (root / "catalogue.json").write_text(json.dumps(data))
    with pytest.raises(IntegrityError, match=r"repac-skills-basic 0\.1\.0\): skills\[0\]: skill 'wait': "
                                             r"parameters\.duration\.type: unknown type 'rpm'"):
        Catalogue.load(Index(root))
    result = clean_venv.run("repac", "market", "search", "wait", "--index", str(root))
    assert result.returncode == 2 and "unknown type 'rpm'" in result.stderr
    assert not any(p.startswith("repac-skills") for p in clean_venv.installed())


def test_a_server_that_does_not_answer_times_out_quickly(market_venv):
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(5)  # accepts connections, never answers
    url = f"http://127.0.0.1:{listener.getsockname()[1]}/"
    try:
        result = market_venv.run("repac", "market", "search", "wait", "--index", url, "--timeout", "1")
    finally:
        listener.close()
    assert result.returncode == 2
    assert f"{url}catalogue.json: the marketplace did not answer within 1 s" in result.stderr  # not a hang
    with socket.socket() as probe:  # nobody listens here any more
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with pytest.raises(MarketError, match="cannot reach the marketplace"):
        Catalogue.load(Index(f"http://127.0.0.1:{port}/", timeout=1))


# -- serving ---------------------------------------------------------------------------------
def _listening_address(port: int) -> str:
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        address, hex_port = local.split(":")
        if int(hex_port, 16) == port and state == "0A":  # LISTEN
            return socket.inet_ntoa(bytes.fromhex(address)[::-1])
    return "?"


def test_serve_binds_to_loopback_and_every_command_works_against_its_url(index, clean_venv):
    server = subprocess.Popen([str(clean_venv.bin / "repac"), "market", "serve", "--port", "0", "--index", str(index)],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        line = server.stdout.readline()
        url = re.search(r"at (http://127\.0\.0\.1:(\d+)/)", line)
        assert url, line
        url, port = url.group(1), int(url.group(2))
        if Path("/proc/net/tcp").exists():
            assert _listening_address(port) == "127.0.0.1"
        out = clean_venv.run("repac", "market", "search", "grip", "--index", url, check=True).stdout
        assert re.search(r"grip\s+repac-skills-motion\s+0\.1\.0\s+ok", out)
        assert "Name                 log" in clean_venv.run("repac", "market", "show", "log", "--index", url,
                                                           check=True).stdout
        clean_venv.run("repac", "market", "install", "repac-skills-basic==0.1.0", "--index", url, check=True)
        assert "repac-skills-basic==0.1.0" in clean_venv.installed()
    finally:
        server.terminate()
        server.wait(10)
        server.stdout.close()


# -- fetch-missing ---------------------------------------------------------------------------
def test_run_fetch_missing_installs_the_plans_skills_then_runs(index, clean_venv, tmp_path):
    plan = tmp_path / "hello.yaml"
    plan.write_text("steps:\n  - {id: hi, skill: log, parameters: {message: hello}}\n"
                    "  - {skill: wait, parameters: {duration: 0.01}}\n")
    refused = clean_venv.run("repac", "run", str(plan))
    assert refused.returncode == 2 and "unknown skill 'log'" in refused.stderr
    result = clean_venv.run("repac", "run", str(plan), "--fetch-missing", "--index", str(index))
    assert result.returncode == 0, result.stderr
    assert "fetching from the marketplace" in result.stdout and "log, wait" in result.stdout
    assert result.stdout.strip().splitlines()[-1].startswith("plan 'hello' done: 2 step(s)")
    again = clean_venv.run("repac", "run", str(plan), "--fetch-missing", "--index", str(index), check=True)
    assert "fetching" not in again.stdout  # nothing missing any more
    plan.write_text("steps:\n  - {skill: teleport, parameters: {}}\n")
    result = clean_venv.run("repac", "run", str(plan), "--fetch-missing", "--index", str(index))
    assert result.returncode == 2 and "skill(s) teleport are neither installed nor in the marketplace" in result.stderr


# -- skill authors ---------------------------------------------------------------------------
def test_skill_new_passes_its_own_tests_in_a_real_venv_and_publishes_as_it_is(clean_venv, tmp_path):
    clean_venv.run("repac", "skill", "new", "screw_in", "--path", str(tmp_path), check=True)
    folder = tmp_path / "repac-skills-screw-in"
    assert "pytest_plugins =" not in (folder / "tests" / "conftest.py").read_text()  # the plugin is an entry point
    clean_venv.pip("install", str(folder))
    tests = clean_venv.run("python", "-m", "pytest", "-q", "-p", "no:cacheprovider", cwd=folder)
    assert tests.returncode == 0, tests.stdout + tests.stderr
    assert "4 passed" in tests.stdout
    repo = tmp_path / "skill-repo"
    clean_venv.run("repac", "market", "publish", str(folder), "--index", str(repo), check=True)
    shown = clean_venv.run("repac", "market", "show", "screw_in", "--index", str(repo), check=True).stdout
    assert "From: repac-skills-screw-in 0.1.0" in shown and "Installed here: yes" in shown
    exists = clean_venv.run("repac", "skill", "new", "screw_in", "--path", str(tmp_path))
    assert exists.returncode == 2 and "already exists" in exists.stderr


def _author_project(root: Path) -> Path:
    (root / "mine").mkdir(parents=True)
    (root / "mine" / "__init__.py").write_text("")
    (root / "mine" / "plugin.py").write_text(textwrap.dedent("""\
        from repac_core import Param, PrimitiveSkill, SkillDescription, hookimpl

        class Mine(PrimitiveSkill):
            description = SkillDescription("mine", "my only skill", results=(Param("ok", "bool"),))
            def on_completing(self):
                self.results["ok"] = True

        @hookimpl
        def repac_register_skills(register):
            register(Mine)
        """))
    (root / "conftest.py").write_text('pytest_plugins = ["repac_core.testing"]\n')
    planning = ROOT / "domains" / "lego" / "planning"
    (root / "test_mine.py").write_text(textwrap.dedent(f"""\
        import pytest
        pytestmark = pytest.mark.repac_skills("mine.plugin")

        def test_only_my_skills(skills_manager):
            assert list(skills_manager.skills) == ["mine"]
            assert skills_manager.create("mine").run() == {{"ok": True}}

        def test_blackboard(blackboard):
            blackboard.add("brick1", "brick", pose=[0, 0, 0])
            assert list(blackboard.get("brick1")["pose"]) == [0, 0, 0]

        @pytest.mark.repac_domain(domain={str(planning / "domain.pddl")!r}, symbols={str(planning / "symbols.yaml")!r})
        def test_kb(knowledge_base):
            assert isinstance(knowledge_base.atoms, frozenset)

        def test_cell(simulated_cell):
            assert "gripper" in simulated_cell.info.capabilities
        """))
    return root


PYTEST = ("-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", "-W", "ignore::DeprecationWarning")


def test_the_pytest_plugin_gives_the_authors_skills_a_blackboard_a_kb_and_the_cell(tmp_path):
    """In this (development) environment every plugin, tarski and the cell are installed."""
    project = _author_project(tmp_path / "project")
    env = {**os.environ, "PYTHONPATH": str(project), "MUJOCO_GL": "egl"}
    result = subprocess.run([sys.executable, *PYTEST, str(project)], capture_output=True, text=True,
                            cwd=project, env=env, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "4 passed" in result.stdout, result.stdout


def test_the_pytest_plugin_skips_the_cell_and_kb_with_a_reason_when_they_are_not_installed(market_venv, tmp_path):
    project = _author_project(tmp_path / "project")
    result = market_venv.run("python", *PYTEST, str(project), cwd=project, PYTHONPATH=str(project))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "2 passed, 2 skipped" in result.stdout
    assert "simulated_cell needs the repac-cell-mujoco plugin, which is not installed" in result.stdout
    assert "the knowledge_base fixture needs tarski" in result.stdout


def test_a_missions_domain_actions_are_fetched_when_the_marketplace_has_them(index, clean_venv, tmp_path):
    domain = tmp_path / "domain.pddl"
    domain.write_text("(define (domain d) (:action pick_brick :parameters ()) (:action sweep :parameters ()))")
    script = textwrap.dedent(f"""\
        from repac_core import SkillsManager
        from repac_core.market.fetch import actions_in_domain, fetch_missing
        manager = SkillsManager(); manager.load()
        actions = actions_in_domain({str(domain)!r})
        print("FETCHED", fetch_missing(manager, actions, {str(index)!r}, say=print, only_available=True))
        fresh = SkillsManager(); fresh.load()
        print("HAS", "pick_brick" in fresh.skills, "move_linear" in fresh.skills)
        """)
    out = clean_venv.run("python", "-c", script, check=True).stdout
    assert "FETCHED ['pick_brick']" in out and "HAS True True" in out  # with its marketplace dependency


def test_mission_fetch_missing_finds_the_skills_through_the_action_table(index, clean_venv, tmp_path):
    """An action named otherwise than its skill (hyphens): the table says which skill to fetch."""
    domain = tmp_path / "domain.pddl"
    domain.write_text("(define (domain d) (:requirements :strips)\n  (:predicates (held))\n"
                      "  (:action take-brick :parameters () :precondition (and) :effect (held)))\n")
    (tmp_path / "symbols.yaml").write_text("objects: {}\npredicates: {}\n")
    (tmp_path / "mission.yaml").write_text("name: hold\ngoal: ['(held)']\n")
    config = tmp_path / "repac.toml"
    config.write_text('[application]\nname = "fetch"\nstage = 3\n\n[components.blackboard]\npath = ":memory:"\n\n'
                      '[components.knowledge_base]\ndomain = "domain.pddl"\nsymbols = "symbols.yaml"\n\n'
                      '[components.planner.actions.take-brick]\nskill = "pick_brick"\n')
    result = clean_venv.run("repac", "mission", str(tmp_path / "mission.yaml"), "--config", str(config),
                            "--plan-only", "--fetch-missing", "--index", str(index))
    assert "fetching from the marketplace" in result.stdout and ": pick_brick" in result.stdout, result.stderr
    listed = clean_venv.run("repac", "skills", "list", check=True).stdout
    assert "pick_brick" in listed and "move_linear" in listed  # with its marketplace dependency
    config.write_text(config.read_text() + "parameters = 3\n")
    result = clean_venv.run("repac", "mission", str(tmp_path / "mission.yaml"), "--config", str(config),
                            "--plan-only", "--fetch-missing", "--index", str(index))
    assert result.returncode == 2 and (f"{config}: components.planner.actions.take-brick.parameters: expected a "
                                       "table of action parameter -> skill parameter") in result.stderr

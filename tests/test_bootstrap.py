"""A robot machine set up from the marketplace alone, as the install page's "From the marketplace"
section says (docs/install.md): the core is published into a marketplace, a fresh virtual environment
made in an empty folder installs it with that page's one command (only the marketplace and a folder of the core's three
dependency wheels asked, whatever the machine's pip configuration adds), then
``repac market install`` brings a plugin and ``repac skills list`` shows its skill.

Real parts: pip builds and installs, a real venv, the real CLI.
"""

from __future__ import annotations

import contextlib
import os
import re
import shlex
import subprocess
import sys
import venv
from pathlib import Path

import pytest
from market_support import PLUGINS, Env, quiet_publish
from support import ROOT

pytestmark = pytest.mark.slow
CORE_DEPENDENCIES = ("pluggy>=1.5", "pyyaml>=6", "packaging>=23")  # as the core's pyproject.toml says


def install_page_robot_command() -> list[str]:
    """The robot machine's install command, as the install page's "From the marketplace" section writes it."""
    text = (ROOT / "docs" / "install.md").read_text(encoding="utf-8")
    section = text.split("## From the marketplace", 1)[1].split("\n## ", 1)[0]
    lines = [line for line in section.splitlines() if "--index-url SKILL_REPO_URL/simple" in line]
    assert len(lines) == 1, "the install page's From the marketplace section has one robot install command"
    return shlex.split(lines[0].split("#", 1)[0])


@contextlib.contextmanager
def marketplace_url(index: Path, served: bool):
    """The marketplace's URL: the folder's ``file://`` URL, or ``repac market serve`` of it."""
    if not served:
        yield index.as_uri()
        return
    server = subprocess.Popen([str(Path(sys.executable).parent / "repac"), "market", "serve", "--port", "0",
                               "--index", str(index)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        line = server.stdout.readline()  # the server says where it listens once it does
        found = re.search(r"at (http://127\.0\.0\.1:\d+)/", line)
        assert found, line
        yield found.group(1)
    finally:
        server.terminate()
        server.wait(10)
        server.stdout.close()


@pytest.mark.parametrize("served", [False, True], ids=["folder", "served"])
def test_the_core_comes_from_the_marketplace_then_the_plugins(tmp_path, served):
    index = tmp_path / "skill-repo"
    published = quiet_publish([ROOT, PLUGINS / "repac-skills-basic"], index, allow_reserved=True)
    assert [r.name for r in published] == ["repac", "repac-skills-basic"]
    # The connected machine's part: the core's three dependencies as wheels (pip's own configuration).
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "download", "-q", "--only-binary=:all:", "-d", str(wheels),
                    *CORE_DEPENDENCIES], check=True, capture_output=True, timeout=600)

    empty = tmp_path / "robot"
    empty.mkdir()
    robot = Env(empty / "env")
    venv.create(robot.path, with_pip=True)
    command = install_page_robot_command()
    assert command[:3] == ["python3", "-m", "pip"] and "--isolated" in command
    with marketplace_url(index, served) as url:
        command = [str(robot.bin / "python"), *(a.replace("SKILL_REPO_URL", url).replace("WHEELS", str(wheels))
                                                for a in command[1:])]
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "REPAC_INDEX")}
        result = subprocess.run(command, capture_output=True, text=True, cwd=empty, env=env, timeout=600)
        assert result.returncode == 0, result.stdout + result.stderr
        shown = robot.run("python", "-m", "pip", "show", "repac", cwd=empty, check=True).stdout
        assert re.search(r"^Version: 0\.1\.0$", shown, re.M)

        robot.run("repac", "market", "install", "repac-skills-basic", "--index", url, cwd=empty, check=True)
        listed = robot.run("repac", "skills", "list", cwd=empty, check=True).stdout
        assert re.search(r"^skill +wait +repac-skills-basic +0\.1\.0 +loaded", listed, re.M), listed
        # the package's README, published with it, is what `market show` prints
        page = robot.run("repac", "market", "show", "repac-skills-basic", "--index", url, cwd=empty,
                         check=True).stdout
    assert "README of repac-skills-basic:" in page
    assert "It is also the smallest complete plugin to copy" in page

"""Shared fixtures: a real virtual environment with real pip-installed plugins."""

from __future__ import annotations

import os
import subprocess
import venv
from pathlib import Path

import pytest
from support import ROOT

BROKEN = sorted((ROOT / "tests" / "plugins").iterdir())


class Venv:
    """A virtual environment and a way to run its commands."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.bin = path / ("Scripts" if os.name == "nt" else "bin")
        self.python = self.bin / "python"

    def run(self, *args: str, disable: str = "", cwd: Path | None = None,
            check: bool = False) -> subprocess.CompletedProcess:
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
        env["REPAC_DISABLE_PLUGINS"] = disable
        command = [str(self.bin / args[0]), *args[1:]]
        result = subprocess.run(command, capture_output=True, text=True, env=env, cwd=cwd, timeout=600)
        if check and result.returncode != 0:
            raise AssertionError(f"{' '.join(command)} failed ({result.returncode}):\n{result.stdout}\n{result.stderr}")
        return result

    def pip(self, *args: str) -> None:
        self.run("python", "-m", "pip", "--disable-pip-version-check", "-q", *args, check=True)


@pytest.fixture(scope="session")
def plugin_venv(tmp_path_factory) -> Venv:
    """repac, repac-skills-basic and the broken test plugins, installed with pip."""
    env = Venv(tmp_path_factory.mktemp("venv") / "env")
    venv.create(env.path, with_pip=True)
    env.pip("install", "setuptools>=77", "wheel", "pluggy>=1.5", "pyyaml>=6", "packaging>=23")
    env.pip("install", "--no-build-isolation", "--no-deps", str(ROOT), str(ROOT / "plugins" / "repac-skills-basic"),
            *map(str, BROKEN))
    return env

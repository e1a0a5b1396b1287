"""Helpers shared by the marketplace tests: a real venv with the core, real skill packages
built by pip, a real index published by the CLI.

The session venv and index are built once per test session (cached on the session's
temporary folder), whichever test module asks first.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import os
import shutil
import subprocess
import textwrap
import venv
from pathlib import Path

from support import ROOT

from repac_core.market.index import Index
from repac_core.market.publish import publish

PLUGINS = ROOT / "plugins"
#: The test's own small packages build with this environment's setuptools when it has one
#: (about 1 s instead of 4 s a build); the real plugins always build in isolation.
ISOLATION = importlib.util.find_spec("setuptools") is None


def quiet_publish(paths, root: Path, **options) -> list:
    return publish(paths, Index(root), say=lambda _: None, isolation=ISOLATION, **options)


class Env:
    """A virtual environment and a way to run its commands (REPAC_INDEX unset)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.bin = path / ("Scripts" if os.name == "nt" else "bin")

    def run(self, *args: str, cwd: Path | None = None, check: bool = False, timeout: float = 600,
            **env_extra: str) -> subprocess.CompletedProcess:
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "REPAC_INDEX")}
        env.update(env_extra)
        command = [str(self.bin / args[0]), *args[1:]]
        result = subprocess.run(command, capture_output=True, text=True, env=env, cwd=cwd, timeout=timeout)
        if check and result.returncode != 0:
            raise AssertionError(f"{' '.join(command)} failed ({result.returncode}):\n{result.stdout}\n{result.stderr}")
        return result

    def pip(self, *args: str, **env_extra: str) -> subprocess.CompletedProcess:
        return self.run("python", "-m", "pip", "--disable-pip-version-check", "-q", *args, check=True, **env_extra)

    def installed(self) -> set[str]:
        out = self.run("python", "-m", "pip", "--disable-pip-version-check", "list", "--format=json", check=True)
        return {f"{p['name'].lower().replace('_', '-')}=={p['version']}" for p in json.loads(out.stdout)}


@functools.cache
def session_venv(base: Path) -> Env:
    """The core (repac, not editable) and pytest; no skill package."""
    env = Env(base / "market-venv" / "env")
    venv.create(env.path, with_pip=True)
    env.pip("install", "setuptools>=77", "wheel", "pluggy>=1.5", "pyyaml>=6", "packaging>=23", "pytest>=8")
    env.pip("install", "--no-build-isolation", "--no-deps", str(ROOT))
    return env


def cleaning(env: Env):
    """Yield ``env``; whatever the test installed is uninstalled afterwards."""
    before = env.installed()
    yield env
    added = sorted(p.split("==")[0] for p in env.installed() - before)
    if added:
        env.pip("uninstall", "-y", *added)


def snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and p.name != ".lock"}


def make_package(root: Path, name: str, version: str = "0.1.0", skills: str = "", hooks: str = "",
                 deps: tuple[str, ...] = ("repac>=0.1,<1",), pyproject_extra: str = "") -> Path:
    """A skill package on disk: ``skills`` is the body of its skills module (classes), the
    plugin registers every PrimitiveSkill subclass in it."""
    package = name.replace("-", "_")
    folder = root / name
    (folder / package).mkdir(parents=True)
    dependencies = ", ".join(f'"{d}"' for d in deps)
    (folder / "pyproject.toml").write_text(textwrap.dedent(f"""\
        [build-system]
        requires = ["setuptools>=61"]
        build-backend = "setuptools.build_meta"

        [project]
        name = "{name}"
        version = "{version}"
        description = "test package {name}"
        requires-python = ">=3.11"
        dependencies = [{dependencies}]

        [project.entry-points.repac]
        {package} = "{package}.plugin"

        [tool.setuptools.packages.find]
        include = ["{package}*"]
        """) + pyproject_extra)
    (folder / package / "__init__.py").write_text("")
    (folder / package / "skills.py").write_text(
        "from repac_core import Param, PrimitiveSkill, SkillDescription\n\n" + textwrap.dedent(skills))
    (folder / package / "plugin.py").write_text(textwrap.dedent("""\
        from repac_core import PrimitiveSkill, hookimpl
        from . import skills

        @hookimpl
        def repac_register_skills(register):
            for value in vars(skills).values():
                if isinstance(value, type) and issubclass(value, PrimitiveSkill) and value is not PrimitiveSkill:
                    register(value)
        """) + textwrap.dedent(hooks))
    return folder


def skill_class(name: str, *, param_type: str = "float", capabilities: str = "") -> str:
    caps = f", capabilities=frozenset({{{capabilities!r}}})" if capabilities else ""
    return f"""
        class {name.capitalize()}(PrimitiveSkill):
            description = SkillDescription("{name}", "test skill {name}",
                                           parameters=(Param("speed", "{param_type}", default=None),){caps})
        """


@functools.cache
def session_index(base: Path, market_venv: Env) -> Path:
    """A marketplace with repac-skills-basic, -motion and -lego, published for real by the CLI
    (built with the venv's setuptools: the plugins need setuptools>=77)."""
    root = base / "market" / "skill-repo"
    result = market_venv.run("repac", "market", "publish", "--no-build-isolation", "--index", str(root),
                             *(str(PLUGINS / n) for n in ("repac-skills-basic", "repac-skills-motion",
                                                           "repac-skills-lego")), check=True)
    assert "[3/3] repac-skills-lego 0.1.0: pick_brick, place_brick, assemble_brick, assign_target" in result.stdout
    assert "3 package(s) published to" in result.stdout
    return root


def copy_index(index: Path, tmp_path: Path) -> Path:
    target = tmp_path / "skill-repo"
    shutil.copytree(index, target)
    return target



"""``repac skill new``: the generated package's tests pass from wherever pytest is started.

For real: the package is written by the CLI, pip-installed into a fresh virtual
environment with the core (which registers the pytest plugin), and pytest runs
from the package folder, from its tests/ folder, and from a repository folder
above it (with and without naming the package), where a ``pytest_plugins`` line
in tests/conftest.py made pytest refuse to run.
"""

from __future__ import annotations

import os
import subprocess
import venv
from pathlib import Path

import pytest
from support import ROOT


@pytest.fixture(scope="module")
def skill_venv(tmp_path_factory) -> tuple[Path, Path]:
    """A venv with the core (not editable), pytest, and the package made by ``repac skill new``."""
    root = tmp_path_factory.mktemp("scaffold")
    env = root / "env"
    venv.create(env, with_pip=True)
    pip = [str(env / "bin" / "python"), "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "install", "setuptools>=77", "wheel", "pluggy>=1.5", "pyyaml>=6", "packaging>=23",
                    "pytest>=8"], check=True, capture_output=True, timeout=600)
    subprocess.run([*pip, "install", "--no-build-isolation", "--no-deps", str(ROOT)], check=True,
                   capture_output=True, timeout=600)
    repository = root / "my-robot-repo"
    repository.mkdir()
    subprocess.run([str(env / "bin" / "repac"), "skill", "new", "screw_in", "--path", str(repository)],
                   check=True, capture_output=True, timeout=120)
    subprocess.run([*pip, "install", "--no-build-isolation", "--no-deps", str(repository / "repac-skills-screw-in")],
                   check=True, capture_output=True, timeout=600)
    return env, repository


def _pytest(env: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    clean = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run([str(env / "bin" / "python"), "-m", "pytest", "-q", "-p", "no:cacheprovider", *args],
                          capture_output=True, text=True, cwd=cwd, env=clean, timeout=600)


def test_the_conftest_has_no_pytest_plugins_line(skill_venv):
    _, repository = skill_venv
    conftest = (repository / "repac-skills-screw-in" / "tests" / "conftest.py").read_text()
    assert "pytest_plugins =" not in conftest


@pytest.mark.parametrize(("where", "args"), [
    ("repac-skills-screw-in", ()),                    # the package's own root (its pyproject.toml)
    ("repac-skills-screw-in/tests", ()),              # the tests folder
    (".", ()),                                        # the repository above it: collects everything
    (".", ("repac-skills-screw-in",)),                # the repository, naming the package
    ("..", ("my-robot-repo/repac-skills-screw-in/tests/test_screw_in.py",)),  # a parent, naming the file
])
def test_the_generated_tests_pass_from(skill_venv, where, args):
    env, repository = skill_venv
    result = _pytest(env, (repository / where).resolve(), *args)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "4 passed" in result.stdout, result.stdout

"""Test, notebook, docs, lint, benchmark, demo and publish sessions for repac (``nox -l`` lists them)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import nox

nox.options.sessions = ["tests"]
nox.options.default_venv_backend = "venv"
nox.options.reuse_existing_virtualenvs = False

ROOT = Path(__file__).parent
PYPROJECT = nox.project.load_toml("pyproject.toml")
PLUGINS = sorted(p for p in (ROOT / "plugins").iterdir() if (p / "pyproject.toml").exists())


def install_repac(session: nox.Session, *groups: str) -> None:
    """The core and every plugin in plugins/, editable, plus the named dependency groups.

    One pip call for all of them, so that plugins depending on each other (the LEGO
    skills on the motion skills) are found here and never looked up on an index.
    """
    editables = [arg for plugin in PLUGINS for arg in ("-e", str(plugin.relative_to(ROOT)))]
    extras = [req for group in groups for req in nox.project.dependency_groups(PYPROJECT, group)]
    session.install("-e", ".", *editables, *extras)


def ensure_chromium(session: nox.Session) -> None:
    """The browser test drives Debian's Chromium, never a downloaded browser: install it as root."""
    if shutil.which("chromium") is None and hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("apt-get"):
        session.run("apt-get", "update", "-qq", external=True)
        session.run("apt-get", "install", "-y", "-qq", "chromium", external=True)
    elif shutil.which("chromium") is None:
        session.warn("no chromium here (apt-get install -y chromium): the browser test will be skipped")


@nox.session
def tests(session: nox.Session) -> None:
    """Lint (ruff, mypy), then run the test suite of the core and of every plugin."""
    ensure_chromium(session)
    install_repac(session, "test", "docs", "lint")  # tests/test_docs.py builds the site and runs its examples
    if not session.posargs:  # the whole run (the README's test command, .ci/run) lints first
        _lint(session)
    paths = ["tests", *(str((p / "tests").relative_to(ROOT)) for p in PLUGINS if (p / "tests").is_dir())]
    session.run("pytest", *(session.posargs or paths), env={"MUJOCO_GL": "egl"})


@nox.session(default=False)
def notebooks(session: nox.Session) -> None:
    """Execute every notebook headless on the simulated cell and drive one in Chromium."""
    ensure_chromium(session)
    install_repac(session, "test")
    session.run("pytest", "plugins/repac-dashboard/tests", *session.posargs, env={"MUJOCO_GL": "egl"})


@nox.session(default=False)
def docs(session: nox.Session) -> None:
    """Build the documentation site into site/ (offline, --strict); posargs go to mkdocs build."""
    install_repac(session, "docs")
    session.run("mkdocs", "build", "--strict", *session.posargs, env={"MUJOCO_GL": "egl", "NO_MKDOCS_2_WARNING": "1"})


@nox.session(default=False)
def lint(session: nox.Session) -> None:
    """Check the code with ruff and the core's types with mypy (its settings: [tool.mypy])."""
    install_repac(session, "lint")  # mypy reads the core's dependencies (pluggy, packaging, yaml stubs)
    _lint(session, *session.posargs)


def _lint(session: nox.Session, *paths: str) -> None:
    session.run("ruff", "check", *(paths or ["."]))
    session.run("mypy", "repac_core")


@nox.session(default=False)
def bench(session: nox.Session) -> None:
    """Run every benchmark in bench/ (each prints its figure, baseline and ratio)."""
    install_repac(session, "test")
    for script in session.posargs or sorted(str(p.relative_to(ROOT)) for p in (ROOT / "bench").glob("bench_*.py")):
        session.run("python", script, env={"MUJOCO_GL": "egl"})


@nox.session(default=False)
def demo(session: nox.Session) -> None:
    """The path users follow: publish the plugins to skill-repo/, install the two applications from
    there into a fresh robot environment, and run `repac demo` of each on the simulated cell (posargs go
    to the LEGO one)."""
    tmp = Path(session.create_tmp())
    index = tmp / "skill-repo"  # published afresh, so the demo never installs a stale wheel
    shutil.rmtree(index, ignore_errors=True)
    _publish_plugins(session, "--index", str(index))
    robot = tmp / "robot-env"
    session.run("python", "-m", "venv", "--clear", str(robot))
    python, repac = str(robot / "bin" / "python"), str(robot / "bin" / "repac")
    session.run(python, "-m", "pip", "install", "-q", ".", external=True)
    session.run(repac, "market", "install", *DEMO_PACKAGES, "--index", str(index), external=True)
    session.run(repac, "skills", "list", "--strict", external=True)
    for app in DEMO_APPS:  # posargs go to the LEGO demo (the default application)
        extra = session.posargs if app == "lego" else ()
        session.run(repac, "demo", "--app", app, *extra, env={"MUJOCO_GL": "egl"}, external=True)


#: What the demo's robot installs from the marketplace: the two applications (the cell, the skills
#: and the planners they declare come along as their marketplace dependencies).
DEMO_PACKAGES = ("repac-app-lego", "repac-app-sorting")
#: The applications ``nox -s demo`` runs, in order, on the same simulated cell.
DEMO_APPS = ("lego", "sorting")


@nox.session(default=False)
def publish(session: nox.Session) -> None:
    """Publish every package in plugins/ into skill-repo/."""
    _publish_plugins(session, *session.posargs)


def _publish_plugins(session: nox.Session, *extra: str) -> None:
    """Every plugin with a ``repac`` entry point, into skill-repo/ (or the ``--index`` in ``extra``)."""
    packages = []
    for plugin in PLUGINS:  # a package with no repac entry point (a notebook helper) is no marketplace item
        if nox.project.load_toml(plugin / "pyproject.toml").get("project", {}).get("entry-points", {}).get("repac"):
            packages.append(str(plugin.relative_to(ROOT)))
        else:
            session.log(f"skipping {plugin.relative_to(ROOT)}: it has no entry point in the 'repac' group")
    install_repac(session)  # publishing loads each wheel's entry points: their dependencies must import
    index = ["--index", "skill-repo"] if "--index" not in extra else []
    session.run("repac", "market", "publish", "--allow-no-skills", "--skip-existing", *index,
                *packages, *extra, env={"MUJOCO_GL": "egl"})

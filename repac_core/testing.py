"""The pytest plugin for skill authors: registered by the ``repac`` distribution (``pytest11``).

Installing repac makes pytest load this plugin in every run (its name is
``repac_core.testing``: ``-p no:repac_core.testing`` leaves it out). It only adds
fixtures, markers and ini options: nothing is autouse, so a test run that asks
for none of the fixtures below runs exactly as without it. An old
``pytest_plugins = ["repac_core.testing"]`` in a root ``conftest.py`` is harmless
(pytest finds the plugin already registered under that name); in a non-root
``conftest.py`` pytest refuses it, so do not write it there.

Fixtures:

``skills_manager``
    a loaded :class:`~repac_core.SkillsManager` holding the built-ins and only *your*
    skills (no other installed plugin). Say which, the first that applies wins:
    ``@pytest.mark.repac_skills("my_skills.plugin", ...)`` (modules or dotted names),
    ``@pytest.mark.repac_skills(distribution="my-skills")`` (that distribution's
    ``repac`` entry points), the ini options ``repac_plugins`` / ``repac_distribution``,
    or your own ``repac_plugins`` fixture in ``conftest.py``. It fails the test with
    the load report when one of your skills does not load.
``skill_context``
    a context whose skills create their children through ``skills_manager``.
``blackboard``
    an empty in-memory skills blackboard, closed after the test.
``knowledge_base``
    a symbolic KB over ``blackboard``, on your PDDL domain and symbol map:
    ``@pytest.mark.repac_domain(domain="domain.pddl", symbols="symbols.yaml")`` or the
    ini options ``repac_domain`` / ``repac_symbols`` (paths relative to the rootdir).
    Skipped when tarski (stage 3) is not installed.
``simulated_cell``
    the robot ``mujoco_cell`` of the ``repac-cell-mujoco`` plugin, configured by
    ``@pytest.mark.repac_cell(**config)``, closed after the test; skipped with the
    reason when that plugin is not installed.
"""

from __future__ import annotations

import importlib
import importlib.metadata as metadata
import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:  # the plugin loads in every pytest run: the core is imported when a fixture is used
    from .manager import SkillsManager

CELL_DISTRIBUTION = "repac-cell-mujoco"
CELL_ROBOT = "mujoco_cell"


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addini("repac_plugins", "modules with your repac hooks (skills_manager fixture)", type="linelist",
                  default=[])
    parser.addini("repac_distribution", "a distribution whose repac entry points skills_manager loads", default="")
    parser.addini("repac_domain", "PDDL domain file for the knowledge_base fixture", default="")
    parser.addini("repac_symbols", "symbol map (YAML) for the knowledge_base fixture", default="")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "repac_skills(*modules, distribution=None): the plugins skills_manager loads")
    config.addinivalue_line("markers", "repac_domain(domain, symbols): the files knowledge_base is built on")
    config.addinivalue_line("markers", "repac_cell(**config): the configuration of the simulated_cell robot")


def _import(item: Any) -> Any:
    if not isinstance(item, str):
        return item
    try:
        return importlib.import_module(item)
    except ImportError as error:
        raise pytest.UsageError(f"repac_core.testing: cannot import the plugin module {item!r}: {error}") from error


def _distribution_plugins(name: str) -> list[Any]:
    wanted = name.lower().replace("_", "-")
    found = [ep for ep in metadata.entry_points(group="repac")
             if ep.dist is not None and ep.dist.name.lower().replace("_", "-") == wanted]
    if not found:
        raise pytest.UsageError(f"repac_core.testing: distribution {name!r} is not installed or has no "
                                "'repac' entry points (pip install -e . first)")
    return [ep.load() for ep in found]


@pytest.fixture
def repac_plugins(request: pytest.FixtureRequest) -> list[Any]:
    """The plugin modules ``skills_manager`` loads; override it in conftest.py to choose them yourself."""
    marker = request.node.get_closest_marker("repac_skills")
    if marker is not None:
        plugins = [_import(m) for m in marker.args]
        if marker.kwargs.get("distribution"):
            plugins += _distribution_plugins(marker.kwargs["distribution"])
        if plugins:
            return plugins
    ini = request.config.getini("repac_plugins")
    if ini:
        return [_import(m) for m in ini]
    distribution = request.config.getini("repac_distribution")
    if distribution:
        return _distribution_plugins(distribution)
    raise pytest.UsageError(
        "repac_core.testing: say which skills skills_manager holds: @pytest.mark.repac_skills('my_pkg.plugin'), "
        "@pytest.mark.repac_skills(distribution='my-skills'), repac_plugins = my_pkg.plugin in the ini "
        "options, or a repac_plugins fixture in conftest.py")


@pytest.fixture
def skills_manager(repac_plugins: list[Any]) -> SkillsManager:
    """A skills manager holding the built-ins and only the author's skills."""
    from .manager import SkillsManager

    manager = SkillsManager(repac_plugins, installed=False)
    report = manager.load()
    if report.failures:
        rows = "\n".join(f"  {r.kind} {r.name}: {r.reason}" for r in report.failures)
        pytest.fail(f"your plugin(s) did not load cleanly:\n{rows}", pytrace=False)
    return manager


@pytest.fixture
def skill_context(skills_manager: SkillsManager) -> Any:
    """A skill context (no robot) whose composite skills find their children in ``skills_manager``."""
    return skills_manager.context()


@pytest.fixture
def blackboard() -> Iterator[Any]:
    """An empty in-memory skills blackboard."""
    from .blackboard import Blackboard  # stage 2: imported only by tests that ask for it

    board = Blackboard()
    yield board
    board.close()


def _domain_files(request: pytest.FixtureRequest) -> tuple[str, str]:
    marker = request.node.get_closest_marker("repac_domain")
    values = dict(marker.kwargs) if marker else {}
    if marker and marker.args:
        values.update(zip(("domain", "symbols"), marker.args))
    root = Path(str(request.config.rootpath))
    files = []
    for key in ("domain", "symbols"):
        value = values.get(key) or request.config.getini(f"repac_{key}")
        if not value:
            raise pytest.UsageError(f"repac_core.testing: the knowledge_base fixture needs a {key} file: "
                                    f"@pytest.mark.repac_domain(domain=..., symbols=...) or repac_{key} in the ini options")
        files.append(str(root / value) if not Path(value).is_absolute() else str(value))
    return files[0], files[1]


@pytest.fixture
def knowledge_base(request: pytest.FixtureRequest, blackboard: Any) -> Iterator[Any]:
    """A symbolic KB over ``blackboard`` on the author's domain and symbol map (stage 3)."""
    pytest.importorskip("tarski", reason="the knowledge_base fixture needs tarski (stage 3: pip install tarski)")
    from .kb import make_knowledge_base

    domain, symbols = _domain_files(request)
    kb = make_knowledge_base({"domain": domain, "symbols": symbols}, blackboard)
    yield kb
    kb.close()


def _cell_plugins() -> list[Any]:
    return [ep.load() for ep in metadata.entry_points(group="repac")
            if ep.dist is not None and ep.dist.name.lower().replace("_", "-") == CELL_DISTRIBUTION]


@pytest.fixture
def simulated_cell(request: pytest.FixtureRequest) -> Iterator[Any]:
    """The simulated LEGO cell as a repac robot; skipped when repac-cell-mujoco is not installed."""
    plugins = _cell_plugins()
    if not plugins:
        pytest.skip(f"simulated_cell needs the {CELL_DISTRIBUTION} plugin, which is not installed "
                    f"(pip install {CELL_DISTRIBUTION}, or repac market install {CELL_DISTRIBUTION})")
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering for the camera
    from .manager import SkillsManager

    manager = SkillsManager(plugins, installed=False)
    manager.load()
    marker = request.node.get_closest_marker("repac_cell")
    robot = manager.make_robot(CELL_ROBOT, dict(marker.kwargs) if marker else {})
    yield robot
    close = getattr(robot, "close", None)
    if callable(close):
        close()

"""The arrows between distributions (shared/DESIGN.md, "Kinds of plugin distribution"), read off the code.

Every module of the core and of each plugin in plugins/ is parsed (ast, nothing
imported); every import, lazy ones inside functions included, must come from the
standard library, the distribution itself, or a distribution its pyproject.toml
declares (a dependency or an extra). The imports between our own distributions
must form no cycle, and follow the kinds: the core imports no plugin, a skills
package no robot and no application, a robot no skills package and no application.
"""

from __future__ import annotations

import ast
import importlib.metadata as metadata
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from support import ROOT

PLUGINS = sorted(p for p in (ROOT / "plugins").iterdir() if (p / "pyproject.toml").is_file())


@dataclass
class Distribution:
    name: str
    folder: Path
    packages: list[Path]
    declared: set[str]
    imports: dict[str, set[str]] = field(default_factory=dict)  # top-level module -> files importing it

    @property
    def kind(self) -> str:
        for prefix, kind in (("repac-skills-", "skills"), ("repac-cell-", "robot"), ("repac-robot-", "robot"),
                             ("repac-app-", "application"), ("repac-planners", "planner"),
                             ("repac-dashboard", "face")):
            if self.name.startswith(prefix):
                return kind
        return "core" if self.name == "repac" else "other"


def _distribution(folder: Path) -> Distribution:
    project = tomllib.loads((folder / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    requirements = list(project.get("dependencies", []))
    for extra in project.get("optional-dependencies", {}).values():
        requirements += extra
    declared = {canonicalize_name(Requirement(r).name) for r in requirements}
    skip = {"tests", "bench", "build", ".venv", "plugins", "notebooks", "skill-repo", "domains"}
    packages = [p for p in sorted(folder.iterdir())
                if p.is_dir() and p.name not in skip and (p / "__init__.py").is_file()]
    dist = Distribution(canonicalize_name(project["name"]), folder, packages, declared)
    for package in packages:
        for path in sorted(package.rglob("*.py")):
            for module in _imported(path):
                dist.imports.setdefault(module, set()).add(str(path.relative_to(ROOT) if ROOT in path.parents else path))
    return dist


def _imported(path: Path) -> set[str]:
    """Top-level names of every absolute import in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found - {"__future__"}


@pytest.fixture(scope="module")
def distributions() -> dict[str, Distribution]:
    found = [_distribution(ROOT), *(_distribution(p) for p in PLUGINS)]
    return {d.name: d for d in found}


def _owners(distributions: dict[str, Distribution]) -> dict[str, set[str]]:
    """Top-level module -> the distributions providing it: ours from the source tree, the rest
    from what is installed (a module can come from several, e.g. ``mujoco``)."""
    owners = {m: {canonicalize_name(n) for n in d} for m, d in metadata.packages_distributions().items()}
    for dist in metadata.distributions():  # extension modules at the top level (ruckig's one .so file),
        for file in dist.files or ():      # which packages_distributions() names with their ABI suffix
            if len(file.parts) == 1 and file.name.endswith((".so", ".pyd")):
                owners.setdefault(file.name.split(".", 1)[0], set()).add(canonicalize_name(dist.metadata["Name"]))
    owners.update({p.name: {d.name} for d in distributions.values() for p in d.packages})
    return owners


def test_every_import_is_declared_in_the_importers_pyproject(distributions) -> None:
    owners = _owners(distributions)
    problems = []
    for dist in distributions.values():
        for module, files in sorted(dist.imports.items()):
            if module in sys.stdlib_module_names:
                continue
            owner = owners.get(module)
            if not owner:
                problems.append(f"{dist.name}: imports {module!r}, which no installed distribution provides "
                                f"({', '.join(sorted(files))})")
            elif not owner & (dist.declared | {dist.name}):
                problems.append(f"{dist.name}: imports {module!r} of {' or '.join(sorted(owner))}, which "
                                f"{(dist.folder / 'pyproject.toml').relative_to(ROOT)} does not declare "
                                f"({', '.join(sorted(files))})")
    assert not problems, "\n".join(problems)


def _graph(distributions: dict[str, Distribution]) -> dict[str, set[str]]:
    owners = _owners(distributions)
    return {d.name: {o for m in d.imports for o in owners.get(m, ()) if o in distributions and o != d.name}
            for d in distributions.values()}


def test_no_cycle_between_distributions(distributions) -> None:
    graph = _graph(distributions)
    state: dict[str, str] = {}

    def visit(name: str, path: list[str]) -> list[str] | None:
        state[name] = "open"
        for nxt in sorted(graph[name]):
            if state.get(nxt) == "open":
                return [*path[path.index(nxt):], nxt] if nxt in path else [*path, nxt]
            if nxt not in state and (cycle := visit(nxt, [*path, nxt])):
                return cycle
        state[name] = "closed"
        return None

    for name in sorted(graph):
        if name not in state and (cycle := visit(name, [name])):
            pytest.fail("a cycle between distributions: " + " -> ".join(cycle))


#: What a kind of distribution must never import (DESIGN.md: arrows point one way only).
FORBIDDEN = {"core": {"skills", "robot", "application", "planner", "face", "other"},
             "skills": {"robot", "application", "face"},
             "robot": {"skills", "application", "face"},
             "planner": {"skills", "robot", "application", "face"},
             "application": {"face"}}


def test_imports_follow_the_kinds_of_distribution(distributions) -> None:
    graph = _graph(distributions)
    problems = [f"{name} ({distributions[name].kind}) imports {other} ({distributions[other].kind})"
                for name, targets in sorted(graph.items()) for other in sorted(targets)
                if distributions[other].kind in FORBIDDEN.get(distributions[name].kind, set())]
    assert not problems, "\n".join(problems)


def test_the_check_sees_an_undeclared_import_of_a_robot(tmp_path, distributions) -> None:
    """The tests above can fail: a lazy import of a robot by a skills package is seen."""
    folder = tmp_path / "repac-skills-bad"
    (folder / "bad").mkdir(parents=True)
    (folder / "pyproject.toml").write_text('[project]\nname = "repac-skills-bad"\nversion = "0"\n'
                                           'dependencies = ["repac"]\n')
    (folder / "bad" / "__init__.py").write_text("def f():\n    from repac_cell_mujoco import layout\n")
    bad = _distribution(folder)
    assert bad.imports == {"repac_cell_mujoco": {str(folder / "bad" / "__init__.py")}}
    assert "repac-cell-mujoco" not in bad.declared and bad.kind == "skills"
    graph = _graph({**distributions, bad.name: bad})
    assert "repac-cell-mujoco" in graph[bad.name]

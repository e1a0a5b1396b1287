"""The documentation site: it builds offline with ``--strict``, and every example on it runs.

Each page is one test: its code blocks run top to bottom, as a reader follows it, in
a fresh working folder with its own virtual environment for shell commands:

- ```` ```python ```` blocks run in one namespace per page (Sybil's evaluator), with
  the working folder as the current directory and on ``sys.path``;
- a block with ``title="PATH"`` (any language) is a file the reader writes: it is
  written to PATH in the working folder, not run;
- ```` ```console ```` blocks run each ``$ command`` with bash and compare what it
  prints with the lines below it (``...`` matches anything, as in doctest); a command
  may fail only when the expected output says ``error`` or ``failed``;
- a ```` ```text ```` block is what the Python block before it prints: it is compared
  with what that block printed (``...`` matches anything);
- a hidden block (``<!-- invisible-code-block: python ... -->``) runs like a Python block;
  what it appends to ``__page__.cleanups`` runs when the page ends, passed or failed (a
  server the page started is stopped);
- a ```` ```sh ```` block holds commands the suite cannot run inside itself (a nox
  session, a server that runs until stopped, the minutes-long demo): each of its lines
  must start with one of :data:`NOT_RUN`, where the reason is written down.

The shell commands run in a virtual environment made for the page whose
site-packages extend this one's (a ``.pth`` file), so that ``pip install -e .`` in a
tutorial installs into that environment only and never into the test run's. pip gets
``PIP_NO_INDEX=1`` and ``PIP_NO_BUILD_ISOLATION=0`` there: the page's packages need
nothing that is not installed already.
"""

from __future__ import annotations

import contextlib
import doctest
import io
import os
import re
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_hooks" not in p.parts)

sybil = pytest.importorskip("sybil", reason="the docs group is not installed (pip install sybil)")
from sybil import Example  # noqa: E402
from sybil.evaluators.python import PythonEvaluator  # noqa: E402
from sybil.parsers.abstract import AbstractCodeBlockParser  # noqa: E402
from sybil.parsers.markdown.lexers import DirectiveInHTMLCommentLexer, RawFencedCodeBlockLexer  # noqa: E402

PYTHON = PythonEvaluator()
#: Commands shown in ``sh`` blocks and never run here, and why.
NOT_RUN = {
    "python3 -m pip install nox && nox -s": "a nox session: `tests` is this suite, the others run for minutes",
    "nox -s": "a nox session: `tests` is this suite, the others run for minutes",
    "mkdocs serve": "a server that runs until stopped (the build is tested below)",
    "repac market serve": "a server that runs until stopped (tests/test_market.py serves one)",
    "repac domain generate --name lego --config domains/": "the checkout's own files: tests/test_domain_tools.py "
                                                         "generates the LEGO domain and diffs it",
    "repac domain diff lego.pddl domains/": "the checkout's own files: tests/test_domain_tools.py diffs them",
    "repac skills reuse lego=domains/lego/": "the checkout's own files, from its root (the figure is Fig. 6 of "
                                           "the paper across the two applications)",
    "MUJOCO_GL=egl python serve_cell.py": "a served cell runs until Ctrl-C: the hidden block after it starts it "
                                          "as a subprocess, and the page stops it with Ctrl-C at its end",
    "repac remote cell1 status --follow": "follows until Ctrl-C: the hidden block after it runs it in a "
                                          "subprocess and checks what it printed",
    "MUJOCO_GL=egl repac demo": "the demo runs for minutes; nox -s demo and the cell plugin's tests run it",
    "MUJOCO_GL=egl jupyter lab": "a server; nox -s notebooks executes every notebook",
    "MUJOCO_GL=egl python -m pytest": "the test suite itself",
    "MUJOCO_GL=egl python bench/": "a benchmark: nox -s bench runs them, and they take minutes",
    "python3 -m venv": "the install page's commands need the package index; nox installs with the same pip call",
    ".venv/bin/python -m pip install": "the install page's commands need the package index; nox installs with the "
                                       "same pip call, and test_the_install_page_names_every_plugin checks the list",
    "MUJOCO_GL=egl .venv/bin/": "runs what the lines before installed",
    ".venv/bin/ruff check": "the lint, which nox -s tests runs first (and this suite's ruff check, CI)",
    "python3 -m pip install --isolated": "a robot's install from a marketplace: tests/test_bootstrap.py runs it",
    "python3 -m pip download": "needs the package index: tests/test_bootstrap.py makes the same wheel folder",
    "repac market install repac-app-lego --index SKILL_REPO_URL": "the robot's next step: "
                                                                   "tests/test_bootstrap.py runs it",
}
INFO = re.compile(r'(?P<language>[\w-]+)(?:[ \t]+title="(?P<title>[^"]+)")?[^\n]*$\n', re.MULTILINE)
CHECKER = doctest.OutputChecker()
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


class Page:
    """The working folder and the shell environment of one page."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.root = folder
        self.env_path: Path | None = None
        self.printed: str | None = None  # by the last Python block, for the text block after it
        self.cleanups: list = []  # a page's hidden blocks add what must end with it (a server it started)

    def cd(self, where: str) -> None:
        """``$ cd DIR`` changes the folder of the later commands and Python blocks, as in a shell."""
        self.folder = (self.folder / where).resolve()
        os.chdir(self.folder)
        sys.path.insert(0, str(self.folder))

    def close(self) -> None:
        """Undo the page: its cleanups (last first, whether it passed or failed), its sys.path entries."""
        while self.cleanups:
            self.cleanups.pop()()
        for entry in list(sys.path):
            if entry.startswith(str(self.root)):
                sys.path.remove(entry)

    def shell_env(self) -> dict[str, str]:
        if self.env_path is None:
            self.env_path = _page_venv(self.root.parent / "venv")
        env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "PIP_", "VIRTUAL_ENV"))}
        env.update(PATH=f"{self.env_path / 'bin'}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=str(self.env_path),
                   PIP_NO_INDEX="1", PIP_NO_BUILD_ISOLATION="0", PIP_DISABLE_PIP_VERSION_CHECK="1",
                   MUJOCO_GL="egl", COLUMNS="80", PYTHONDONTWRITEBYTECODE="1")
        env.pop("PYTHONPATH", None)
        return env


def _page_venv(path: Path) -> Path:
    """A venv extending this interpreter's site-packages, with ``repac`` and ``pytest`` commands."""
    venv.create(path, with_pip=False, symlinks=True)
    inner = Path(sysconfig.get_path("purelib", vars={"base": str(path), "platbase": str(path)}))
    outer = sysconfig.get_path("purelib")
    (inner / "_repac_docs_outer.pth").write_text(f"import site; site.addsitedir({outer!r})\n")
    python = path / "bin" / "python"
    for command, module in (("repac", "repac_core.cli:main"), ("pytest", "pytest:main")):
        name, func = module.split(":")
        script = path / "bin" / command
        script.write_text(f"#!{python}\nimport sys\nfrom {name} import {func}\nsys.exit({func}())\n")
        script.chmod(0o755)
    return path


def _write_file(example: Example) -> None:
    target = example.namespace["__page__"].folder / example.region.lexemes["title"]
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(str(example.parsed), encoding="utf-8")


def _run_python(example: Example) -> None:
    page: Page = example.namespace["__page__"]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        PYTHON(example)
    page.printed = printed.getvalue()
    if os.environ.get("REPAC_DOCS_SHOW"):
        print(f"[python, line {example.line}]\n{page.printed}", file=sys.stderr)


def _check_printed(example: Example) -> None:
    page: Page = example.namespace["__page__"]
    where = f"{example.path}, line {example.line}"
    if page.printed is None:
        raise AssertionError(f"{where}: a text block must follow a Python block that prints it")
    want, got = str(example.parsed), page.printed
    page.printed = None
    if not CHECKER.check_output(want, got, FLAGS):
        raise AssertionError(f"{where}: the Python block before printed\n{got}\nnot\n{want}")


def _check_not_run(example: Example) -> None:
    for line in str(example.parsed).replace("\\\n", " ").splitlines():  # a line ending in a backslash goes on
        command = line.split("#")[0].strip()
        if command and not command.startswith(tuple(NOT_RUN)) and not command.startswith("-e "):
            raise AssertionError(f"{example.path}, line {example.line}: {command!r} is in a ```sh block, which "
                                 "is never run: make it a ```console block, or add it to NOT_RUN with the reason")


def _commands(text: str) -> list[tuple[str, str]]:
    """``$ command`` lines (``\\`` continues one) and the output expected after each."""
    pairs: list[tuple[str, list[str]]] = []
    lines = text.splitlines()
    index = 0
    while index < len(lines):
        line = lines[index]
        if line.startswith("$ "):
            command = line[2:]
            while command.endswith("\\") and index + 1 < len(lines):
                index += 1
                command = command[:-1] + " " + lines[index].strip()
            pairs.append((command, []))
        elif pairs:
            pairs[-1][1].append(line)
        index += 1
    return [(command, "\n".join(out).strip() + "\n") for command, out in pairs]


def _run_console(example: Example) -> None:
    page: Page = example.namespace["__page__"]
    for command, want in _commands(str(example.parsed)):
        if command.startswith("cd "):
            page.cd(command[3:].strip())
            continue
        result = subprocess.run(["bash", "-c", command], cwd=page.folder, env=page.shell_env(), text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=600)
        got = "\n".join(line.rstrip() for line in result.stdout.strip().splitlines()) + "\n"
        if os.environ.get("REPAC_DOCS_SHOW"):  # for page authors: pytest -s shows what each command printed
            print(f"$ {command}\n{got}", file=sys.stderr)
        where = f"{example.path}, line {example.line}: $ {command}"
        if result.returncode != 0 and not re.search(r"error|failed", want, re.IGNORECASE):
            raise AssertionError(f"{where}\nexited with {result.returncode}:\n{result.stdout}")
        if want.strip() and not CHECKER.check_output(want, got, FLAGS):
            raise AssertionError(f"{where}\nexpected:\n{want}\ngot:\n{got}")


class FencedBlocks(AbstractCodeBlockParser):
    """Every fenced block of a page: run it, write it, or check that it may only be shown."""

    language = "*"

    def __init__(self) -> None:
        super().__init__([RawFencedCodeBlockLexer(info_pattern=INFO)])

    def __call__(self, document):  # noqa: ANN001, ANN204 - Sybil's parser protocol
        for region in self.lexers(document):
            language, title = region.lexemes["language"], region.lexemes.get("title")
            region.parsed = region.lexemes["source"]
            if title:
                region.evaluator = _write_file
            elif language == "python":
                region.evaluator = _run_python
            elif language == "console":
                region.evaluator = _run_console
            elif language == "text":
                region.evaluator = _check_printed
            elif language == "sh":
                region.evaluator = _check_not_run
            else:
                raise ValueError(f"{document.path}, line {document.line_column(region.start)}: a ```{language} "
                                 "block that is neither run nor written: give it title=\"FILE\", or make it "
                                 "python or console")
            yield region


def _parsers() -> list:
    hidden = AbstractCodeBlockParser([DirectiveInHTMLCommentLexer(directive="invisible-code-block",
                                                                  arguments="python")],
                                     "python", PYTHON)
    return [FencedBlocks(), hidden]


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(DOCS)) for p in PAGES])
def test_every_example_on_the_page_runs(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    folder = tmp_path / "work"
    folder.mkdir()
    monkeypatch.chdir(folder)
    monkeypatch.syspath_prepend(str(folder))
    monkeypatch.setenv("MUJOCO_GL", "egl")
    document = sybil.Sybil(_parsers()).parse(page)
    page = document.namespace["__page__"] = Page(folder)
    try:
        for example in document:
            example.evaluate()
    finally:
        page.close()


def test_the_site_builds_strict_without_the_network(tmp_path: Path) -> None:
    """``mkdocs build --strict`` with every proxy pointing nowhere, and no page needing the network."""
    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1", "MUJOCO_GL": "egl",
           **{k: "http://127.0.0.1:9" for k in ("http_proxy", "https_proxy", "HTTP_PROXY", "HTTPS_PROXY")}}
    env.pop("no_proxy", None), env.pop("NO_PROXY", None)
    result = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)], cwd=ROOT,
                            env=env, text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=600)
    assert result.returncode == 0, result.stdout
    remote = re.compile(r"""(?:src|href)=["'](?:https?:)?//[^"']+\.(?:js|css|woff2?|ttf|png|svg)\b""")
    offenders = {str(p.relative_to(site)): remote.findall(p.read_text(encoding="utf-8"))
                 for p in site.rglob("*.html")}
    assert not {k: v for k, v in offenders.items() if v}, "pages that need the network to display"
    for page in ("reference/cli/index.html", "reference/hooks/index.html", "reference/api/index.html",
                 "reference/states.svg", "plugins/repac-cell-mujoco/index.html"):
        assert (site / page).exists(), page
    cli = (site / "reference/cli/index.html").read_text(encoding="utf-8")
    assert "repac skills list" in cli and "--strict" in cli


def test_the_configuration_table_lists_exactly_the_keys_each_component_accepts() -> None:
    """The component factories check their own keys and name the keys they know: the table must agree."""
    from repac_core.config import KEYS
    from repac_core.errors import RepacError
    from repac_core.kb import make_knowledge_base
    from repac_core.object_binding import make_blackboard_service
    from repac_core.planning import make_task_planner

    readers = {"blackboard": lambda c: make_blackboard_service(c), "knowledge_base": lambda c: make_knowledge_base(c, None),
               "planner": lambda c: make_task_planner(c, None, None)}
    for component, read in readers.items():
        documented = {k.path.rsplit(".", 1)[1] for k in KEYS if k.path.startswith(f"components.{component}.")}
        with pytest.raises(RepacError) as error:
            read({"no_such_key": 1})
        message = str(error.value)
        listed = re.search(r"keys: ([a-z_, ]+?)(?:, or |\))", message)
        assert listed and set(listed[1].split(", ")) == documented, (component, message)


def test_the_configuration_table_lists_every_watchdog_key_with_its_default() -> None:
    """``[watchdog]``: one row per acting state (its default limit) and ``skills``, as the parser reads them."""
    from repac_core.config import KEYS
    from repac_core.errors import RepacError
    from repac_core.limits import DEFAULT_LIMITS, parse_watchdog

    documented = {k.path.split(".", 1)[1]: k.default for k in KEYS if k.path.startswith("watchdog.")}

    def fail(key: str, problem: str) -> RepacError:
        return RepacError(f"{key}: {problem}")

    with pytest.raises(RepacError) as error:
        parse_watchdog({"no_such_key": 1.0}, fail)
    accepted = re.search(r"keys: ([a-z_, ]+)\)", str(error.value))
    assert accepted and set(accepted[1].split(", ")) == set(documented), str(error.value)
    defaults = {state.value.lower(): seconds for state, seconds in DEFAULT_LIMITS.items()}
    assert {k: v for k, v in documented.items() if k != "skills"} == \
        {k: defaults.get(k) for k in documented if k != "skills"}


def test_the_install_page_names_every_plugin() -> None:
    """The pip command of the install page installs every distribution in plugins/ (as nox does)."""
    text = (DOCS / "install.md").read_text(encoding="utf-8")
    named = set(re.findall(r"-e \"?plugins/([\w-]+)", text))
    assert named == {p.name for p in (ROOT / "plugins").iterdir() if (p / "pyproject.toml").exists()}

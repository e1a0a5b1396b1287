"""The notebooks are jupytext pairs: each ``notebooks/NN_name.ipynb`` is generated from the percent
script ``notebooks/NN_name.py`` and must say what the script says (no test reads the script's cells
from anywhere else, so a drifted pair fails here before a reader or a headless run sees it)."""

from __future__ import annotations

from pathlib import Path

import pytest

NOTEBOOKS = Path(__file__).resolve().parents[3] / "notebooks"
BOOKS = sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))
SCRIPTS = sorted(NOTEBOOKS.glob("[0-9][0-9]_*.py"))


def _cells(nb) -> list[tuple[str, str, list[str]]]:
    return [(c.cell_type, c.source, list(c.metadata.get("tags", []))) for c in nb.cells]


def test_every_notebook_has_its_script_and_every_script_its_notebook():
    assert BOOKS, f"no notebooks in {NOTEBOOKS}"
    assert [b.stem for b in BOOKS] == [s.stem for s in SCRIPTS], (
        "unpaired: run `jupytext --set-formats ipynb,py:percent notebooks/NAME.ipynb` (a notebook without its "
        "script) or `jupytext --sync notebooks/NAME.py` (a script without its notebook)")


@pytest.mark.parametrize("book", BOOKS, ids=[b.stem for b in BOOKS])
def test_the_notebook_is_what_its_percent_script_produces(book: Path):
    jupytext = pytest.importorskip("jupytext")
    nbformat = pytest.importorskip("nbformat")
    stored = nbformat.read(book, as_version=4)
    produced = jupytext.read(book.with_suffix(".py"))
    assert _cells(stored) == _cells(produced), (
        f"{book.name} and {book.with_suffix('.py').name} drifted apart: edit the script, then "
        f"`jupytext --sync notebooks/{book.with_suffix('.py').name}`")
    assert stored.metadata.get("jupytext", {}).get("formats") == "ipynb,py:percent", f"{book.name}: not paired"


@pytest.mark.parametrize("book", BOOKS, ids=[b.stem for b in BOOKS])
def test_the_notebook_is_committed_without_outputs_and_with_unique_cell_ids(book: Path):
    nbformat = pytest.importorskip("nbformat")
    stored = nbformat.read(book, as_version=4)
    code = [c for c in stored.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code), f"{book.name} has outputs"
    ids = [c.get("id") for c in stored.cells]
    assert all(ids) and len(set(ids)) == len(ids), f"{book.name}: cell ids missing or repeated"

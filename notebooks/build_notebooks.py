"""Write the notebooks of this folder from the cell sources below (run: python build_notebooks.py).

The notebooks are committed without outputs; the tests in plugins/repac-dashboard/tests
execute them on the real simulated cell.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

sys.path.insert(0, str(Path(__file__).resolve().parent / "_src"))
from common import SETUP  # noqa: E402

HERE = Path(__file__).resolve().parent


def md(text: str):
    return new_markdown_cell(text.strip("\n"))


def code(text: str, tags: tuple[str, ...] = ()):
    cell = new_code_cell(text.strip("\n"))
    if tags:
        cell.metadata["tags"] = list(tags)
    return cell


def write(name: str, cells: list) -> Path:
    for number, cell in enumerate(cells):
        cell.id = f"cell-{number:02d}"  # stable ids: a rebuild changes only what the sources changed
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    path = HERE / f"{name}.ipynb"
    nbformat.write(nb, path)
    return path


def main() -> None:
    import importlib

    for name in sys.argv[1:] or sorted(p.stem for p in (HERE / "_src").glob("nb*.py")):
        module = importlib.import_module(name)
        print(write(module.NAME, module.cells(md, code, SETUP)))


if __name__ == "__main__":
    main()

"""Shared fixtures: the checkout's paths and the notebook runner (nbclient, real cell)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import time  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
NOTEBOOKS = ROOT / "notebooks"
CELL_TIMEOUT = int(os.environ.get("REPAC_NOTEBOOK_CELL_TIMEOUT", "240"))


def execute_notebook(name: str, extra: list[str] = (), env: dict[str, str] | None = None):
    """Execute ``notebooks/<name>.ipynb`` in a fresh kernel (cwd: notebooks/) with ``extra``
    code cells appended; returns (notebook, seconds)."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    for source in extra:
        nb.cells.append(nbformat.v4.new_code_cell(source))
    saved = {k: os.environ.get(k) for k in (env or {})}
    os.environ.update(env or {})
    try:
        client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                                         resources={"metadata": {"path": str(NOTEBOOKS)}})
        started = time.perf_counter()
        client.execute()
        return nb, time.perf_counter() - started
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def outputs_text(nb) -> str:
    parts = []
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream":
                parts.append(out.get("text", ""))
            elif "data" in out and "text/plain" in out["data"]:
                parts.append(out["data"]["text/plain"])
    return "\n".join(parts)


def image_count(nb) -> int:
    return sum("image/png" in out.get("data", {}) for cell in nb.cells for out in cell.get("outputs", []))


@pytest.fixture(scope="session")
def nb():
    """The helpers above, as a fixture (so the tests also run from the repository root with
    other plugins' conftest modules, and with --import-mode=importlib)."""
    from types import SimpleNamespace

    return SimpleNamespace(execute=execute_notebook, text=outputs_text, images=image_count, ROOT=ROOT,
                           NOTEBOOKS=NOTEBOOKS)

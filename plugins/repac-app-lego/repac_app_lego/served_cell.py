"""One simulated LEGO cell set up for a storage refill, served by ``repac serve`` (``repac demo --cells N``).

::

    repac serve --config cell1/repac.toml --name cell1 --listen tcp/127.0.0.1:7447 \\
        --prepare repac_app_lego.served_cell:prepare --prepare-option seed=1 --prepare-option refill=2

:func:`cell_config` writes the cell's configuration (stage 3 on ``mujoco_cell``: its own
blackboard file, the LEGO knowledge base and planner); :func:`prepare`, called by
``repac serve`` before it serves, does what a stage-3 run does before its mission -- the
scene (``refill`` storage slots left empty, as many bricks of their types dropped into
the working area, seeded), the blackboard seeded from the layout data, the survey plan
run so the detected bricks are known -- and adds one query:

- ``repac/cell/NAME/check``: the stage-3 ground-truth check of every storage slot in this
  cell's simulation (:func:`repac_app_lego.stage3.check_storage`), after letting it settle.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from repac_core import RepacError
from repac_core.task import TaskStatus
from repac_skills_lego.stock import SUBTYPES

from .stage2 import SETTLE
from .stage2_products import load_data
from .stage3 import Stage3Error, check_storage, format_checks, seed_board, set_up_scene, stage3_files

OPTIONS = {"seed": "scene seed (default 0)", "refill": "storage slots left empty to refill (default 2)",
           "data_dir": "the cell's data folder (default: the packaged LEGO data)"}


def cell_config(name: str, folder: Path, data_dir: str | None = None) -> str:
    """The served cell's ``repac.toml`` (TOML strings written as JSON strings: the same escapes)."""
    data = load_data(data_dir)
    files = stage3_files(data)

    def q(value: Any) -> str:
        return json.dumps(str(value))
    subtypes = ", ".join(f"{k} = {q(v)}" for k, v in SUBTYPES.items())
    return "\n".join([
        "[application]", f"name = {q(name)}", "stage = 3", "",
        "[robot]", 'name = "mujoco_cell"', f"data_dir = {q(data.folder)}", "",
        "[components.blackboard]", f"path = {q(folder / f'{name}.sqlite')}", f"subtypes = {{ {subtypes} }}", "",
        "[components.knowledge_base]", f"domain = {q(files['domain'])}", f"symbols = {q(files['symbols'])}", "",
        "[components.planner]", 'backend = "fast_downward"', "timeout = 60", f"refresh = {q(files['look'])}",
        "attempts = 3", f"workdir = {q(folder / 'plans')}", ""])


def _number(options: Mapping[str, str], key: str, default: int) -> int:
    try:
        return int(options.get(key, default))
    except ValueError:
        raise Stage3Error(f"--prepare-option {key}={options[key]!r}: expected a whole number") from None


def prepare(app: Any, options: Mapping[str, str]) -> dict[str, Callable[[dict[str, Any]], Any]]:
    """Set the served cell up for a refill (scene, blackboard, survey); returns its ``check`` query."""
    from repac_cell_mujoco.layout import storage_locations

    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise Stage3Error(f"--prepare-option {unknown[0]}: unknown (options: {', '.join(OPTIONS)})")
    seed, refill = _number(options, "seed", 0), _number(options, "refill", 2)
    data, cell = load_data(options.get("data_dir")), app.robot
    if cell is None or not hasattr(cell, "scatter_bricks"):
        raise Stage3Error("the served cell's [robot] must be the simulated cell mujoco_cell")
    board = app.services["blackboard"].board
    if len(board):
        raise Stage3Error(f"the blackboard {board.path} is not empty: a refill cell starts from a new one")
    slots = len(storage_locations(cell.data))
    if not 1 <= refill <= slots:
        raise Stage3Error(f"--prepare-option refill={refill}: between 1 and {slots} (the storage has {slots} slots)")
    scene = set_up_scene(cell, data, seed, slots - refill, 0)
    seed_board(board, data, scene.stored(cell))
    survey = app.run(app.load_plan(stage3_files(data)["survey"]))
    if survey.status is not TaskStatus.DONE:
        raise Stage3Error(f"the survey failed: {survey.failure}")
    lock = threading.Lock()

    def check(request: dict[str, Any]) -> dict[str, Any]:
        if request:
            raise RepacError(f"check: takes no fields, got {', '.join(request)}")
        with lock:
            if app.controller.current is None:
                cell.settle(SETTLE)
            checks = check_storage(cell, data, scene)
        return {"ok": bool(checks) and all(c.ok for c in checks), "table": format_checks(checks),
                "slots": [{"slot": c.slot, "ok": c.ok, "bricks": list(c.bricks)} for c in checks]}
    return {"check": check}

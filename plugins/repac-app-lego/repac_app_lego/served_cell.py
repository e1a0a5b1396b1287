"""One simulated LEGO cell set up for a storage refill and served over zenoh (``repac demo --cells N``).

``python -m repac_app_lego.served_cell --name cell1 --listen tcp/127.0.0.1:7447 --state cell1.sqlite``
builds what a stage-3 run builds before its mission -- its own MuJoCo cell, the scene
(``--refill K`` storage slots left empty, as many bricks of their types dropped into the
working area, seeded), the blackboard seeded from the layout data, the survey plan run so
the detected bricks are known -- and then serves the application as one cell
(:class:`repac_zenoh.CellServer`), with one query of its own:

- ``repac/cell/NAME/check``: the stage-3 ground-truth check of every storage slot in this
  cell's simulation (:func:`repac_app_lego.stage3.check_storage`), after letting it settle.

It prints ``cell 'NAME' serving on ...`` when it is ready and serves until SIGTERM or
SIGINT, which stop a running task before the process ends.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from repac_core import RepacError
from repac_core.task import TaskStatus

from .stage2 import ROBOT_NAME, SETTLE, remove_state
from .stage2_products import load_data
from .stage3 import Stage3Error, check_storage, format_checks, make_application, seed_board, set_up_scene, stage3_files


def _storage_slots(cell: Any) -> int:
    from repac_cell_mujoco.layout import storage_locations

    return len(storage_locations(cell.data))


def build(manager: Any, state: Path, seed: int, refill: int, data_dir: str | None = None) -> tuple[Any, Any]:
    """The cell's application, scene set and survey run; returns (application, check function)."""
    data = load_data(data_dir)
    remove_state(state)
    cell = manager.make_robot(ROBOT_NAME, {"data_dir": str(data.folder)})
    slots = _storage_slots(cell)
    if not 1 <= refill <= slots:
        raise Stage3Error(f"--refill must be between 1 and {slots} (the storage has {slots} slots)")
    scene = set_up_scene(cell, data, seed, slots - refill, 0)
    app = make_application(manager, cell, data, state, workdir=state.parent / f"{state.stem}-plans")
    seed_board(app.services["blackboard"].board, data, scene.stored(cell))
    survey = app.run(app.load_plan(stage3_files(data)["survey"]))
    if survey.status is not TaskStatus.DONE:
        app.close()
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
                "slots": [{"slot": c.slot, "ok": c.ok, "bricks": list(c.bricks)} for c in checks],
                "refilled": sorted(set(c.slot for c in checks) - set(scene.prefilled))}
    return app, check


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = argparse.ArgumentParser(prog="python -m repac_app_lego.served_cell", description=__doc__.split("\n")[0])
    parser.add_argument("--name", required=True, help="the cell's name")
    parser.add_argument("--listen", required=True, metavar="ENDPOINT", help="zenoh endpoint (tcp/127.0.0.1:PORT)")
    parser.add_argument("--state", required=True, metavar="PATH", help="this cell's blackboard file (made afresh)")
    parser.add_argument("--seed", type=int, default=0, help="scene seed (default 0)")
    parser.add_argument("--refill", type=int, default=2, help="storage slots left empty to refill (default 2)")
    parser.add_argument("--data-dir", help="the cell's data folder (default: the packaged LEGO data)")
    args = parser.parse_args(argv)
    from repac_core import SkillsManager
    from repac_zenoh import CellServer, session_config

    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    manager = SkillsManager()
    manager.load()
    try:
        app, check = build(manager, Path(args.state), args.seed, args.refill, args.data_dir)
    except (RepacError, FileNotFoundError, ValueError) as error:
        print(f"cell {args.name!r}: {error}", file=sys.stderr, flush=True)
        return 2
    server = None
    try:
        server = CellServer(app, args.name, session_config(listen=[args.listen]), queries={"check": check})
        print(f"cell {args.name!r} serving on {args.listen} (pid {os.getpid()})", flush=True)
        stop.wait()
    finally:
        if server is not None:
            server.close()
        current = app.controller.current
        if current is not None:
            try:
                current.stop()
            except RepacError:
                pass
        app.close()
    print(f"cell {args.name!r} closed", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

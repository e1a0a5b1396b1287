"""20 kill -9s at random moments of a stage-2 run, each resumed to completion (issue 15.2).

Real processes on the simulated cell (unpaced), a short product (``cross``: two bricks, six
steps). ``repac demo --stage 2 --trace`` prints every skill state change; the test picks, with a
seeded random generator, the number of state changes after which it sends SIGKILL (the moment
comes from observed progress, never from a sleep), then runs ``--resume``, which may be killed
again, until one finishes. A round then checks:

- the process finished the product (exit 0, its own placement table all PASS);
- never a brick assembled twice or lost: over the round's tasks (the crashed ones and their
  resumes, from the execution record) each assembly location was written exactly once, each
  assembly location holds its own brick, the gripper holds none, the storage gave exactly the
  product's bricks, and the board knows as many bricks as at the start;
- the blackboard and the simulated world agree: the world saved with the last task's end (the
  checkpoint in the record) is restored into a fresh cell here, and every brick the board knows is
  where the board says, within the tolerance of the stage-2 checks (1.5 mm, 3 deg).

Each process is killed after a random number (1 to a whole run's) of its state changes, if it
gets that far (a resumed run has fewer left, so it often finishes); rounds go on until 20 kills
landed. ``REPAC_KILL_SEED`` sets the seed (printed: ``pytest -s``).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from repac_core.blackboard import Blackboard
from repac_core.record import read_checkpoint, read_task, read_tasks

from repac_app_lego.stage2 import POSITION_TOLERANCE, ROTATION_TOLERANCE

DATA = Path(__file__).resolve().parents[3] / "domains" / "lego"
KILLS = 20
PRODUCT = "cross"
STORED = 8  # bricks in the storage of a fresh stage-2 blackboard (stage2/storage.yaml)
LOCATIONS = ["assembly_location_3", "assembly_location_4"]  # where cross's bricks go
EVENTS = 144  # skill state changes of a whole run of the product (observed; a guess is fine)


def _run(folder: Path, extra: list[str], kill_after: int | None) -> tuple[int | None, int, str]:
    """One ``repac demo --stage 2`` process; SIGKILL after ``kill_after`` state-change lines.

    Returns (exit code, None when killed; the state-change lines seen; the output)."""
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONUNBUFFERED": "1"}
    argv = [sys.executable, "-m", "repac_core.cli", "demo", "--stage", "2", "--state", "s.sqlite",
            "--product", PRODUCT, "--trace", "--data-dir", str(DATA), *extra]
    with open(folder / "stderr.txt", "w+") as errors:
        child = subprocess.Popen(argv, cwd=folder, env=env, stdout=subprocess.PIPE, stderr=errors, text=True)
        lines, seen = [], 0
        try:
            for line in child.stdout:
                lines.append(line)
                if " -> " in line:
                    seen += 1
                    if seen == kill_after:
                        child.send_signal(signal.SIGKILL)
                        break
            code = child.wait(300)
        finally:
            child.kill()
            child.stdout.close()
        errors.seek(0)
        output = "".join(lines) + errors.read()
    return (None if code == -signal.SIGKILL else code), seen, output


def _finished(folder: Path) -> bool:
    """Whether the product's task is recorded done (a kill sent at the last state changes can land
    after that: the process goes on for a moment after the line that triggered the kill)."""
    tasks = read_tasks(folder / "s.sqlite")
    return bool(tasks) and tasks[-1].status == "done"


def _check_round(folder: Path) -> None:
    """The checks of a round (``--fresh`` started it: the record holds its tasks only)."""
    from repac_cell_mujoco.cell import MujocoCell
    from repac_cell_mujoco.routines import placement_error
    from repac_skills_lego.stock import WorldCopy, supply

    path = folder / "s.sqlite"
    tasks = read_tasks(path)
    assert tasks and tasks[-1].status == "done"
    assert all(t.resumes == p.id for p, t in zip(tasks, tasks[1:], strict=False)), "a task that resumes no other"
    events = [e for t in tasks for e in read_task(path, t.id)[1]]
    written = [e.name for e in events if e.kind == "board" and e.name.startswith("assembly_location")]
    assert sorted(written) == LOCATIONS, f"assembly locations written (once each expected): {written}"
    board = Blackboard.load(path)
    bricks = board.query("brick")
    assert board.get("gripper").get("holds") is None
    held = [loc.get("holds") for loc in board.query("assembly_location") if loc.get("holds")]
    assert len(held) == 2 and len(set(held)) == 2, f"assembly locations hold {held}"
    stored = sum(supply(WorldCopy(board).objects.values()).values())
    assert stored == STORED - 2, f"the storage holds {stored} bricks, {STORED} before the product"
    assert len(bricks) == STORED, f"the blackboard knows {len(bricks)} bricks, {STORED} at the start"
    saved = read_checkpoint(path, [t.id for t in tasks])
    # the newest of the chain: a resumed task left with no step to run saves none of its own
    assert saved is not None and saved.task in {t.id for t in tasks}, saved
    cell = MujocoCell({"data_dir": str(DATA)})
    cell.restore_checkpoint(saved.state)
    cell.settle(0.2)
    off = []
    for brick in bricks:
        error, angle = placement_error(cell, brick.id, tuple(brick["pose"]))
        if error > POSITION_TOLERANCE or angle > ROTATION_TOLERANCE:
            off.append(f"{brick.id}: {error * 1e3:.3f} mm, {angle:.3f} deg")
    assert not off, f"the world and the blackboard disagree: {off}"


@pytest.mark.timeout(900)
def test_twenty_kills_each_resumed_to_completion(tmp_path, manager):
    seed = int(os.environ.get("REPAC_KILL_SEED", "15"))
    print(f"test_resume_kills: seed {seed} (REPAC_KILL_SEED)")
    rng = random.Random(seed)
    kills, rounds, landed = 0, 0, []
    while kills < KILLS:
        rounds += 1
        extra = ["--fresh"]
        while True:  # each process killed after a random count of its state changes, if it gets there
            after = rng.randint(1, EVENTS)
            code, seen, output = _run(tmp_path, extra, after if kills < KILLS else None)
            if code is None and _finished(tmp_path):  # the kill landed after the task's last word
                landed.append(f"{rounds}:{seen}d")  # not a kill mid-task: nothing to resume, none counted
                break
            if code is None:
                kills += 1
                landed.append(f"{rounds}:{seen}{'r' if extra == ['--resume'] else ''}")
                extra = ["--resume"]
                continue
            assert code == 0, f"round {rounds} ({kills} kills, seed {seed}): exit {code}\n{output}"
            assert "2/2 bricks within" in output, output
            break
        _check_round(tmp_path)
    print(f"test_resume_kills: {kills} kills in {rounds} round(s), as round:state changes seen "
          f"(r: of a resumed run; d: landed after the task was done, not counted) {' '.join(landed)}")


def test_a_checkpoint_of_another_cell_is_refused_in_one_message_and_nothing_is_overwritten(tmp_path, manager):
    """``repac run tower.yaml`` (stage 1, the record in its own file) killed as step 3 starts, then
    resumed with a cell of another model (another scatter seed): one message naming both, and the
    record as it was; the right cell then resumes it to the end."""
    plan = DATA / "products" / "tower.yaml"
    for seed in (0, 1):
        (tmp_path / f"cell{seed}.toml").write_text(
            f'[robot]\nname = "mujoco_cell"\ndata_dir = "{DATA}"\nseed = {seed}\n[record]\npath = "record.sqlite"\n')
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONUNBUFFERED": "1"}
    run = [sys.executable, "-m", "repac_core.cli", "run", str(plan)]
    child = subprocess.Popen([*run, "--config", "cell0.toml"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, text=True)
    try:
        for line in child.stdout:
            if line.startswith("[3/"):
                child.send_signal(signal.SIGKILL)
                break
        assert child.wait(300) == -signal.SIGKILL
    finally:
        child.kill()
        child.stdout.close()
    record = tmp_path / "record.sqlite"
    tasks, before = read_tasks(record), read_task(record, 1)[1]
    wrong = subprocess.run([*run, "--config", "cell1.toml", "--resume"], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=300)
    assert wrong.returncode == 2, (wrong.stdout, wrong.stderr)
    message = [line for line in wrong.stderr.splitlines() if "checkpoint of another model" in line]
    assert len(message) == 1 and "seed 0" in message[0] and "seed 1" in message[0], wrong.stderr
    assert "nothing was restored" in message[0]
    assert read_tasks(record) == tasks and read_task(record, 1)[1] == before  # nothing written
    right = subprocess.run([*run, "--config", "cell0.toml", "--resume"], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=300)
    assert right.returncode == 0 and "world restored from the checkpoint of task 1" in right.stdout, right


def test_without_a_world_checkpoint_a_brick_held_when_the_process_died_stops_the_resume(stage):
    """A robot that saved no state (no checkpoint in the record) and a blackboard saying the gripper
    holds a brick: the cell restarts with that brick on the table, so the resume refuses, saying why,
    and nothing moves."""
    from repac_core.record import TaskRecord
    from repac_core.resume import ResumePoint

    from repac_app_lego.resuming import ResumeError, put_world_back

    with stage.board.transaction() as tx:
        tx.update("gripper", holds="brick1")
    task = TaskRecord(1, "cross", "cross.yaml", "", 6, 1, "running", 0.0, None, None, None)
    t = stage.cell.time
    with pytest.raises(ResumeError) as error:
        put_world_back(stage.cell, stage.board, ResumePoint(task, 2), stage.restore_scene)
    assert "brick brick1 was held by the gripper when the process died" in str(error.value)
    assert "no world checkpoint recorded" in str(error.value) and "--fresh" in str(error.value)
    assert stage.cell.time == t


def test_a_stage_3_run_killed_mid_mission_resumes_and_fills_every_slot(tmp_path, manager):
    """``repac demo --stage 3`` killed once a step of its mission is done (a printed line), then
    ``--resume``: the mission's recorded plan goes on with the world restored; every slot checked."""
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONUNBUFFERED": "1"}
    demo = [sys.executable, "-m", "repac_core.cli", "demo", "--stage", "3", "--data-dir", str(DATA)]
    child = subprocess.Popen(demo, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                             text=True)
    try:
        for line in child.stdout:
            if "[3/" in line and "done" in line:  # the mission's third step (a pick and a place before it)
                child.send_signal(signal.SIGKILL)
                break
        assert child.wait(300) == -signal.SIGKILL
    finally:
        child.kill()
        child.stdout.close()
    resumed = subprocess.run([*demo, "--resume"], cwd=tmp_path, env=env, capture_output=True, text=True,
                             timeout=600)
    assert resumed.returncode == 0, (resumed.stdout, resumed.stderr)
    assert "world restored from the checkpoint of task" in resumed.stdout
    assert "8/8 slots hold one brick of their type" in resumed.stdout and "; PASS" in resumed.stdout

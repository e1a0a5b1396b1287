"""Every notebook executes headless (nbclient, a per-cell timeout) on the real simulated cell.

The last cell of a stage notebook starts a task and returns at once (the kernel
stays free for the dashboard's buttons); the test appends cells that wait for
it, let the kernel's event loop apply the widget updates the robot's thread
queued, and check what the dashboard shows.
"""

from __future__ import annotations

FAST = {"REPAC_VIEW_PACE": "0"}  # the live view as fast as the simulation runs

CHECK_DASHBOARD = '''
import asyncio
dash.cell_view.pace = 0                       # no need to watch it here
status = dash.tasks.wait(120)
await asyncio.sleep(0.3)                      # the dispatcher applies queued updates on the kernel's loop
assert str(status) == "done", (status, dash.tasks.task.failure)
assert dash.tasks.progress.value == dash.tasks.progress.max == len(dash.tasks.plan.steps)
assert "done" in dash.tasks.status.value and not dash.ui.errors, dash.ui.errors
assert any(e.to_state.value == "EXECUTE" for e in dash.tasks.events)
print("DASHBOARD-OK", dash.tasks.progress.value, len(dash.tasks.events), dash.cell_view.frames)
'''


def test_stage1_notebook(nb) -> None:
    book, seconds = nb.execute("01_stage1_predefined_products", [CHECK_DASHBOARD], FAST)
    text = nb.text(book)
    assert "DASHBOARD-OK" in text
    assert "tower: done" in text and "pyramid: done" in text
    assert nb.images(book) >= 3  # camera before, placement plot, camera after
    print(f"01 executed in {seconds:.1f} s")


def test_marketplace_notebook(nb) -> None:
    book, seconds = nb.execute("00_marketplace", [], FAST)
    text = nb.text(book)
    assert "pick_brick" in text and "would install: repac-skills-lego" in text
    assert nb.images(book) >= 1
    print(f"00 executed in {seconds:.1f} s")


def test_stage2_notebook(nb) -> None:
    book, seconds = nb.execute("02_stage2_customised_products", [CHECK_DASHBOARD], FAST)
    text = nb.text(book)
    assert "DASHBOARD-OK" in text and "changed" in text and "stage 2" in text
    assert nb.images(book) >= 3
    print(f"02 executed in {seconds:.1f} s")


def test_stage3_notebook(nb) -> None:
    book, seconds = nb.execute("03_stage3_autonomous_refill", [CHECK_DASHBOARD], FAST)
    text = nb.text(book)
    assert "DASHBOARD-OK" in text
    assert "8/8 slots hold one brick of their type" in text
    assert "steps planned by fast_downward" in text
    assert nb.images(book) >= 4
    print(f"03 executed in {seconds:.1f} s")


def test_order_picking_notebook(nb) -> None:
    book, seconds = nb.execute("04_order_picking", [CHECK_DASHBOARD], FAST)
    text = nb.text(book)
    assert "DASHBOARD-OK" in text
    assert "5/5 ordered bricks in their compartments; no other brick moved" in text
    assert "sorting: reused detect_bricks, grip, move_joints, move_linear, move_to_pose, pick_brick, place_brick; " \
           "new assign_item" in text
    assert nb.images(book) >= 3
    print(f"04 executed in {seconds:.1f} s")

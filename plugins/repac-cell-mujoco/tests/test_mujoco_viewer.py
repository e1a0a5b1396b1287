"""The meshcat mirror: a server on 127.0.0.1 only, and a self-contained HTML replay."""

from __future__ import annotations

import pytest

from repac_cell_mujoco import MujocoCell

pytest.importorskip("meshcat")


def test_meshcat_mirror_records_a_self_contained_replay(cell: MujocoCell) -> None:
    from repac_cell_mujoco.viewer import MeshcatMirror

    mirror = MeshcatMirror(cell.model, cell.mjdata)
    try:
        assert mirror.server is not None
        assert mirror.server.web_url.startswith("http://127.0.0.1:")
        assert mirror.server.zmq_url.startswith("tcp://127.0.0.1:")
        for _ in range(3):
            cell.run(cell.move_joints([0.1, 0.1, 0.0, 0.0, 1.4, 0.0], 1.0))
            mirror.record()
        html = mirror.static_html()
    finally:
        mirror.close()
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:500].lower()
    assert "https://" not in html  # no network needed to view it
    assert mirror.server is None


def test_frame_clock_draws_at_its_rate_and_starts_again_after_a_reset() -> None:
    from repac_cell_mujoco.viewer import FrameClock

    clock = FrameClock(fps=25.0, pace=0.0, now=0.0)
    cycles = [k * 0.008 for k in range(126)]              # 1 s of 8 ms control cycles
    assert sum(clock.due(t) for t in cycles) == 26       # t = 0, 0.04, ..., 1.0
    assert sum(clock.due(t) for t in cycles) == 26       # time went back to 0: the same again
    assert not clock.due(1.0) and clock.due(1.04)

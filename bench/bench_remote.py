"""A robot controller served over zenoh (repac-zenoh) against the same work done locally or raw.

Two processes on loopback: this one (the client) and a served cell (stage 1, the
installed skills) that also declares a raw zenoh queryable ``bench/echo``, so that
each remote figure has its baseline between the same two processes, in this run:

1. round trip of one command: ``hold`` of an idle (queued) task, and a status query (``tasks``),
   each vs a raw zenoh query with the same request payload and the same reply size
   (best of 7 x 500 calls). Target: <= 1.5x.
2. a 1,000-step plan of ``log`` submitted remotely (submit -> the client's task has
   finished) vs the same plan run by a local Application in this process: the
   overhead per step. Target: <= 1 ms per step (median of 5).
3. status events delivered to a remote subscriber while a 5,000-step plan runs: per
   second, and lost = published (the cell's own counter) - received. Target:
   >= 10,000 per second, none lost.
4. kill -9 of the cell: time until the client's liveliness subscriber reports it lost
   (target <= 2 s), for information.
5. two cells vs one on the two-storage refill: two served LEGO cells (processes of
   their own, unpaced MuJoCo, 2 storage slots each to refill) run ONE refill mission
   planned over both, their steps side by side; baseline: two fresh cells with the same
   scenes run the same mission with every step waiting for the one before (one cell
   doing both jobs). Makespan in simulated time (each cell runs as fast as it computes,
   so wall time measures the machine more than the schedule; printed too).
   Target: ratio <= 0.6; both runs judged in both simulations.

Run: ``MUJOCO_GL=egl .venv/bin/python bench/bench_remote.py``
"""

from __future__ import annotations

import os
import signal
import socket
import statistics
import subprocess
import sys
import threading
import time

from _timing import per_unit, verdict

STEPS, EVENT_STEPS, CALLS = 1_000, 5_000, 500


def log_plan(steps: int) -> dict:
    return {"name": f"log{steps}", "steps": [{"id": f"s{i}", "skill": "log", "parameters": {"message": "m"}}
                                             for i in range(steps)]}


def serve(port: int) -> None:
    """The cell process: an Application served as cell ``bench`` plus the raw echo queryable."""
    from repac_zenoh import CellServer, session_config

    from repac_core.app import Application
    from repac_core.config import parse_config

    app = Application(parse_config({"application": {"name": "bench"}}))
    server = CellServer(app, "bench", session_config(listen=[f"tcp/127.0.0.1:{port}"]))
    echo = server.session.declare_queryable(
        "bench/echo", lambda q: q.reply(q.key_expr, b"x" * int(q.parameters.get("size") or 0)))
    print("ready", flush=True)
    sys.stdin.read()  # until the client closes our stdin
    del echo
    server.close()
    app.close()


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def raw_round_trip(session, request: bytes, size: int) -> float:
    def run(n: int) -> None:
        for _ in range(n):
            list(session.get(f"bench/echo?size={size}", payload=request, timeout=10))
    return per_unit(run, CALLS)


def round_trips(cell) -> list[tuple[str, float, float]]:
    from repac_zenoh.wire import dumps

    busy = cell.submit({"name": "busy", "steps": [{"id": "w", "skill": "wait", "parameters": {"duration": 3600}}]})
    idle = cell.submit({"name": "idle", "steps": [{"id": "l", "skill": "log", "parameters": {"message": "m"}}]})
    command = {"command": "hold", "task": idle.id}  # queued behind the busy one: an idle task
    remote_hold = per_unit(lambda n: [cell.command("hold", idle.id) for _ in range(n)], CALLS)
    hold_size = len(dumps(cell.command("hold", idle.id)))
    remote_status = per_unit(lambda n: [cell.tasks() for _ in range(n)], CALLS)
    status_size = len(dumps(cell.tasks()))
    rows = [("hold of an idle task", remote_hold, raw_round_trip(cell.session, dumps(command), hold_size)),
            ("status query (tasks)", remote_status, raw_round_trip(cell.session, b"", status_size))]
    idle.stop()
    busy.stop()
    busy.wait(30)
    return rows


def plan_overhead(cell) -> tuple[float, float]:
    from repac_core.app import Application
    from repac_core.config import parse_config

    app = Application(parse_config({"application": {"name": "local"}}))
    plan = app.parse_plan(log_plan(STEPS))
    app.run(plan)  # warm-up: the worker thread, the first skill instances

    def local() -> float:
        start = time.perf_counter()
        app.run(plan)
        return time.perf_counter() - start

    def remote() -> float:
        start = time.perf_counter()
        task = cell.run(plan, timeout=600)
        assert task.status.value == "done", task
        return time.perf_counter() - start
    remote()
    local_s = statistics.median(local() for _ in range(5))
    remote_s = statistics.median(remote() for _ in range(5))
    app.close()
    return local_s, remote_s


def event_rate(cell) -> tuple[float, int, int]:
    """Status events per second of the plan's run, as received remotely; and published vs received."""
    received, all_in, expected = [0], threading.Event(), [None]

    def count(event) -> None:
        received[0] += 1
        if expected[0] is not None and received[0] >= expected[0]:
            all_in.set()
    before = cell.tasks()["published"].get("status", 0)
    unsubscribe = cell.subscribe(count)
    task = cell.run(log_plan(EVENT_STEPS), timeout=600)
    published = cell.tasks()["published"]["status"] - before
    expected[0] = published
    if received[0] >= published:
        all_in.set()
    all_in.wait(60)  # bounded: a lost event shows as a shortfall below
    unsubscribe()
    return received[0] / (task.finished - task.started), published, received[0]


def loss_latency(cell, proc) -> float:
    lost = threading.Event()
    cell.on_liveliness(lambda alive: None if alive else lost.set())
    start = time.perf_counter()
    proc.send_signal(signal.SIGKILL)
    lost.wait(30)
    return time.perf_counter() - start


def two_cells(refill: int = 2) -> bool:
    """Item 5: the same refill mission, concurrently over two cells and one step at a time."""
    import tempfile
    from pathlib import Path

    from repac_app_lego.cells_demo import run_mission, served_cells

    from repac_core import SkillsManager

    manager = SkillsManager()
    manager.load()
    runs = {}
    for mode in ("two cells", "one at a time"):
        folder = Path(tempfile.mkdtemp(prefix="repac-bench-cells-"))
        with served_cells(2, 0, refill, folder) as processes:
            runs[mode] = run_mission(manager, processes, sequential=mode == "one at a time",
                                     workdir=folder / "plan", out=lambda text: None)
    both, one = runs["two cells"], runs["one at a time"]
    judged = all(r.ok for r in runs.values())
    ratio = both.outcome.makespan() / one.outcome.makespan()
    print(f"two cells vs one on the two-storage refill ({refill} slots per cell, "
          f"{len(both.outcome.plan.steps)} steps): makespan {both.outcome.makespan():.2f} s vs "
          f"{one.outcome.makespan():.2f} s simulated, ratio {ratio:.2f} (wall {both.outcome.wall:.2f} s vs "
          f"{one.outcome.wall:.2f} s, ratio {both.outcome.wall / one.outcome.wall:.2f}); both simulations "
          f"judged: {'every slot filled' if judged else 'FAILED'}")
    print(verdict(ratio <= 0.6 and judged, "makespan ratio <= 0.6"))
    return ratio <= 0.6 and judged


def main() -> int:
    from repac_zenoh import connect

    port = free_port()
    proc = subprocess.Popen([sys.executable, __file__, "--serve", str(port)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert proc.stdout.readline().strip() == "ready"
    cell = connect("bench", connect=[f"tcp/127.0.0.1:{port}"], timeout=10)
    ok = True
    print("remote round trip vs raw zenoh query (same payload sizes, same two processes):")
    for name, remote, raw in round_trips(cell):
        ratio = remote / raw
        ok &= ratio <= 1.5
        print(f"  {name:22} {remote * 1e6:8.0f} us  raw {raw * 1e6:8.0f} us  ratio {ratio:.2f}")
        print("  " + verdict(ratio <= 1.5, "<= 1.5x"))
    local_s, remote_s = plan_overhead(cell)
    per_step = (remote_s - local_s) / STEPS
    ok &= per_step <= 1e-3
    print(f"{STEPS}-step plan of log: remote {remote_s:.3f} s, local {local_s:.3f} s, overhead "
          f"{per_step * 1e6:.0f} us per step (ratio {remote_s / local_s:.2f})")
    print(verdict(per_step <= 1e-3, "<= 1 ms per step"))
    rate, published, received = event_rate(cell)
    good = rate >= 10_000 and received == published
    ok &= good
    print(f"status events: {received} of {published} received ({published - received} lost), "
          f"{rate:,.0f} per second over the plan's run")
    print(verdict(good, ">= 10,000 per second, none lost"))
    seconds = loss_latency(cell, proc)
    print(f"kill -9 of the cell reported lost after {seconds:.3f} s")
    print(verdict(seconds <= 2.0, "<= 2 s"))
    cell.close()
    proc.stdin.close()
    proc.wait(30)
    proc.stdout.close()
    ok &= two_cells()
    return 0 if ok else 1


if __name__ == "__main__":
    if sys.argv[1:2] == ["--serve"]:
        serve(int(sys.argv[2]))
    else:
        sys.exit(main())

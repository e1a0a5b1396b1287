"""Blackboard with 10,000 objects: queries, updates, save and load, against raw baselines.

Measured in one run:
- query by type (2,500 of 10,000 objects) vs a plain dict scanned by type, and vs raw
  sqlite3 ``SELECT ... WHERE type = ?`` on an indexed table;
- query by type and parameter (``brick_type="2x2", assembled=False``) vs the dict scan;
- durable update (a file-backed board: one atomic, written-through transaction per
  update) vs raw sqlite3 ``UPDATE`` + ``COMMIT`` on the same kind of file (WAL,
  synchronous=NORMAL, JSON parameters), and an in-memory board update vs a plain dict
  assignment (for information: the board copies, freezes and checks every value);
- save and load of 10,000 objects, and (for information) opening the file for
  writing: checked read-only first (integrity, schema, every row's checksum),
  locked for this process, read again.

The durable update includes what the file's safety costs per write: the row's
CRC-32 (the single-writer lock is taken once, at open, not per update).

Targets: queries and durable updates within 2x of their raw baselines; save + load
under 1 s.
"""

from __future__ import annotations

import json
import sqlite3
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _timing import per_unit, verdict  # noqa: E402

from repac_core.blackboard import Blackboard  # noqa: E402

N = 10_000
TYPES = ("brick", "location", "tray", "gripper")


def _objects():
    for i in range(N):
        kind = TYPES[i % 4]
        yield f"obj{i}", kind, {"pose": [i * 1e-3, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0],
                                "brick_type": "2x2" if i % 8 < 4 else "2x4", "colour": "red",
                                "assembled": i % 3 == 0}


def _ratio_line(label: str, ours: float, base: float, unit: str = "us") -> float:
    scale = 1e6 if unit == "us" else 1e3
    ratio = ours / base
    print(f"  {label:<48} {ours * scale:10.2f} {unit}  baseline {base * scale:10.2f} {unit}  ratio {ratio:5.2f}x")
    return ratio


def _interleaved(ours, base, units: int, rounds: int) -> tuple[float, float]:
    """Best per-unit time of each, their samples taken in turn: a busy spell on a shared
    machine then slows both alike instead of only the one measured during it."""
    samples: tuple[list[float], list[float]] = ([], [])
    for _ in range(rounds):
        samples[0].append(per_unit(ours, units, repeat=1))
        samples[1].append(per_unit(base, units, repeat=1))
    return min(samples[0]), min(samples[1])


def main() -> None:
    board = Blackboard()
    with board.transaction() as tx:
        for object_id, kind, params in _objects():
            tx.add(object_id, kind, **params)
    plain = {object_id: {"type": kind, **params} for object_id, kind, params in _objects()}

    tmp = Path(tempfile.mkdtemp(prefix="repac-bench-bb-"))
    raw = sqlite3.connect(tmp / "raw.sqlite", isolation_level=None)
    raw.execute("PRAGMA journal_mode=WAL")
    raw.execute("PRAGMA synchronous=NORMAL")
    raw.execute("CREATE TABLE objects (id TEXT PRIMARY KEY, type TEXT, parameters TEXT)")
    raw.execute("CREATE INDEX by_type ON objects (type)")
    raw.execute("BEGIN")
    raw.executemany("INSERT INTO objects VALUES (?, ?, ?)",
                    [(i, k, json.dumps(p)) for i, k, p in _objects()])
    raw.execute("COMMIT")

    print(f"bench_blackboard: {N} objects, {len(TYPES)} types; best of 7")
    results = {}
    q_ours = per_unit(lambda n: [board.query("brick") for _ in range(n)], 50)
    q_dict = per_unit(lambda n: [[o for o in plain.values() if o["type"] == "brick"] for _ in range(n)], 50)
    q_sql = per_unit(lambda n: [[(i, t, json.loads(p)) for i, t, p in
                                 raw.execute("SELECT id, type, parameters FROM objects WHERE type = ?", ("brick",))]
                                for _ in range(n)], 10)
    results["query by type vs dict"] = _ratio_line("query by type vs plain dict scan", q_ours, q_dict)
    _ratio_line("query by type vs raw sqlite3 (rows decoded)", q_ours, q_sql)
    c_ours = per_unit(lambda n: [board.query("brick", brick_type="2x2", assembled=False) for _ in range(n)], 50)
    c_dict = per_unit(lambda n: [[o for o in plain.values() if o["type"] == "brick" and o["brick_type"] == "2x2"
                                  and o["assembled"] is False] for _ in range(n)], 50)
    results["query by type and parameters vs dict"] = _ratio_line("query by type and parameters vs dict scan",
                                                                  c_ours, c_dict)

    durable = Blackboard.open(tmp / "board.sqlite")
    with durable.transaction() as tx:
        for object_id, kind, params in _objects():
            tx.add(object_id, kind, **params)
    ids = [f"obj{i}" for i in range(N)]

    def board_updates(n: int, target=durable) -> None:
        for k in range(n):
            target.update(ids[k % N], pose=[k * 1e-3, 0.2, 0.0, 1.0, 0.0, 0.0, 0.0])

    def raw_updates(n: int) -> None:
        for k in range(n):
            raw.execute("BEGIN")
            row = raw.execute("SELECT parameters FROM objects WHERE id = ?", (ids[k % N],)).fetchone()
            params = json.loads(row[0])
            params["pose"] = [k * 1e-3, 0.2, 0.0, 1.0, 0.0, 0.0, 0.0]
            raw.execute("UPDATE objects SET parameters = ? WHERE id = ?", (json.dumps(params), ids[k % N]))
            raw.execute("COMMIT")

    u_ours, u_raw = _interleaved(board_updates, raw_updates, 2000, rounds=9)
    results["durable update vs raw sqlite3"] = _ratio_line("durable update vs raw sqlite3 UPDATE+COMMIT",
                                                           u_ours, u_raw)
    m_ours = per_unit(lambda n: board_updates(n, board), 20000)

    def dict_updates(n: int) -> None:
        for k in range(n):
            plain[ids[k % N]]["pose"] = [k * 1e-3, 0.2, 0.0, 1.0, 0.0, 0.0, 0.0]

    m_dict = per_unit(dict_updates, 20000)
    _ratio_line("in-memory update vs dict assignment (info)", m_ours, m_dict)
    print(f"  updates per second: durable {1 / u_ours:,.0f}, in memory {1 / m_ours:,.0f}")

    start = time.perf_counter()
    board.save(tmp / "snapshot.sqlite")
    saved = time.perf_counter() - start
    start = time.perf_counter()
    loaded = Blackboard.load(tmp / "snapshot.sqlite")
    load_time = time.perf_counter() - start
    assert len(loaded) == N
    print(f"  save {saved * 1e3:.0f} ms + load {load_time * 1e3:.0f} ms = {(saved + load_time) * 1e3:.0f} ms "
          f"for {N} objects (target < 1000 ms)")
    start = time.perf_counter()
    Blackboard.open(tmp / "snapshot.sqlite").close()
    print(f"  open for writing (checked, locked, read) {(time.perf_counter() - start) * 1e3:.0f} ms "
          f"for {N} objects (info; load reads it once: {load_time * 1e3:.0f} ms)")
    durable.close()

    for name, ratio in results.items():
        print(verdict(ratio <= 2.0, f"{name} within 2x ({ratio:.2f}x)"))
    print(verdict(saved + load_time < 1.0, f"save + load of {N} objects under 1 s ({saved + load_time:.2f} s)"))


if __name__ == "__main__":
    main()

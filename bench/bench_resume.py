"""Resume after a crash (issue 15.2): time from restart to the robot moving again.

Measured, in real processes on the simulated cell: ``repac run tower.yaml --config CFG``
(the stage-1 tower plan, the record on) is killed with SIGKILL once it has printed the
start of step 10; then ``repac run tower.yaml --config CFG --resume`` is started and
timed from its launch to the line announcing the step it goes on with (the step's
motion begins right after that line): process start, plugin loading, building the
cell, reading the record and checking the plan included.

Baseline, in the same run: a fresh ``repac run tower.yaml`` timed from its launch to
the line announcing its first step. The ratio shows what resuming adds over a plain
start. Best of 5 each, interleaved. Target: restart to moving < 2 s (wall time; the
machine may be busy, so the children's CPU time is printed beside it).

The resumed run restores the cell's checkpoint from the record (the world as step 10
found it) before it goes on: included in the figure. Where the time goes (``python -X
importtime``): importing MuJoCo with numpy and its EGL bindings, dm_control's MJCF and
the cell's modules is most of the child's CPU time, building the cell's model the rest.

    MUJOCO_GL=egl python bench/bench_resume.py
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _timing import verdict

ROOT = Path(__file__).resolve().parents[1]
PLAN = ROOT / "domains" / "lego" / "products" / "tower.yaml"
TARGET = 2.0
REPEAT = 5


def _until(argv: list[str], folder: Path, text: str) -> tuple[float, float]:
    """Wall seconds from launch to a stdout line holding ``text`` (then SIGKILL), and the child's CPU seconds."""
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONUNBUFFERED": "1"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    child = subprocess.Popen([sys.executable, "-m", "repac_core.cli", *argv], cwd=folder, env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = []
    for line in child.stdout:
        seen.append(line)
        if text in line:
            took = time.perf_counter() - start
            break
    else:
        raise RuntimeError(f"no line with {text!r}: {''.join(seen)}{child.stderr.read()}")
    child.send_signal(signal.SIGKILL)
    child.wait()
    child.stdout.close()
    child.stderr.close()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return took, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def main() -> None:
    folder = Path(tempfile.mkdtemp(prefix="bench-resume-"))
    (folder / "cfg.toml").write_text(f'[robot]\nname = "mujoco_cell"\ndata_dir = "{ROOT / "domains" / "lego"}"\n'
                                     '[record]\npath = "record.sqlite"\n')
    run = ["run", str(PLAN), "--config", "cfg.toml"]
    resumed, fresh = [], []
    for _ in range(REPEAT):
        _until(run, folder, "[10/27]")  # the crash: killed as step 10 starts
        resumed.append(_until([*run, "--resume"], folder, "/27] "))
        fresh.append(_until(run, folder, "[1/27]"))
    best, base = min(resumed), min(fresh)
    print(f"bench_resume: stage-1 tower plan on the simulated cell, killed at step 10, best of {REPEAT}")
    print(f"  restart with --resume to the robot moving again  {best[0]:.2f} s wall "
          f"({min(c for _, c in resumed):.2f} s CPU of the child)")
    print(f"  a fresh start to its first step (baseline)       {base[0]:.2f} s wall "
          f"({min(c for _, c in fresh):.2f} s CPU of the child)")
    print(f"  resume / fresh start                             {best[0] / base[0]:.2f}x wall")
    print(verdict(best[0] < TARGET, f"restart to moving again {best[0]:.2f} s (target < {TARGET} s)"))


if __name__ == "__main__":
    main()

"""Where the stage-1 demo's time goes beside mj_step: a cProfile of the robot-controller thread.

Not a benchmark (``nox -s bench`` runs only ``bench_*.py``): the companion of
``bench_stage1_rtf.py`` for finding what to make cheaper.
``MUJOCO_GL=egl python bench/profile_stage1_rtf.py [N]`` prints the N costliest functions.
"""

from __future__ import annotations

import cProfile
import os
import pstats
import sys
import threading
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).parent))

import bench_stage1_rtf as rtf  # noqa: E402

from repac_core import SkillsManager  # noqa: E402


def main() -> None:
    manager = SkillsManager()
    manager.load()
    stage = rtf.prepare(manager)
    rtf.demo_run(manager, stage)  # warm up
    profile = cProfile.Profile()
    run = threading.Thread.run

    def profiled(self: threading.Thread) -> None:
        if self.name != "repac-robot-controller":
            return run(self)
        profile.enable()
        try:
            run(self)
        finally:
            profile.disable()

    threading.Thread.run = profiled  # the controller runs the tasks on its own thread
    rtf.demo_run(manager, stage)
    pstats.Stats(profile).sort_stats("tottime").print_stats(int(sys.argv[1]) if len(sys.argv) > 1 else 25)


if __name__ == "__main__":
    main()

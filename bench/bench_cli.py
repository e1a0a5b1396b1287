"""Start-up time of the ``repac`` command with every plugin of this repository installed.

``repac --help`` and ``repac skills list`` load every installed plugin (they must, to list
its commands and skills) but should import no simulator, renderer or planner: plugins
register cheaply and import heavy modules when a skill, robot or backend is first used.
``repac market search`` loads no plugin and reads only the catalogue (an empty marketplace
folder here). Building the parser imports only argparse-level code: every handler imports
its own modules when it runs.

Baselines, measured in the same run: ``python -c pass`` (the interpreter alone) and
``pytest --version`` (a plugin host of similar size). Each figure is the best of
``REPEAT`` interleaved runs (noise on a shared machine only adds time). Target: each
``repac`` command <= 0.35 s, and the modules it imports include no MuJoCo, dm_control,
scipy, tarski or planner.

    python bench/bench_cli.py
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time

REPEAT = 11
TARGET = 0.35  # s
HEAVY = ("mujoco", "dm_control", "scipy", "tarski", "pyperplan", "driver", "meshcat", "numpy")

COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "pytest --version": [sys.executable, "-m", "pytest", "--version"],
    "repac --help": [sys.executable, "-m", "repac_core", "--help"],
    "repac skills list": [sys.executable, "-m", "repac_core", "skills", "list"],
    "repac market search": [sys.executable, "-m", "repac_core", "market", "search", "brick", "--index", "INDEX"],
}
MEASURED = ("repac --help", "repac skills list", "repac market search")


def _cpu() -> float:
    used = resource.getrusage(resource.RUSAGE_CHILDREN)
    return used.ru_utime + used.ru_stime


def _once(argv: list[str]) -> tuple[float, float]:
    """Wall time and CPU time (user + system: what a loaded machine inflates least) of one run."""
    start, cpu = time.perf_counter(), _cpu()
    subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # search: exit 1, no hit
    return time.perf_counter() - start, _cpu() - cpu


def heavy_imports(words: list[str]) -> list[str]:
    """The heavy top-level packages ``repac WORDS`` imports (read off ``-X importtime``)."""
    done = subprocess.run([sys.executable, "-X", "importtime", "-m", "repac_core", *words],
                          capture_output=True, text=True)
    names = {line.rsplit("|", 1)[-1].strip().split(".")[0] for line in done.stderr.splitlines()
             if line.startswith("import time:")}
    return sorted(n for n in names if n in HEAVY)


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="repac-bench-index-") as index:
        COMMANDS["repac market search"][-1] = index
        return _measure()


def _measure() -> int:
    env_note = "MUJOCO_GL unset" if "MUJOCO_GL" not in os.environ else f"MUJOCO_GL={os.environ['MUJOCO_GL']}"
    best = dict.fromkeys(COMMANDS, float("inf"))
    cpu = dict.fromkeys(COMMANDS, float("inf"))
    for _ in range(REPEAT):
        for name, argv in COMMANDS.items():
            wall, used = _once(argv)
            best[name], cpu[name] = min(best[name], wall), min(cpu[name], used)
    base, host = best["python -c pass"], best["pytest --version"]
    print(f"start-up, best of {REPEAT} interleaved runs ({env_note}; wall time, then CPU time):")
    print(f"  python -c pass      {base:6.3f} s  cpu {cpu['python -c pass']:5.3f} s  (baseline: the interpreter)")
    print(f"  pytest --version    {host:6.3f} s  cpu {cpu['pytest --version']:5.3f} s  (baseline: a plugin host)")
    ok = True
    for name in MEASURED:
        figure = best[name]
        heavy = heavy_imports(COMMANDS[name][3:])
        ok &= figure <= TARGET and not heavy
        print(f"  {name:<19} {figure:6.3f} s  cpu {cpu[name]:5.3f} s  = {figure / host:4.2f}x pytest --version "
              f"({cpu[name] / cpu['pytest --version']:4.2f}x in cpu), "
              f"{figure / base:4.1f}x python; target <= {TARGET} s: {'PASS' if figure <= TARGET else 'MISS'}; "
              f"heavy imports: {', '.join(heavy) or 'none'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

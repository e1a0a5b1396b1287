"""Start-up discovery and registration of 100 installed skill distributions.

Set-up (cached under /tmp, keyed by a hash of the generator below): 100 tiny
plugin distributions, each its own pyproject with an entry point in the group
``repac`` naming a module whose ``repac_register_skills`` hookimpl registers one
``PrimitiveSkill`` with a valid ``SkillDescription``; each declares
``repac>=0.1,<1`` like the real plugins. They go into a fresh venv together with
``/work/main`` (non-editable; reinstalled whenever ``repac_core`` changes).

Measured, in that venv, each in a fresh subprocess with ``repac_core`` already
imported before the clock starts (so only discovery and registration count, not
interpreter start-up or the core's own import):

- repac: ``SkillsManager().load()``;
- baseline: ``importlib.metadata.entry_points(group="repac")`` plus ``ep.load()``
  of every entry point (importing the modules they name).

7 subprocess runs of each, interleaved; the figure is the median.
Target: repac <= 1.5x the baseline. ``--profile`` prints a cProfile of one repac load.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _timing import verdict

ROOT = Path(__file__).resolve().parents[1]
COUNT = 100
RUNS = 7
MAX_RATIO = 1.5

PYPROJECT = """\
[build-system]
requires = ["setuptools>=77"]
build-backend = "setuptools.build_meta"

[project]
name = "repac-bench-skill-{i:03d}"
version = "0.1.0"
description = "Benchmark skill {i}"
requires-python = ">=3.11"
dependencies = ["repac>=0.1,<1"]

[project.entry-points.repac]
bench_skill_{i:03d} = "repac_bench_skill_{i:03d}.plugin"

[tool.setuptools.packages.find]
include = ["repac_bench_skill_{i:03d}*"]
"""

PLUGIN = '''\
"""Benchmark plugin {i}: registers one primitive skill."""

from repac_core import Param, PrimitiveSkill, SkillDescription, hookimpl


class BenchSkill{i:03d}(PrimitiveSkill):
    description = SkillDescription(
        name="bench_skill_{i:03d}",
        description="benchmark skill number {i}",
        parameters=(Param("duration", "float", unit="s", default=0.0),),
        results=(Param("waited", "float", unit="s"),),
    )

    def on_completing(self):
        self.results["waited"] = self.parameters["duration"]


@hookimpl
def repac_register_skills(register):
    register(BenchSkill{i:03d})
'''

#: Run in the bench venv: times one mode and prints JSON.
PROBE = """\
import json, sys, time
import repac_core
from repac_core import SkillsManager
import importlib.metadata as metadata

mode = sys.argv[1]
if mode == "repac":
    start = time.perf_counter()
    manager = SkillsManager()
    report = manager.load()
    seconds = time.perf_counter() - start
    count, ok = len(manager.skills), report.ok
elif mode == "baseline":
    start = time.perf_counter()
    modules = [ep.load() for ep in metadata.entry_points(group="repac")]
    seconds = time.perf_counter() - start
    count, ok = len(modules), True
else:  # profile
    import cProfile, pstats
    profile = cProfile.Profile()
    profile.enable()
    SkillsManager().load()
    profile.disable()
    pstats.Stats(profile, stream=sys.stderr).sort_stats("cumulative").print_stats(30)
    seconds, count, ok = 0.0, 0, True
print(json.dumps({"seconds": seconds, "count": count, "ok": ok,
                  "distributions": sum(1 for _ in metadata.distributions())}))
"""


def generator_key() -> str:
    """A hash of everything that shapes the generated venv except the core itself."""
    text = "\n".join((PYPROJECT, PLUGIN, str(COUNT), sys.version, inspect.getsource(build_venv)))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def core_key() -> str:
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes())
    for path in sorted((ROOT / "repac_core").rglob("*.py")):
        digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()[:12]


def write_distributions(src: Path) -> list[Path]:
    paths = []
    for i in range(COUNT):
        dist = src / f"repac-bench-skill-{i:03d}"
        package = dist / f"repac_bench_skill_{i:03d}"
        package.mkdir(parents=True)
        (dist / "pyproject.toml").write_text(PYPROJECT.format(i=i))
        (package / "__init__.py").write_text("")
        (package / "plugin.py").write_text(PLUGIN.format(i=i))
        paths.append(dist)
    return paths


def pip(python: Path, *args: str) -> None:
    subprocess.run([str(python), "-m", "pip", "install", "-q", *args], check=True)


def build_venv(home: Path) -> Path:
    """Create ``home/venv`` with the core and the 100 plugin distributions."""
    work = Path(tempfile.mkdtemp(dir=home.parent, prefix=home.name + ".tmp"))
    subprocess.run([sys.executable, "-m", "venv", str(work / "venv")], check=True)
    python = work / "venv" / "bin" / "python"
    pip(python, "setuptools>=77", "pluggy", "pyyaml", "packaging")
    dists = write_distributions(work / "src")
    pip(python, "--no-build-isolation", "--no-deps", str(ROOT), *map(str, dists))
    (work / "core-key").write_text(core_key())
    work.rename(home)  # only a complete venv gets the cache's name
    return home / "venv" / "bin" / "python"


def bench_python() -> Path:
    """The cached venv's python, built or brought up to date with the core first."""
    home = Path(tempfile.gettempdir()) / f"repac-bench-discovery-{generator_key()}"
    python = home / "venv" / "bin" / "python"
    if not python.exists():
        shutil.rmtree(home, ignore_errors=True)
        started = time.perf_counter()
        print(f"building the benchmark venv in {home} (once) ...", flush=True)
        python = build_venv(home)
        print(f"  built in {time.perf_counter() - started:.0f} s", flush=True)
    elif (home / "core-key").read_text() != core_key():
        print("repac_core changed: reinstalling the core into the benchmark venv ...", flush=True)
        pip(python, "--no-build-isolation", "--no-deps", "--force-reinstall", str(ROOT))
        (home / "core-key").write_text(core_key())
    return python


def probe(python: Path, mode: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("REPAC_DISABLE_PLUGINS", "PYTHONPATH")}
    result = subprocess.run([str(python), "-I", "-c", PROBE, mode], capture_output=True, text=True,
                            env=env, cwd=tempfile.gettempdir(), check=False)
    if result.returncode != 0:
        raise RuntimeError(f"{mode} probe failed:\n{result.stderr}")
    if mode == "profile":
        print(result.stderr)
    return json.loads(result.stdout)


def timed(python: Path, mode: str, expected: int) -> dict:
    data = probe(python, mode)
    if data["count"] != expected or not data["ok"]:
        raise RuntimeError(f"{mode}: found {data['count']} (ok={data['ok']}), expected {expected}")
    return data


def main() -> None:
    python = bench_python()
    if "--profile" in sys.argv[1:]:
        probe(python, "profile")
    samples: dict[str, list[float]] = {"repac": [], "baseline": []}
    for mode in samples:  # warm up: the venv's files into the page cache
        timed(python, mode, COUNT)
    for _ in range(RUNS):  # interleaved, so that drift on the machine hits both alike
        for mode, times in samples.items():
            data = timed(python, mode, COUNT)
            times.append(data["seconds"])
    repac_samples, base_samples = samples["repac"], samples["baseline"]
    repac, base = statistics.median(repac_samples), statistics.median(base_samples)
    distributions = data["distributions"]
    ratio = repac / base
    print(f"bench_discovery: start-up discovery + registration of {COUNT} skill distributions "
          f"({distributions} distributions in the venv)")
    print(f"  each in a fresh subprocess, repac_core imported before the clock; median of {RUNS}, ms")
    print(f"  SkillsManager().load()                  {repac * 1e3:8.1f} ms  "
          f"(samples {', '.join(f'{s * 1e3:.1f}' for s in repac_samples)})")
    print(f"  entry_points(group='repac') + ep.load() {base * 1e3:8.1f} ms  "
          f"(samples {', '.join(f'{s * 1e3:.1f}' for s in base_samples)})")
    print(f"  repac / baseline = {ratio:.2f}x  (target <= {MAX_RATIO}x)")
    print(verdict(ratio <= MAX_RATIO, f"discovery <= {MAX_RATIO}x the entry-points baseline ({ratio:.2f}x)"))


if __name__ == "__main__":
    main()

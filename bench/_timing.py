"""Timing helpers shared by the benchmarks in this folder (not a benchmark itself)."""

from __future__ import annotations

import gc
import statistics
import time
from collections.abc import Callable


def per_unit(run: Callable[[int], object], units: int, repeat: int = 7) -> float:
    """Best-of-``repeat`` seconds per unit of ``run(units)``, with the GC off while timed.

    The minimum is the least disturbed sample (as ``timeit`` argues): noise on a
    shared machine only ever adds time.
    """
    samples = []
    for _ in range(repeat):
        gc.collect()
        gc.disable()
        try:
            start = time.perf_counter()
            run(units)
            samples.append(time.perf_counter() - start)
        finally:
            gc.enable()
    return min(samples) / units


def median_of(run: Callable[[], float], repeat: int = 5) -> tuple[float, list[float]]:
    """The median of ``repeat`` calls of ``run`` (each returns a duration), and all samples."""
    samples = [run() for _ in range(repeat)]
    return statistics.median(samples), samples


def verdict(ok: bool, text: str) -> str:
    """The closing ``PASS``/``MISS`` line of one target."""
    return f"{'PASS' if ok else 'MISS'} {text}"

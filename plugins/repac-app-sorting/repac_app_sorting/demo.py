"""``repac demo --app sorting``: order picking at stage 2, then stage 3, on fresh scenes.

Stage 2 fills the orders from a plan naming objects, stage 3 from the mission
"every open order is complete"; both look for the bricks with the camera first and
are judged in the simulation (every ordered brick in its compartment, no other
brick moved). The exit code is the highest of the stages' (1 FAIL, 2 bad input).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .data import Files, find_data_folder
from .run import DEFAULT_STATE, run_sorting


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--stage", type=int, choices=(2, 3), default=None,
                        help="2: the order plan naming objects; 3: the mission planned and executed; "
                             "default: both, each on a fresh scene")
    parser.add_argument("--order", metavar="PATH", help="the order file (default: the domain's orders/example.yaml)")
    parser.add_argument("--seed", type=int, default=0, help="scene seed: where the bricks lie (default 0)")
    parser.add_argument("--state", metavar="PATH", default=DEFAULT_STATE,
                        help=f"blackboard file (SQLite; default ./{DEFAULT_STATE}, made afresh every run)")
    parser.add_argument("--backend", help="planner backend at stage 3 (default: the configuration's)")
    parser.add_argument("--timeout", type=float, help="planner timeout at stage 3, s")
    parser.add_argument("--data-dir", help="the order-picking domain folder (default: $REPAC_SORTING_DATA, else the "
                                           "copy this package carries)")


def handler(manager: Any, args: argparse.Namespace) -> int:
    files = Files(Path(args.data_dir) if args.data_dir else find_data_folder())
    order = Path(args.order) if args.order else files.example_order
    stages = [args.stage] if args.stage else [2, 3]
    codes = []
    for stage in stages:
        if len(stages) > 1:
            print(f"\n=== order picking, stage {stage} ===", flush=True)
        codes.append(run_sorting(manager, files, order, stage, Path(args.state), args.seed, args.backend,
                                 args.timeout))
    if len(stages) > 1:
        print("\n" + "; ".join(f"stage {s}: {'PASS' if c == 0 else f'FAIL (exit {c})'}"
                               for s, c in zip(stages, codes, strict=True)), flush=True)
    return max(codes)

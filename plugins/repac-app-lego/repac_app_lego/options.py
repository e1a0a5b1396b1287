"""The stage-3 run's command-line options, for ``python -m repac_app_lego.stage3`` and ``repac demo``.

Kept free of heavy imports: the LEGO application's ``repac demo`` declares these on
every ``repac`` start.
"""

from __future__ import annotations

import argparse
from typing import Any

#: Defaults of the stage-3 run, by option (also for callers that build their own namespace).
STAGE3_DEFAULTS: dict[str, Any] = {"seed": 0, "filled": 2, "extra": 1, "backend": "fast_downward",
                                   "timeout": 60.0, "attempts": 3, "plans": None}


def add_stage3_run_options(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """The scene and planner options of the stage-3 run (every key of :data:`STAGE3_DEFAULTS`)."""
    d = STAGE3_DEFAULTS
    parser.add_argument("--seed", type=int, default=d["seed"],
                        help=f"scene seed: dropped bricks and filled slots (default {d['seed']})")
    parser.add_argument("--filled", type=int, default=d["filled"],
                        help=f"storage slots filled at the start (default {d['filled']} of 8)")
    parser.add_argument("--extra", type=int, default=d["extra"],
                        help=f"bricks dropped beyond what the storage lacks (default {d['extra']})")
    parser.add_argument("--backend", default=d["backend"], help=f"planner backend (default {d['backend']})")
    parser.add_argument("--timeout", type=float, default=d["timeout"],
                        help=f"planner timeout, s (default {d['timeout']:g})")
    parser.add_argument("--attempts", type=int, default=d["attempts"],
                        help=f"plan-and-run attempts of the mission (default {d['attempts']})")
    parser.add_argument("--plans", metavar="DIR", default=d["plans"],
                        help="where the PDDL files are written and kept (default: a temp folder, removed "
                             "when the run ends)")

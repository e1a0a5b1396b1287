"""Fig. 6 across applications: what order picking reuses unchanged from the LEGO application."""

from __future__ import annotations

from pathlib import Path

from repac_core.cli import main as repac_main

DOMAINS = Path(__file__).resolve().parents[3] / "domains"
LEGO = [DOMAINS / "lego" / p for p in ("products", "stage2/plans", "stage3/survey.yaml", "stage3/look.yaml",
                                       "planning/domain.pddl")]
SORTING = [DOMAINS / "sorting" / p for p in ("plans", "survey.yaml", "look.yaml", "planning/domain.pddl")]


def test_repac_skills_reuse_says_what_the_second_application_reused_and_added(manager, capsys) -> None:
    args = ["skills", "reuse", "lego=" + ",".join(map(str, LEGO)), "sorting=" + ",".join(map(str, SORTING))]
    assert repac_main(args) == 0
    out = capsys.readouterr().out
    assert ("sorting: reused detect_bricks, grip, move_joints, move_linear, move_to_pose, pick_brick, place_brick; "
            "new assign_item") in out
    assert "sorting         8       7    1  " in out and "88% reused" in out

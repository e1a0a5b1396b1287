"""``repac demo --stage 2/3 --replay PATH.html``: a self-contained page with the run animated."""

from __future__ import annotations

import base64
import re

import pytest
from repac_core.cli import main as repac_main

from repac_app_lego.demo import replay_path
from repac_app_lego.viewing import external_urls

pytestmark = pytest.mark.timeout(300)


def animation(html: str) -> dict[str, list[dict]]:
    """The replay's meshcat animation in the page: each body's position keys (frame, value)."""
    import umsgpack

    for text in re.findall(r"base64,([A-Za-z0-9+/=]+)", html):
        packed = base64.b64decode(text)
        if b"set_animation" in packed[:40]:
            command = umsgpack.unpackb(packed)
            return {a["path"].rsplit("/", 1)[-1]: next(t["keys"] for t in a["clip"]["tracks"]
                                                       if t["name"] == ".position")
                    for a in command["animations"]}
    return {}


def moved(keys: list[dict]) -> float:
    """How far a body got from where its animation starts (m)."""
    start = keys[0]["value"]
    return max(sum((a - b) ** 2 for a, b in zip(k["value"], start, strict=True)) ** 0.5 for k in keys)


@pytest.mark.parametrize("stage", [2, 3])
def test_the_stage_2_and_3_replays_are_self_contained_pages_with_the_run_animated(stage, tmp_path, capsys) -> None:
    pytest.importorskip("meshcat")
    replay = tmp_path / f"stage{stage}.html"
    state = tmp_path / f"stage{stage}.sqlite"
    args = ["demo", "--stage", str(stage), "--state", str(state), "--replay", str(replay)]
    assert repac_main(args + (["--fresh", "--product", "stairs"] if stage == 2 else ["--seed", "4"])) == 0
    out = capsys.readouterr().out
    frames = int(re.search(rf"replay saved to {re.escape(str(replay))} \((\d+) frames\) "
                           r"\(self-contained: no network URLs\)", out).group(1))
    html = replay.read_text(encoding="utf-8")
    assert "<html" in html[:2000].lower() and external_urls(html) == [] and "https://" not in html
    tracks = animation(html)
    assert frames > 100 and {len(keys) for keys in tracks.values()} == {frames}
    bricks = {name: moved(keys) for name, keys in tracks.items() if name.startswith("brick")}
    arm = {name: moved(keys) for name, keys in tracks.items() if not name.startswith(("brick", "tray"))}
    assert max(bricks.values()) > 0.05, bricks  # a brick was carried (stairs: 27 cm; stage 3 into the storage)
    assert max(arm.values()) > 0.1, arm  # and the arm moved: physics frames, not only the record's poses


def test_all_three_stages_in_a_row_write_one_replay_each() -> None:
    assert replay_path("out/run.html", 2) == "out/run-stage2.html"
    assert replay_path("run", 3) == "run-stage3.html"

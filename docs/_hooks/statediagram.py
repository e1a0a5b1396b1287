"""The skill state diagram as SVG, drawn from :mod:`repac_core.states` (no JavaScript, no CDN).

Only the layout (where each state sits) is written here; the states, the edges and
their labels come from ``TRANSITIONS`` and ``ROUTINE_DONE``. A command that many
states accept (stop, abort) is drawn once, from a note listing those states. A
state missing from the layout fails the build.
"""

from __future__ import annotations

import math
from html import escape

from repac_core.states import ACTING, ROUTINE_DONE, TRANSITIONS, WAITING, State

#: (column, row) of each state.
LAYOUT: dict[str, tuple[float, float]] = {
    "RESETTING": (2, 0),
    "IDLE": (0, 1), "STARTING": (1, 1), "EXECUTE": (2, 1), "COMPLETING": (3, 1), "COMPLETE": (4, 1),
    "HOLDING": (1, 2), "HELD": (2, 2), "UNHOLDING": (3, 2),
    "STOPPING": (1.5, 3.2), "STOPPED": (2.5, 3.2), "CLEARING": (3.5, 3.2),
    "ABORTING": (1.5, 4.2), "ABORTED": (2.5, 4.2),
}
#: Edges drawn as curves through this control point (column, row) instead of straight.
BENDS: dict[tuple[str, str], tuple[float, float]] = {("STOPPED", "RESETTING"): (4.6, 2.4)}
#: Commands accepted from more states than this are drawn from a note, not one arrow each.
MANY = 3
W, H, DX, DY, X0, Y0 = 112, 34, 150, 80, 70, 30


def _centre(col: float, row: float) -> tuple[float, float]:
    return X0 + DX * col, Y0 + DY * row


def _to_border(x: float, y: float, fx: float, fy: float) -> tuple[float, float]:
    """The point where the line from (fx, fy) to the box centred at (x, y) meets the box."""
    dx, dy = fx - x, fy - y
    if dx == dy == 0:
        return x, y
    scale = min((W / 2 + 4) / abs(dx) if dx else math.inf, (H / 2 + 4) / abs(dy) if dy else math.inf)
    return x + dx * scale, y + dy * scale


def _edge(a: tuple[float, float], b: tuple[float, float], label: str, kind: str,
          bend: tuple[float, float] | None) -> str:
    via = _centre(*bend) if bend else None
    start = _to_border(*a, *(via or b))
    end = _to_border(*b, *(via or a))
    if via:
        path = f"M{start[0]:.1f},{start[1]:.1f} Q{via[0]:.1f},{via[1]:.1f} {end[0]:.1f},{end[1]:.1f}"
        mx, my = (start[0] + 2 * via[0] + end[0]) / 4, (start[1] + 2 * via[1] + end[1]) / 4
    else:
        path = f"M{start[0]:.1f},{start[1]:.1f} L{end[0]:.1f},{end[1]:.1f}"
        mx, my = (start[0] + end[0]) / 2, (start[1] + end[1]) / 2
    return (f'<path class="{kind}" d="{path}" marker-end="url(#arrow-{kind})"/>'
            f'<text class="label {kind}" x="{mx + 4:.1f}" y="{my - 4:.1f}">{escape(label)}</text>')


def _box(name: str, x: float, y: float) -> str:
    state = State(name)
    kind = "both" if state in ACTING and state in WAITING else "acting" if state in ACTING else "waiting"
    return (f'<rect class="{kind}" x="{x - W / 2:.1f}" y="{y - H / 2:.1f}" width="{W}" height="{H}" rx="8"/>'
            f'<text class="state" x="{x:.1f}" y="{y + 5:.1f}">{name}</text>')


def svg() -> str:
    missing = [str(s) for s in State if str(s) not in LAYOUT]
    if missing:
        raise ValueError(f"docs/_hooks/statediagram.py: no place in LAYOUT for state(s) {', '.join(missing)}")
    centres = {name: _centre(*place) for name, place in LAYOUT.items()}
    parts = [_box(name, *xy) for name, xy in centres.items()]
    for source, target in ROUTINE_DONE.items():
        parts.append(_edge(centres[str(source)], centres[str(target)], "done", "done",
                           BENDS.get((str(source), str(target)))))
    groups: dict[tuple[str, str], list[str]] = {}
    for (state, command), target in TRANSITIONS.items():
        groups.setdefault((str(command), str(target)), []).append(str(state))
    notes = 0
    for (command, target), sources in groups.items():
        if len(sources) <= MANY:
            for source in sources:
                parts.append(_edge(centres[source], centres[target], command, "command",
                                   BENDS.get((source, target))))
            continue
        others = [str(s) for s in State if str(s) not in sources]
        text = f"from any state but {', '.join(others)}" if len(others) < len(sources) else \
            f"from {', '.join(sources)}"
        x, y = centres[target][0] - DX * 1.1, centres[target][1]
        parts.append(f'<text class="note" x="{X0 - W / 2:.1f}" y="{y - 24:.1f}">'
                     f'{escape(command)}: {escape(text)}</text>')
        parts.append(_edge((x, y), centres[target], "", "command", None))
        notes += 1
    width = X0 + DX * max(c for c, _ in LAYOUT.values()) + W
    height = Y0 + DY * max(r for _, r in LAYOUT.values()) + H + 10
    style = """
      rect.waiting { fill: #e8eaf6; stroke: #3949ab; stroke-width: 1.5 }
      rect.acting { fill: #fff; stroke: #3949ab; stroke-width: 1.5; stroke-dasharray: 5 3 }
      rect.both { fill: #e8eaf6; stroke: #3949ab; stroke-width: 1.5; stroke-dasharray: 5 3 }
      text { font-family: sans-serif; font-size: 12px }
      text.state { text-anchor: middle; font-weight: bold; font-size: 12px }
      text.label { font-size: 11px; fill: #555 } text.label.command { fill: #c62828 }
      text.note { font-size: 11px; fill: #c62828 }
      path { fill: none; stroke-width: 1.3 } path.done { stroke: #555 } path.command { stroke: #c62828 }
    """
    markers = "".join(
        f'<marker id="arrow-{k}" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" '
        f'orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" style="fill:{c};stroke:none"/></marker>'
        for k, c in (("done", "#555"), ("command", "#c62828")))
    legend = (f'<text class="note" x="{width - 370:.1f}" y="{height - 6:.1f}" style="fill:#333">'
              "filled: waiting state; dashed: acting state; both: EXECUTE</text>")
    return (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width:.0f} {height:.0f}" '
            f'width="{width:.0f}" height="{height:.0f}"><style>{style}</style><defs>{markers}</defs>'
            + "".join(parts) + legend + "</svg>\n")

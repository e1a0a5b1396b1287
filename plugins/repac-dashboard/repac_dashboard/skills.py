"""The installed skills: load report (what loaded, what did not and why) and descriptions.

Names, reasons and descriptions come from installed packages, many of them from the
marketplace: every text goes through the core's :func:`~repac_core.market.text.printable`
(no escape or control character) before it is HTML-escaped into the page.
"""

from __future__ import annotations

import html
from typing import Any

import ipywidgets as W
from repac_core.market.text import printable
from repac_core.showing import format_description


def _escape(text: object) -> str:
    return html.escape(printable(text))


def _table(rows: list[tuple[str, ...]], header: tuple[str, ...], css_class: str) -> str:
    head = "".join(f"<th style='text-align:left;padding:2px 8px'>{_escape(h)}</th>" for h in header)
    body = []
    for row in rows:
        failed = "failed" in row
        style = " style='color:#b00020'" if failed else ""
        body.append(f"<tr{style}>" + "".join(f"<td style='padding:2px 8px'>{_escape(c)}</td>"
                                             for c in row) + "</tr>")
    return f"<table class='{css_class}'><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


class SkillsView:
    """``SkillsView(manager).widget``: the load report as a table and one skill's description."""

    def __init__(self, manager: Any) -> None:
        self.manager = manager
        report = manager.report if manager.report.rows else manager.load()
        rows = [(r.kind, r.name, r.distribution, r.version, r.status, r.reason) for r in report.rows]
        self.report = W.HTML(_table(rows, ("kind", "name", "distribution", "version", "status", "reason"),
                                    "repac-load-report"))
        names = sorted(manager.skills)
        self.choose = W.Dropdown(options=names, value=names[0] if names else None, description="skill")
        self.description = W.HTML()
        self.choose.observe(lambda change: self._show(change["new"]), names="value")
        self._show(self.choose.value)
        failures = len(report.failures)
        summary = W.HTML(f"<b>{len(names)} skills loaded</b>" + (
            f", <span style='color:#b00020'>{failures} problem(s)</span>" if failures else ", no problems"))
        self.widget = W.VBox([summary, self.report, self.choose, self.description],
                             layout=W.Layout(overflow="auto"))
        self.widget.add_class("repac-skills")

    def _show(self, name: str | None) -> None:
        if not name:
            self.description.value = "<i>no skills installed</i>"
            return
        text = format_description(self.manager.describe(name))
        entry = self.manager.skills[name]
        origin = f"{entry.plugin.distribution} {entry.plugin.version}".strip()
        self.description.value = (f"<div class='repac-skill-description'><small>from {_escape(origin)}</small>"
                                  f"<pre style='font-size:11px;line-height:1.25'>{_escape(text)}</pre></div>")

"""The whole dashboard: the cell view and the task panel side by side, skills, blackboard and KB in tabs."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import ipywidgets as W

from .board import BlackboardView, KBView
from .cellview import CellView
from .dispatch import UiDispatcher
from .skills import SkillsView
from .tasks import TaskPanel
from .timeline_view import TimelineView


class Dashboard:
    """``Dashboard(app, cell=..., plans=..., missions=...)``; display it with ``dash.widget``
    (or as the last expression of a cell).

    Parts present depend on the application's stage: the blackboard view needs a
    ``blackboard`` service, the KB view a ``knowledge_base``; the cell view needs a
    cell (``view=False`` leaves it out, ``pace`` paces the view to real time, ``transport``
    is how its scene reaches the browser: ``"widget"`` over the Jupyter connection, the
    default, or ``"iframe"`` from a meshcat server on 127.0.0.1, see :class:`CellView`).
    The Timeline tab shows and replays the tasks of the execution record (``record``:
    its SQLite file, default the application's own record, if it keeps one).
    """

    def __init__(self, app: Any, cell: Any = None, plans: Mapping[str, Any] | None = None,
                 missions: Mapping[str, Any] | None = None, view: bool = True, pace: float = 1.0,
                 transport: str = "widget", record: str | Path | None = None) -> None:
        self.app = app
        self.ui = UiDispatcher()
        self.skills = SkillsView(app.manager)
        self.tasks = TaskPanel(app, plans, missions, self.ui)
        self.cell_view = CellView(cell, pace=pace, transport=transport) if (cell is not None and view) else None
        binding = app.services.get("blackboard")
        self.board = BlackboardView(binding.board, self.ui) if binding is not None else None
        kb = app.services.get("knowledge_base")
        self.kb = KBView(kb, self.ui) if kb is not None else None
        recorder = getattr(app, "record", None)
        record = record or (recorder.path if recorder is not None else None)
        self.timeline = TimelineView(record, self.cell_view) if record is not None else None
        tabs = [("Task", self.tasks.widget), ("Skills", self.skills.widget)]
        if self.board:
            tabs.append(("Blackboard", self.board.widget))
        if self.kb:
            tabs.append(("Knowledge base", self.kb.widget))
        if self.timeline:
            tabs.append(("Timeline", self.timeline.widget))
        self.tab = W.Tab(children=[w for _, w in tabs])
        for index, (title, _) in enumerate(tabs):
            self.tab.set_title(index, title)
        self.tab.observe(self._tab_chosen, names="selected_index")
        stage = getattr(getattr(app, "config", None), "stage", 1)
        header = W.HTML(f"<h3 style='margin:4px 0'>repac dashboard &middot; expansion stage {stage}</h3>")
        if self.cell_view is not None:
            body = W.HBox([W.Box([self.cell_view.widget], layout=W.Layout(width="45%")),
                           W.Box([self.tab], layout=W.Layout(width="55%"))])
        else:
            body = self.tab
        self.widget = W.VBox([header, body])
        self.widget.add_class("repac-dashboard")

    def _tab_chosen(self, change: Any) -> None:
        """Opening the Timeline tab lists the tasks recorded since."""
        if self.timeline is not None and change["new"] == len(self.tab.children) - 1:
            self.timeline.refresh()

    def _ipython_display_(self) -> None:
        from IPython.display import display

        display(self.widget)

    def close(self) -> None:
        self.tasks.close()
        for part in (self.timeline, self.board, self.kb, self.cell_view):
            if part is not None:
                part.close()

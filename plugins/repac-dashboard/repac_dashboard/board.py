"""Blackboard and knowledge-base views, updated live from ``board.subscribe``.

Changes are committed on whichever thread writes (mostly the robot's); the views
only note that something changed and redraw on the UI thread through the
dispatcher (coalesced: one redraw for a burst of transactions).
"""

from __future__ import annotations

import html
import json
from collections import defaultdict
from typing import Any

import ipywidgets as W
from repac_core import RepacError

from .dispatch import UiDispatcher


def _value(value: Any) -> str:
    if isinstance(value, list | tuple) and value and all(isinstance(v, float | int) and not isinstance(v, bool)
                                                          for v in value):
        return "[" + ", ".join(f"{v:.4g}" for v in value) + "]"
    return json.dumps(value, default=str) if not isinstance(value, str) else value


class BlackboardView:
    """``BlackboardView(board).widget``: objects by type, live; select one to edit its parameters.

    Edits are blackboard transactions (``board.update``/``add``/``remove``): the
    knowledge base and every other subscriber see them like any skill's write.
    """

    def __init__(self, board: Any, dispatcher: UiDispatcher | None = None, max_rows: int = 200) -> None:
        self.board = board
        self.ui = dispatcher or UiDispatcher()
        self.max_rows = max_rows
        self.changes_seen = 0
        self.type_filter = W.Dropdown(options=["(all)"], value="(all)", description="type")
        self.type_filter.observe(lambda _c: self.refresh(), names="value")
        self.table = W.HTML(layout=W.Layout(max_height="320px", overflow="auto"))
        self.table.add_class("repac-blackboard")
        self.summary = W.HTML()
        self.object_id = W.Combobox(placeholder="object id", description="object", ensure_option=False)
        self.object_id.observe(lambda c: self._load(c["new"]), names="value")
        self.object_type = W.Text(placeholder="type (for Add)", layout=W.Layout(width="180px"))
        self.parameters = W.Textarea(placeholder='{"parameter": value, ...}', layout=W.Layout(width="100%",
                                                                                            height="90px"))
        self.parameters.add_class("repac-board-editor")
        self.buttons = {}
        for key, label, style in (("update", "Update", "primary"), ("add", "Add", ""), ("remove", "Remove", "danger")):
            button = W.Button(description=label, button_style=style, layout=W.Layout(width="80px"))
            button.add_class(f"repac-board-{key}")
            button.on_click(lambda _b, key=key: self._edit(key))
            self.buttons[key] = button
        self.message = W.HTML()
        self.widget = W.VBox([W.HBox([self.type_filter, self.summary]), self.table,
                              W.HBox([self.object_id, self.object_type, *self.buttons.values()]),
                              self.parameters, self.message])
        self.widget.add_class("repac-blackboard-view")
        self._unsubscribe = board.subscribe(self._on_changes)
        self.refresh()

    def _on_changes(self, changes: list[Any]) -> None:
        self.changes_seen += len(changes)
        self.ui.call(("board", id(self)), self.refresh)

    def refresh(self) -> None:
        objects = list(self.board)
        types = sorted({o.type for o in objects})
        if list(self.type_filter.options) != ["(all)", *types]:
            current = self.type_filter.value
            self.type_filter.options = ["(all)", *types]
            self.type_filter.value = current if current in types else "(all)"
        wanted = self.type_filter.value
        shown = [o for o in objects if wanted == "(all)" or o.type == wanted]
        rows = []
        for obj in shown[: self.max_rows]:
            params = "; ".join(f"<b>{html.escape(k)}</b>={html.escape(_value(v))}" for k, v in obj.parameters.items())
            rows.append(f"<tr><td style='padding:1px 6px'><code>{html.escape(obj.id)}</code></td>"
                        f"<td style='padding:1px 6px'>{html.escape(obj.type)}</td>"
                        f"<td style='padding:1px 6px;font-size:11px'>{params}</td></tr>")
        more = f"<tr><td colspan=3>... {len(shown) - self.max_rows} more</td></tr>" if len(shown) > self.max_rows else ""
        self.table.value = ("<table><thead><tr><th align=left>id</th><th align=left>type</th>"
                            f"<th align=left>parameters</th></tr></thead><tbody>{''.join(rows)}{more}</tbody></table>")
        self.summary.value = (f"<span class='repac-board-summary'>{len(objects)} objects, "
                              f"{self.changes_seen} changes seen live</span>")
        self.object_id.options = tuple(o.id for o in objects)

    def _load(self, object_id: str) -> None:
        obj = self.board.find(object_id)
        if obj is not None:
            self.object_type.value = obj.type
            self.parameters.value = json.dumps(obj.to_dict()["parameters"], indent=1, default=str)

    def _edit(self, what: str) -> None:
        try:
            object_id = self.object_id.value.strip()
            if not object_id:
                raise RepacError("name the object (its id) first")
            if what == "remove":
                self.board.remove(object_id)
            else:
                params = json.loads(self.parameters.value or "{}")
                if not isinstance(params, dict):
                    raise RepacError("parameters must be a JSON object")
                if what == "add":
                    self.board.add(object_id, self.object_type.value.strip(), **params)
                else:
                    self.board.update(object_id, **params)
            self.message.value = f"<span style='color:#2e7d32'>{what}d {html.escape(object_id)}</span>"
        except (RepacError, ValueError, TypeError) as error:
            self.message.value = f"<span style='color:#b00020'>{html.escape(f'{type(error).__name__}: {error}')}</span>"
        self.refresh()

    def close(self) -> None:
        self._unsubscribe()


class KBView:
    """``KBView(kb).widget``: the knowledge base's current atoms, grouped by predicate, live."""

    def __init__(self, kb: Any, dispatcher: UiDispatcher | None = None) -> None:
        self.kb = kb
        self.ui = dispatcher or UiDispatcher()
        self.filter = W.Text(placeholder="filter, e.g. location-filled", description="filter")
        self.filter.observe(lambda _c: self.refresh(), names="value")
        self.summary = W.HTML()
        self.atoms = W.HTML(layout=W.Layout(max_height="320px", overflow="auto"))
        self.atoms.add_class("repac-kb")
        self.widget = W.VBox([W.HBox([self.filter, self.summary]), self.atoms])
        self.widget.add_class("repac-kb-view")
        self._unsubscribe = kb.board.subscribe(lambda _changes: self.ui.call(("kb", id(self)), self.refresh))
        self.refresh()

    def refresh(self) -> None:
        atoms = sorted(self.kb.atoms)
        text = self.filter.value.strip()
        by_predicate: dict[str, list[str]] = defaultdict(list)
        for atom in atoms:
            literal = "(" + " ".join(atom) + ")"
            if not text or text in literal:
                by_predicate[atom[0]].append(literal)
        blocks = []
        for predicate, literals in sorted(by_predicate.items()):
            blocks.append(f"<details open><summary><b>{html.escape(predicate)}</b> ({len(literals)})</summary>"
                          f"<code style='font-size:11px'>{html.escape(' '.join(literals))}</code></details>")
        self.atoms.value = "".join(blocks) or "<i>no atoms</i>"
        self.summary.value = (f"<span class='repac-kb-summary'>{len(atoms)} atoms over "
                              f"{len(self.kb.objects)} planning objects</span>")

    def close(self) -> None:
        self._unsubscribe()

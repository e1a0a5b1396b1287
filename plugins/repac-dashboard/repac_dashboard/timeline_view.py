"""The Timeline tab: a recorded task's steps, skill states and holds, and a replay of it.

Pick a task of the execution record (newest first); the view shows each step as a
bar on the task's time axis with its skill, parameters, results, start and end,
the holds / unholds / stops with their times, and every skill state change. The
player below steps through the recorded moments: which step ran, the skills'
states and the blackboard as it was then (:class:`~repac_dashboard.timeline.Timeline`
rebuilds it from the recorded changes), and, given a :class:`CellView`, it moves
the objects whose blackboard ``pose`` is recorded (bricks at stage 2 and 3) in the
3D view. **Live** puts the 3D view back to the cell as it is.

Everything comes from the SQLite file: a finished task, or one whose process is
gone, replays the same.
"""

from __future__ import annotations

import html
import json
import time
from pathlib import Path
from typing import Any

import ipywidgets as W
from repac_core.errors import RepacError

from .tasks import STATE_COLOURS
from .timeline import BoardEntry, StepSpan, Timeline, recorded_tasks

STATUS_COLOURS = {"done": "#2e7d32", "failed": "#b00020", "stopped": "#b00020", "running": "#1565c0",
                  "interrupted": "#ef6c00", "started": "#1565c0"}


def _rounded(value: Any) -> Any:
    """Numbers to 4 decimals (0.1 mm in a pose): a person reads the table, the record keeps every digit."""
    if isinstance(value, float):
        return round(value, 4)
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_rounded(v) for v in value]
    return value


def _short(value: Any, limit: int = 120) -> str:
    text = json.dumps(_rounded(value), default=str, separators=(", ", ": "))
    return html.escape(text if len(text) <= limit else text[:limit - 1] + "…")


def _clock(seconds: float) -> str:
    return time.strftime("%H:%M:%S", time.localtime(seconds)) + f".{int(seconds % 1 * 1000):03d}"


def task_label(task: Any) -> str:
    """A picker's line for a recorded task."""
    outcome = task.status if not task.unfinished else f"{task.status}, unfinished"
    return f"task {task.id}: {task.plan} ({task.steps} steps, {outcome}) {_clock(task.started)}"


class TimelineView:
    """``TimelineView(path, cell_view=None).widget``: the recorded tasks of ``path``."""

    def __init__(self, path: str | Path, cell_view: Any = None) -> None:
        self.path, self.cell_view = Path(path), cell_view
        self.timeline: Timeline | None = None
        self._moved: set[str] = set()  # objects the replay moved in the 3D view
        self.choose = W.Dropdown(description="task", layout=W.Layout(width="70%"))
        self.choose.observe(lambda change: self._chosen(change["new"]), names="value")
        self.refresh_button = W.Button(description="Refresh", layout=W.Layout(width="80px"))
        self.refresh_button.on_click(lambda _b: self.refresh())
        self.summary, self.steps, self.interventions = W.HTML(), W.HTML(), W.HTML()
        self.skill_log = W.HTML(layout=W.Layout(max_height="240px", overflow="auto"))
        self.steps.add_class("repac-timeline-steps")
        self.interventions.add_class("repac-timeline-holds")
        self.play = W.Play(min=0, max=0, interval=150, description="play")
        self.slider = W.IntSlider(min=0, max=0, description="moment", readout=False,
                                  continuous_update=True, layout=W.Layout(width="60%"))
        W.jslink((self.play, "value"), (self.slider, "value"))
        self.slider.observe(lambda change: self.show(change["new"]), names="value")
        self.live_button = W.Button(description="Live", tooltip="the 3D view back to the cell as it is now",
                                    layout=W.Layout(width="70px"))
        self.live_button.on_click(lambda _b: self.live())
        self.moment, self.skills, self.board = W.HTML(), W.HTML(), W.HTML(
            layout=W.Layout(max_height="260px", overflow="auto"))
        self.moment.add_class("repac-replay-moment")
        self.board.add_class("repac-replay-board")
        self.widget = W.VBox([
            W.HBox([self.choose, self.refresh_button]), self.summary, self.steps, self.interventions,
            self.skill_log,
            W.HTML("<b>replay</b>"), W.HBox([self.play, self.slider, self.live_button]),
            self.moment, self.skills, self.board,
        ])
        self.widget.add_class("repac-timeline")
        self.refresh()

    # -- choosing ----------------------------------------------------------------------------------
    def refresh(self) -> None:
        """Read the task list again (tasks run since are added; the chosen one stays chosen, and is
        read again if it had not ended)."""
        try:
            tasks = recorded_tasks(self.path)
        except RepacError as error:
            self.summary.value = f"<pre style='color:#b00020'>{html.escape(str(error))}</pre>"
            self.choose.options = []
            return
        chosen = self.choose.value
        self.choose.options = [(task_label(t), t.id) for t in tasks]
        if tasks and chosen not in {t.id for t in tasks}:
            self.choose.value = tasks[0].id
        elif not tasks:
            self.summary.value = f"<i>{html.escape(str(self.path))}: no tasks recorded yet</i>"
        elif self.timeline is not None and self.timeline.task.unfinished:
            self._chosen(self.choose.value)

    def select(self, task_id: int) -> Timeline:
        """Show task ``task_id`` (its timeline, the replay at its first moment)."""
        self.refresh()
        self.choose.value = task_id
        assert self.timeline is not None and self.timeline.task.id == task_id
        return self.timeline

    def _chosen(self, task_id: int | None) -> None:
        if task_id is None:
            return
        try:
            self.timeline = Timeline.load(self.path, task_id)
        except RepacError as error:
            self.summary.value = f"<pre style='color:#b00020'>{html.escape(str(error))}</pre>"
            return
        tl = self.timeline
        self.summary.value = self._summary(tl)
        self.steps.value = self._steps(tl)
        self.interventions.value = self._interventions(tl)
        self.skill_log.value = self._skill_log(tl)
        self.play.value = 0
        self.play.max = self.slider.max = len(tl.times) - 1
        self.slider.value = 0
        self.show(0)

    # -- the timeline --------------------------------------------------------------------------
    @staticmethod
    def _summary(tl: Timeline) -> str:
        task = tl.task
        took = f"{tl.end - tl.start:.3f} s" if not task.unfinished else "never ended"
        failure = f"<br><span style='color:#b00020'>{html.escape(task.failure)}</span>" if task.failure else ""
        return (f"<div class='repac-timeline-summary'><b>{html.escape(task.plan)}</b> (task {task.id}, "
                f"{html.escape(task.source)}): <b>{html.escape(task.status)}</b>, {took}; "
                f"{sum(s.status == 'done' for s in tl.steps)} of {task.steps} steps done, "
                f"{len(tl.skill_changes)} skill state changes, {len(tl.board_changes)} board changes"
                f"{failure}</div>")

    @staticmethod
    def _bar(tl: Timeline, span: StepSpan) -> str:
        total = max(tl.end - tl.start, 1e-9)
        left = 100 * (span.start - tl.start) / total
        width = max(100 * ((span.end if span.end is not None else tl.end) - span.start) / total, 0.6)
        colour = STATUS_COLOURS.get(span.status, "#666")
        return (f"<div style='position:relative;width:160px;height:10px;background:#eee'>"
                f"<div style='position:absolute;left:{left:.2f}%;width:{min(width, 100 - left):.2f}%;"
                f"height:10px;background:{colour}'></div></div>")

    def _steps(self, tl: Timeline) -> str:
        rows = []
        for span in tl.steps:
            end = f"{span.end - tl.start:.3f}" if span.end is not None else "&ndash;"
            took = f"{span.seconds:.3f}" if span.seconds is not None else "&ndash;"
            colour = STATUS_COLOURS.get(span.status, "#666")
            rows.append(f"<tr><td>{span.index + 1}</td><td><b>{html.escape(span.id)}</b></td>"
                        f"<td>{html.escape(span.skill)}</td><td>{self._bar(tl, span)}</td>"
                        f"<td>{span.start - tl.start:.3f}</td><td>{end}</td><td>{took}</td>"
                        f"<td style='color:{colour}'>{html.escape(span.status)}</td>"
                        f"<td><code>{_short(span.parameters)}</code></td><td><code>{_short(span.results)}</code></td>"
                        "</tr>")
        head = ("<tr><th>#</th><th>step</th><th>skill</th><th>when</th><th>start s</th><th>end s</th>"
                "<th>took s</th><th>result</th><th>parameters</th><th>results</th></tr>")
        return (f"<table style='font-size:12px;border-collapse:collapse'>{head}{''.join(rows)}</table>"
                if rows else "<i>no step started</i>")

    @staticmethod
    def _interventions(tl: Timeline) -> str:
        if not tl.interventions:
            return "<i>no holds, unholds, stops or aborts</i>"
        rows = "".join(f"<tr><td>{i.time - tl.start:.3f} s</td><td>{html.escape(i.who)}</td>"
                       f"<td><b>{html.escape(i.what)}</b></td><td>{html.escape(i.detail)}</td></tr>"
                       for i in tl.interventions)
        return ("<table style='font-size:12px'><tr><th>time</th><th>who</th><th>what</th><th>why</th></tr>"
                f"{rows}</table>")

    @staticmethod
    def _skill_log(tl: Timeline) -> str:
        lines = [f"{c.time - tl.start:9.3f} s  {c.skill}: {c.before} -> {c.after}"
                 + (f" ({c.detail})" if c.detail else "") for c in tl.skill_changes]
        return (f"<details><summary>every skill state change ({len(lines)})</summary>"
                f"<pre style='font-size:11px;margin:0'>{html.escape(chr(10).join(lines))}</pre></details>")

    # -- the replay ----------------------------------------------------------------------------
    def show(self, frame: int) -> None:
        """The replay at moment ``frame`` (an index into the timeline's times)."""
        tl = self.timeline
        if tl is None:
            return
        t = tl.times[max(0, min(frame, len(tl.times) - 1))]
        step = tl.step_at(t)
        doing = (f"step {step.index + 1} <b>{html.escape(step.id)}</b> ({html.escape(step.skill)})"
                 + (" ended" if step.end is not None and step.end <= t else " running")) if step else "before the first step"
        self.moment.value = (f"<div>moment {frame + 1} of {len(tl.times)}: {t - tl.start:.3f} s "
                             f"({_clock(t)}): {doing}</div>")
        states = tl.skill_states_at(t)
        self.skills.value = " ".join(
            f"<span style='color:{STATE_COLOURS.get(state, '#333')}'>{html.escape(skill)}: {state}</span>"
            for skill, state in states.items() if state != "IDLE") or "<i>no skill active</i>"
        board = tl.board_at(t)
        self.board.value = self._board(board, t)
        self._move(tl.poses_at(t))

    @staticmethod
    def _board(board: dict[str, BoardEntry], t: float) -> str:
        rows = []
        for entry in board.values():
            if not entry.known:
                what = "<i>not recorded before its first change in this task</i>"
            else:
                what = f"<code>{_short(entry.parameters, 240)}</code>"
            fresh = entry.since is not None and abs(entry.since - t) < 1e-9
            style = " style='background:#fff3c4'" if fresh else ""
            rows.append(f"<tr{style}><td>{html.escape(entry.id)}</td><td>{html.escape(entry.type or '')}</td>"
                        f"<td>{what}</td></tr>")
        return ("<table style='font-size:11px'><tr><th>object</th><th>type</th><th>parameters</th></tr>"
                f"{''.join(rows)}</table>") if rows else "<i>no blackboard objects in the record</i>"

    def _move(self, poses: dict[str, tuple[float, ...]]) -> None:
        """Objects with a recorded pose to it; those the replay moved before and that have none, back."""
        if self.cell_view is None:
            return
        back: dict[str, tuple[float, ...] | None] = {name: None for name in self._moved - set(poses)}
        self._moved = set(self.cell_view.show_poses({**back, **poses}))

    def live(self) -> None:
        """The 3D view back to the cell as it is now."""
        if self.cell_view is not None and self._moved:
            self.cell_view.show_poses(dict.fromkeys(self._moved))
        self._moved = set()

    def close(self) -> None:
        self.live()

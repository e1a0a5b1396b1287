"""The task panel: load or edit an action plan or a mission, run it, command it while it runs.

Running never blocks the kernel: plans go to the robot controller's queue
(``app.submit``), which runs them on its own thread. Hold, unhold, stop and
abort go to the running task (``app.controller``) and reach the running skill at
its next control cycle. Every skill's live PackML state comes from the skill
status events (an observer on the application's skill context), the progress
bar from the task controller's progress reports; both arrive on the robot's
thread and are applied to the widgets through a :class:`UiDispatcher`.

For a mission (stage 3) the generated plan is shown first (``Plan``), with the
planning time; ``Run`` then runs exactly that plan.
"""

from __future__ import annotations

import html
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import ipywidgets as W
import yaml
from repac_core import RepacError
from repac_core.events import StatusEvent
from repac_core.plan import ActionPlan, Ref
from repac_core.task import FINISHED, Progress, Task, TaskStatus

from .dispatch import UiDispatcher

STATE_COLOURS = {
    "IDLE": "#666", "STARTING": "#1565c0", "EXECUTE": "#2e7d32", "COMPLETING": "#1565c0",
    "COMPLETE": "#2e7d32", "RESETTING": "#666", "HOLDING": "#ef6c00", "HELD": "#ef6c00",
    "UNHOLDING": "#ef6c00", "STOPPING": "#b00020", "STOPPED": "#b00020", "ABORTING": "#b00020",
    "ABORTED": "#b00020", "CLEARING": "#666",
}
STEP_MARKS = {"pending": "·", "started": "▶", "done": "✔", "failed": "✘", "stopped": "■"}


def _plain(value: Any) -> Any:
    if isinstance(value, Ref):
        return str(value)
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def plan_text(plan: ActionPlan) -> str:
    """The plan as YAML (the file's own text when it came from a file)."""
    source = Path(plan.source) if plan.source and not plan.source.startswith("<") else None
    if source is not None and source.is_file():
        return source.read_text(encoding="utf-8")
    data: dict[str, Any] = {"name": plan.name}
    if plan.description:
        data["description"] = plan.description
    data["steps"] = [{"id": s.id, "skill": s.skill, "parameters": _plain(dict(s.parameters)),
                      **({"description": s.description} if s.description else {})} for s in plan.steps]
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=120)


class TaskPanel:
    """``TaskPanel(app, plans={...}, missions={...}).widget``.

    ``plans`` and ``missions`` map a name to a file path, an :class:`ActionPlan`
    (plans) or YAML text; the first is loaded into the editor.
    """

    def __init__(self, app: Any, plans: Mapping[str, Any] | None = None,
                 missions: Mapping[str, Any] | None = None, dispatcher: UiDispatcher | None = None) -> None:
        self.app = app
        self.ui = dispatcher or UiDispatcher()
        self.sources: dict[str, tuple[str, Any]] = {}
        for name, item in (plans or {}).items():
            self.sources[f"plan: {name}"] = ("plan", item)
        for name, item in (missions or {}).items():
            self.sources[f"mission: {name}"] = ("mission", item)
        self.task: Task | None = None
        self.plan: ActionPlan | None = None
        self.planned: Any = None  # the PlanResult of the last mission planned
        self.history: list[Task] = []
        self._watcher: threading.Thread | None = None
        self.events: list[StatusEvent] = []  # every skill state change seen (kept for tests and plots)
        self._skill_states: dict[str, str] = {}  # skill name -> state, innermost last
        self._step_status: list[str] = []
        self._lock = threading.Lock()
        self._build()
        if "planner" not in app.services:  # missions need stage 3
            self.buttons["plan"].layout.display = "none"
            self.kind.layout.display = "none"
        app.context.observers.append(self._on_status)
        self._previous_progress = app.tasks.on_progress
        app.tasks.on_progress = self._on_progress
        if self.sources:
            self.select(next(iter(self.sources)))

    # -- widgets --------------------------------------------------------------------------------
    def _build(self) -> None:
        self.choose = W.Dropdown(options=list(self.sources), description="load", layout=W.Layout(width="50%"))
        self.choose.observe(lambda change: change["new"] and self.select(change["new"]), names="value")
        self.kind = W.ToggleButtons(options=["plan", "mission"], value="plan", description="kind",
                                    style={"button_width": "70px"})
        self.editor = W.Textarea(layout=W.Layout(width="100%", height="180px"))
        self.editor.add_class("repac-editor")
        self.buttons: dict[str, W.Button] = {}
        specs = [("check", "Check", "", self.check), ("plan", "Plan", "info", self.plan_mission),
                 ("run", "Run", "success", self.run), ("hold", "Hold", "warning", self.hold),
                 ("unhold", "Unhold", "warning", self.unhold), ("stop", "Stop", "danger", self.stop),
                 ("abort", "Abort", "danger", self.abort), ("reset", "Reset", "", self.reset)]
        for key, label, style, action in specs:
            button = W.Button(description=label, button_style=style, layout=W.Layout(width="76px"))
            button.add_class(f"repac-{key}")
            button.on_click(lambda _b, action=action: self._safely(action))
            self.buttons[key] = button
        self.status = W.HTML()
        self.status.add_class("repac-status")
        self.progress = W.IntProgress(value=0, min=0, max=1, description="steps", bar_style="info",
                                      layout=W.Layout(width="100%"))
        self.progress_text = W.HTML()
        self.skill_state = W.HTML()
        self.skill_state.add_class("repac-skill-state")
        self.steps = W.HTML(layout=W.Layout(max_height="220px", overflow="auto"))
        self.steps.add_class("repac-steps")
        self.message = W.HTML()
        self.message.add_class("repac-message")
        self.widget = W.VBox([
            W.HBox([self.choose, self.kind]), self.editor,
            W.HBox(list(self.buttons.values())),
            self.status, W.HBox([self.progress, self.progress_text]), self.skill_state, self.message, self.steps,
        ])
        self.widget.add_class("repac-task-panel")
        self._render_status()

    def _safely(self, action: Callable[[], Any]) -> None:
        try:
            action()
        except (RepacError, yaml.YAMLError, ValueError, KeyError, TypeError) as error:
            self._say(f"{type(error).__name__}: {error}", error=True)

    def _say(self, text: str, error: bool = False) -> None:
        colour = "#b00020" if error else "#333"
        self.ui.call("message", lambda: setattr(
            self.message, "value", f"<pre style='color:{colour};white-space:pre-wrap'>{html.escape(text)}</pre>"))

    # -- loading --------------------------------------------------------------------------------
    def select(self, label: str) -> None:
        kind, item = self.sources[label]
        if isinstance(item, ActionPlan):
            text = plan_text(item)
        elif isinstance(item, str | Path) and Path(item).is_file():
            text = Path(item).read_text(encoding="utf-8")
        else:
            text = str(item)
        self.load_text(text, kind)
        if self.choose.value != label:
            self.choose.value = label

    def load_text(self, text: str, kind: str = "plan") -> None:
        """Put a plan or mission (YAML) into the editor."""
        self.kind.value = kind
        self.editor.value = text
        self.planned = None
        self._say(f"{kind} loaded: edit it, then Check{' / Plan' if kind == 'mission' else ''} and Run")

    def check(self) -> ActionPlan | Any:
        """Parse the editor's text against the installed skills (plan) or the domain (mission)."""
        data = yaml.safe_load(self.editor.value)
        if self.kind.value == "mission":
            mission = self.app.planner.parse_mission(data, "<editor>")
            self._say(f"mission {mission.name!r}: {len(mission.goal)} goal literal(s), checked against the domain")
            return mission
        plan = self.app.parse_plan(data, "<editor>")
        self.plan = plan
        self._show_plan(plan)
        self._say(f"plan {plan.name!r}: {len(plan.steps)} step(s) of {', '.join(plan.skills)}; checked")
        return plan

    def plan_mission(self) -> Any:
        """Plan the mission in the editor and show the generated plan (nothing moves)."""
        if self.kind.value != "mission":
            raise RepacError("Plan turns a mission into an action plan: load a mission (kind: mission)")
        mission = self.check()
        result = self.app.planner.plan(mission)
        self.planned, self.plan = result, result.plan
        self._show_plan(result.plan)
        self._say(f"mission {mission.name!r}: {len(result.plan.steps)} step(s) planned in {result.seconds:.2f} s "
                  f"by {result.backend} (problem {result.timings.get('problem', 0):.2f} s, backend "
                  f"{result.timings.get('backend', 0):.2f} s); press Run to execute this plan")
        return result

    # -- running ----------------------------------------------------------------------------------
    def run(self, plan: ActionPlan | None = None) -> Task:
        """Submit ``plan`` (default: the editor's plan, or the plan generated for its mission)."""
        if self.running:
            raise RepacError(f"task {self.task.id} is still {self.task.status}: wait, or stop it first")
        if plan is None:
            if self.kind.value == "mission":
                if self.planned is None:
                    self.plan_mission()
                plan = self.planned.plan
            else:
                plan = self.check()
        self.plan = plan
        if self.app.tasks.on_progress is not self._on_progress:  # someone else's callback replaced ours
            self._previous_progress, self.app.tasks.on_progress = None, self._on_progress
        with self._lock:
            self._step_status = ["pending"] * len(plan.steps)
            self._skill_states = {}
        self._show_plan(plan)
        self.task = self.app.submit(plan)
        self.history.append(self.task)
        self._say(f"task {self.task.id} submitted: {plan.name} ({len(plan.steps)} steps); "
                  "the kernel stays free while the robot works")
        self._render_status()
        self._watcher = threading.Thread(target=self._watch, args=(self.task,), daemon=True,
                                         name="repac-dashboard-watch")
        self._watcher.start()
        return self.task

    @property
    def running(self) -> bool:
        return self.task is not None and self.task.status not in FINISHED

    def wait(self, timeout: float | None = None) -> TaskStatus | None:
        """Block until the current task has finished (for scripts; the buttons never need it)."""
        if self.task is None:
            return None
        status = self.task.wait(timeout)
        if status in FINISHED and self._watcher is not None:
            self._watcher.join(1.0)
        self.ui.flush()
        return status

    def hold(self) -> None:
        self.app.controller.hold()
        self._say("hold: the robot brakes at the next control cycle and waits in HELD")

    def unhold(self) -> None:
        self.app.controller.unhold()
        self._say("unhold: the plan goes on where it was held")

    def stop(self) -> None:
        self.app.controller.stop()
        self._say("stop: the running skill goes STOPPING -> STOPPED and the plan ends")

    def abort(self) -> None:
        self.app.controller.abort()
        self._say("abort: the running skill goes ABORTING -> ABORTED and the plan fails")

    def reset(self) -> None:
        """After a task has ended: back to a ready panel (PackML reset to IDLE); refused while running."""
        if self.running:
            raise RepacError("reset is for a task that has ended: hold, stop or abort the running one first")
        with self._lock:
            self._step_status = ["pending"] * (len(self.plan.steps) if self.plan else 0)
            self._skill_states = {}
        self.task = None
        self._render_status()
        self._say("reset: ready (IDLE) for the next run")

    # -- events from the robot's thread -------------------------------------------------------------
    def _on_status(self, event: StatusEvent) -> None:
        with self._lock:
            self.events.append(event)
            self._skill_states[event.skill] = event.to_state.value
            if event.to_state.value == "IDLE" and event.from_state.value == "RESETTING":
                self._skill_states.pop(event.skill, None)  # a finished child leaves the display
        self.ui.call("skill_state", self._render_skill_state)

    def _on_progress(self, progress: Progress) -> None:
        if self._previous_progress is not None:
            self._previous_progress(progress)
        with self._lock:
            if progress.index < len(self._step_status):
                self._step_status[progress.index] = progress.status
        self.ui.call("progress", self._render_status)

    def _watch(self, task: Task) -> None:
        last = None
        while True:
            task.wait(0.2)
            done = task.finished is not None  # set as the run ends (the status may be final a moment earlier)
            if task.status != last or done:
                last = task.status
                self.ui.call("progress", self._render_status)
            if done:
                self.ui.call("skill_state", self._render_skill_state)
                if task.failure:
                    self._say(f"task {task.id} {task.status}: {task.failure}", error=task.status is TaskStatus.FAILED)
                else:
                    took = (task.finished or time.time()) - (task.started or time.time())
                    self._say(f"task {task.id} {task.status} in {took:.1f} s")
                return

    # -- rendering (UI thread) ------------------------------------------------------------------------
    def _show_plan(self, plan: ActionPlan) -> None:
        with self._lock:
            if len(self._step_status) != len(plan.steps):
                self._step_status = ["pending"] * len(plan.steps)
        self._render_status()

    def _render_status(self) -> None:
        task, plan = self.task, self.plan
        with self._lock:
            marks = list(self._step_status)
        total = len(plan.steps) if plan else 0
        done = sum(m == "done" for m in marks)
        self.progress.max = max(total, 1)
        self.progress.value = done
        self.progress.bar_style = {"failed": "danger", "stopped": "warning", "done": "success"}.get(
            str(task.status) if task else "", "info")
        self.progress_text.value = f"<span class='repac-progress-text'>{done}/{total}</span>"
        state = str(task.status) if task else "idle"
        colour = {"running": "#2e7d32", "held": "#ef6c00", "failed": "#b00020", "stopped": "#b00020",
                  "done": "#1565c0"}.get(state, "#666")
        label = f"task {task.id}: " if task else ""
        self.status.value = (f"<b>{html.escape(label)}<span class='repac-task-status' style='color:{colour}'>"
                             f"{state}</span></b>" + (f" &nbsp; plan <i>{html.escape(plan.name)}</i>" if plan else ""))
        running = task is not None and task.status not in FINISHED
        for key in ("hold", "unhold", "stop", "abort"):
            self.buttons[key].disabled = not running
        self.buttons["run"].disabled = running
        self.buttons["reset"].disabled = running
        if plan is not None:
            rows = []
            current = task.current_step if task else -1
            for index, step in enumerate(plan.steps):
                mark = marks[index] if index < len(marks) else "pending"
                weight = "bold" if index == current and running else "normal"
                params = ", ".join(f"{k}={_short(v)}" for k, v in step.parameters.items())
                rows.append(f"<div style='font-weight:{weight}'>{STEP_MARKS.get(mark, mark)} "
                            f"<code>{html.escape(step.id)}</code> {html.escape(step.skill)}"
                            f"<small style='color:#777'> {html.escape(params)}</small></div>")
            self.steps.value = "".join(rows)

    def _render_skill_state(self) -> None:
        with self._lock:
            states = list(self._skill_states.items())
        if not states:
            self.skill_state.value = "<span class='repac-skill-states'>skills: all IDLE</span>"
            return
        parts = [f"<code>{html.escape(name)}</code> <b style='color:{STATE_COLOURS.get(state, '#333')}'"
                 f" class='repac-packml'>{state}</b>" for name, state in states]
        self.skill_state.value = "<span class='repac-skill-states'>skills: " + " › ".join(parts) + "</span>"

    def close(self) -> None:
        """Detach from the application (observer and progress callback)."""
        if self._on_status in self.app.context.observers:
            self.app.context.observers.remove(self._on_status)
        if self.app.tasks.on_progress == self._on_progress:
            self.app.tasks.on_progress = self._previous_progress


def _short(value: Any) -> str:
    value = _plain(value)
    if isinstance(value, list) and value and all(isinstance(v, float | int) for v in value):
        return "[" + ", ".join(f"{v:.3g}" for v in value) + "]"
    text = str(value)
    return text if len(text) < 40 else text[:37] + "..."

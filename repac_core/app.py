"""An application: the configured robot, skills and components, ready to run tasks."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from .config import DEFAULT_FILE, AppConfig, load_config
from .controller import RobotController
from .errors import ConfigError, PlanError, PluginError, RepacError
from .limits import TimeLimits
from .manager import SkillsManager
from .plan import ActionPlan, load_plan, parse_plan
from .task import Progress, Task, TaskController


class Application:
    """Wires a configuration to the skills manager, the robot and the controllers.

    ``robot`` and ``services`` given here are used instead of building the configured
    ones (a notebook's own blackboard, say). ``strict=True`` refuses to start when
    any plugin failed to load.
    """

    def __init__(self, config: AppConfig | None = None, *, manager: SkillsManager | None = None,
                 robot: Any = None, services: dict[str, Any] | None = None, strict: bool = False,
                 on_progress: Callable[[Progress], None] | None = None) -> None:
        self.config = config or AppConfig()
        self.manager = manager or SkillsManager()
        report = self.manager.report if self.manager.report.rows else self.manager.load()
        if strict and not report.ok:
            raise PluginError("plugins failed to load:\n" + "\n".join(
                f"  {r.kind} {r.name} ({r.distribution} {r.version}): {r.reason}" for r in report.failures))
        if robot is None and self.config.robot:
            robot = self._build("robot.name", self.manager.make_robot, self.config.robot, self.config.robot_config)
        self.robot = robot
        given = dict(services or {})
        services = {}
        try:
            for name in _in_stage_order(self.config.components):  # later components use earlier ones
                services[name] = given.pop(name) if name in given else self._build(
                    f"components.{name}", lambda n, s: self.manager.make_service(n, s, services),
                    name, self.config.components[name])
        except RepacError:  # the parts built so far are let go (a blackboard's file lock with them)
            for part in services.values():
                getattr(part, "close", lambda: None)()
            raise
        services.update(given)
        self.services = services
        self.context = self.manager.context(robot=robot, services=services)
        hook = self.manager.plugin_manager.hook
        self.tasks = TaskController(self.manager.create, self.context, on_progress, self._limits())
        self.controller = RobotController(self.tasks, on_task=lambda what, task: (
            hook.repac_task_started(task=task) if what == "started" else hook.repac_task_finished(task=task)))
        self.record = self._open_record()

    def _open_record(self) -> Any:
        """The execution record, attached as an observer (see :mod:`repac_core.record`), or None.

        Its file: ``[record] path``, else the blackboard's file (stage 2 and 3); a stage-1
        application without a ``path`` keeps none, nor does ``enabled = false``.
        """
        if not self.config.record_enabled:
            return None
        board = getattr(self.services.get("blackboard"), "board", None)
        board_file = getattr(board, "path", None)
        path = Path(self.config.record_path) if self.config.record_path else board_file
        if path is None:
            return None
        from .record import Recorder

        try:
            record = Recorder(path, in_board=board_file is not None and path.resolve() == board_file.resolve())
        except RepacError:
            self.close()  # the board and the robot are let go; the record file is left as it is
            raise
        self.context.observers.append(record.observe)
        from .robot import checkpointer

        record.attach_robot(checkpointer(self.robot) if self.config.record_checkpoints else None)
        if board is not None:
            record.attach_board(board)
        self.tasks.record = self.controller.record = record
        return record

    def _limits(self) -> TimeLimits:
        """The watchdog's time limits: the configuration's over what the skills declare."""
        for name in self.config.watchdog.skills:
            if name not in self.manager.skills:
                raise ConfigError(self.config.source, f"watchdog.skills.{name}",
                                  f"no installed skill {name!r}")
        return TimeLimits(self.config.watchdog, ((n, e.value) for n, e in self.manager.skills.items()))

    def _build(self, key: str, make: Callable[[str, dict[str, Any]], Any], name: str,
               settings: dict[str, Any]) -> Any:
        """Build a configured part; a failure names the configuration file and key."""
        try:
            return make(name, settings)
        except ConfigError as error:
            if not error.source.startswith("<"):  # a file of its own, named already
                raise ConfigError(self.config.source, key, str(error)) from error
            inner = f"{key}.{error.key}" if error.key else key  # the component's key within its table
            raise ConfigError(self.config.source, inner, error.problem) from error
        except RepacError as error:
            raise ConfigError(self.config.source, key, str(error)) from error

    @classmethod
    def from_file(cls, path: str | Path | None = None, **kwargs: Any) -> Application:
        """Load ``path`` (default ``./repac.toml`` if it exists, else the defaults)."""
        if path is None:
            path = Path(DEFAULT_FILE) if Path(DEFAULT_FILE).exists() else None
        return cls(load_config(path) if path else None, **kwargs)

    def load_plan(self, path: str | Path, *, reach: bool = True) -> ActionPlan:
        """Read and check a plan file against the installed skills and, when the robot answers
        reach queries (:class:`~repac_core.robot.ReachQuery`) and ``reach`` is true, every
        literal pose against the robot (:meth:`check_reach`): an unreachable one is a
        :class:`PlanError` naming step, skill, parameter and pose before anything moves."""
        plan = load_plan(path, self.manager.describe)
        return self.check_reach(plan) if reach else plan

    def parse_plan(self, data: Any, source: str = "<plan>", *, reach: bool = True) -> ActionPlan:
        plan = parse_plan(data, self.manager.describe, source)
        return self.check_reach(plan) if reach else plan

    def check_reach(self, plan: ActionPlan) -> ActionPlan:
        """``plan`` if the robot can reach each of its literal poses (or cannot tell), else a
        :class:`PlanError` listing every step it refuses (:func:`repac_core.plan_check.check_plan`)."""
        from .plan_check import check_plan
        from .robot import ReachQuery

        robot = self.robot if isinstance(self.robot, ReachQuery) else None  # the groups need no robot
        problems, _ = check_plan(plan, self.manager.skill_class, robot)
        if problems:
            name = getattr(getattr(robot, "info", None), "name", None)
            asked = "nothing moved" if name is None else f"robot {name!r}; nothing moved"
            raise PlanError(plan.source, [f"{p} ({asked})" for p in problems])
        return plan

    @property
    def planner(self) -> Any:
        """The task planner (stage 3), or a clear error naming what to configure."""
        planner = self.services.get("planner")
        if planner is None:
            raise ConfigError(self.config.source, "components.planner",
                              "missions need expansion stage 3 (blackboard, knowledge_base and planner)")
        return planner

    def run_mission(self, mission: Any, backend: str | None = None,
                    on_event: Callable[[str], None] | None = None) -> Any:
        """Plan and run a mission (a :class:`~repac_core.mission.Mission` or a file path)
        with execution monitoring; returns the :class:`~repac_core.monitor.MissionReport`."""
        from .monitor import MissionRunner  # stage 3 only

        planner = self.planner
        if not hasattr(mission, "goal"):
            mission = planner.load_mission(mission)
        refresh = self.load_plan(planner.refresh) if planner.refresh else None
        runner = MissionRunner(planner, self.run, refresh, planner.attempts, on_event)
        return runner.run(mission, backend)

    def submit(self, plan: ActionPlan, **resume: Any) -> Task:
        """Queue the plan on the robot controller; returns the task (``resume``: see
        :meth:`RobotController.submit`)."""
        return self.controller.submit(plan, **resume)

    def run(self, plan: ActionPlan, timeout: float | None = None) -> Task:
        """Submit the plan and wait until it has finished."""
        task = self.submit(plan)
        task.wait(timeout)
        return task

    def close(self) -> None:
        """Finish queued tasks, then close the services and the robot."""
        self.controller.shutdown()
        record = getattr(self, "record", None)
        if record is not None:
            record.close()
            self.record = None
        for service in self.services.values():
            close = getattr(service, "close", None)
            if callable(close):
                close()
        close = getattr(self.robot, "close", None)
        if callable(close):
            close()


def _in_stage_order(components: dict[str, Any]) -> list[str]:
    order = ("blackboard", "knowledge_base", "planner")
    return sorted(components, key=lambda name: order.index(name) if name in order else len(order))

"""Object-centred skills on the blackboard: parameters in at STARTING, results out at COMPLETING.

From the skill's description alone: for each declared object, the object's id is
the skill parameter of the same name; its declared object parameters are read
from the blackboard into ``skill.objects[name]`` when the skill starts, and what
the skill puts into ``skill.object_results[name]`` is written back, in one
transaction, when it completes.

An alias table lets skills written with other names share one blackboard:
``{"pick_brick": {"brick_pose": "pose"}, "*": {...}}`` maps a skill's own object
parameter name onto the blackboard's.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from .blackboard import Blackboard
from .errors import BlackboardError, ConfigError, UnknownObjectError

if TYPE_CHECKING:
    from .skill import Skill

ANY_SKILL = "*"


class ObjectBinding:
    """The ``blackboard`` service: the board plus its part in every skill's lifecycle."""

    def __init__(self, board: Blackboard, aliases: Mapping[str, Mapping[str, str]] | None = None,
                 subtypes: Mapping[str, str] | None = None) -> None:
        self.board = board
        self.aliases = _check_aliases(aliases or {})
        #: child type -> parent type, so that a ``brick`` slot accepts a ``brick_2x2``.
        self.subtypes = dict(subtypes or {})

    def name_on_board(self, skill: str, name: str) -> str:
        for table in (self.aliases.get(skill, {}), self.aliases.get(ANY_SKILL, {})):
            if name in table:
                return table[name]
        return name

    def is_a(self, object_type: str, wanted: str) -> bool:
        seen: set[str] = set()
        while object_type not in seen:
            if object_type == wanted:
                return True
            seen.add(object_type)
            object_type = self.subtypes.get(object_type, object_type)
        return False

    def starting(self, skill: Skill) -> None:
        """Read every declared object parameter; raise naming skill, object and parameter."""
        name = skill.description.name
        skill.objects, skill.object_results = {}, {}
        for spec in skill.description.objects:
            object_id = skill.parameters[spec.name]
            obj = self.board.find(object_id)
            if obj is None:
                raise UnknownObjectError(object_id, [o.id for o in self.board.query(spec.type)]) from None
            if not self.is_a(obj.type, spec.type):
                raise BlackboardError(f"skill {name!r}: object {spec.name!r} must be a {spec.type}, "
                                      f"but {object_id!r} is a {obj.type}")
            values = {}
            for parameter in spec.parameters:
                on_board = self.name_on_board(name, parameter)
                if on_board not in obj.parameters:
                    alias = f" (on the blackboard: {on_board!r})" if on_board != parameter else ""
                    raise BlackboardError(f"skill {name!r} needs parameter {parameter!r}{alias} of object "
                                          f"{object_id!r} ({obj.type}), which it lacks "
                                          f"(it has: {', '.join(obj.parameters) or 'none'})")
                values[parameter] = obj.parameters[on_board]
            skill.objects[spec.name] = values
            skill.object_results[spec.name] = {}

    def completing(self, skill: Skill) -> None:
        """Write every object result back in one transaction (all or none)."""
        name = skill.description.name
        updates: list[tuple[str, dict[str, Any]]] = []
        for spec in skill.description.objects:
            produced = dict(skill.object_results.get(spec.name, {}))
            unknown = sorted(set(produced) - set(spec.results))
            if unknown:
                raise BlackboardError(f"skill {name!r}: object {spec.name!r} has no declared result "
                                      f"{', '.join(map(repr, unknown))} (declared: {', '.join(spec.results) or 'none'})")
            missing = [r for r in spec.results if r not in produced]
            if missing:
                raise BlackboardError(f"skill {name!r}: object result {missing[0]!r} of {spec.name!r} was not set")
            if produced:
                updates.append((skill.parameters[spec.name],
                                {self.name_on_board(name, k): v for k, v in produced.items()}))
        if updates:
            with self.board.transaction() as tx:
                for object_id, values in updates:
                    tx.update(object_id, **values)

    def close(self) -> None:
        self.board.close()


def _check_aliases(aliases: Mapping[str, Any]) -> dict[str, dict[str, str]]:
    if not isinstance(aliases, Mapping):
        raise ConfigError("<blackboard>", "aliases", "must be a table of skill name -> {skill name: board name}")
    checked: dict[str, dict[str, str]] = {}
    for skill, table in aliases.items():
        if not isinstance(table, Mapping) or not all(isinstance(k, str) and isinstance(v, str)
                                                     for k, v in table.items()):
            raise ConfigError("<blackboard>", f"aliases.{skill}", "must map parameter names to names on the board")
        checked[skill] = dict(table)
    return checked


def make_blackboard_service(config: Mapping[str, Any]) -> ObjectBinding:
    """Factory of the ``blackboard`` component: ``path`` (SQLite file; default
    ``repac-state.sqlite`` in the working directory, ``":memory:"`` for none), ``aliases``
    (skill -> {its name: the board's name}) and ``subtypes`` (object type -> parent type)."""
    unknown = sorted(set(config) - {"path", "aliases", "subtypes"})
    if unknown:
        raise ConfigError("<blackboard>", unknown[0], "unknown key (keys: path, aliases, subtypes)")
    path = config.get("path", "repac-state.sqlite")
    if not isinstance(path, str):
        raise ConfigError("<blackboard>", "path", "must be a file path")
    board = Blackboard() if path == ":memory:" else Blackboard.open(path)
    return ObjectBinding(board, config.get("aliases"), config.get("subtypes"))

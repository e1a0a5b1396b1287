"""Run in a subprocess by ``repac market publish``: load an unpacked wheel's ``repac``
entry points and write what they register (skill descriptions as data) to a JSON file.

``python -m repac_core.market._describe UNPACKED_WHEEL RESULT_JSON``: the unpacked
wheel is first on ``sys.path``, so its code, not an installed copy, is what runs.
Publishing runs the package's code; browsing the catalogue never does.
"""

from __future__ import annotations

import configparser
import json
import sys
import traceback
from importlib import import_module
from pathlib import Path
from typing import Any

_KINDS = {"repac_register_robots": "robots", "repac_register_planners": "planners",
          "repac_register_services": "services", "repac_register_flow_styles": "flow_styles",
          "repac_register_commands": "commands", "repac_register_demos": "demos"}


def _entry_points(root: Path) -> list[tuple[str, str]]:
    found = []
    for path in root.glob("*.dist-info/entry_points.txt"):
        parser = configparser.ConfigParser(delimiters=("=",), interpolation=None)
        parser.optionxform = str  # type: ignore[assignment,method-assign]
        parser.read(path, encoding="utf-8")
        if parser.has_section("repac"):
            found += list(parser.items("repac"))
    return found


def _load(root: Path, value: str) -> Any:
    module_name, _, attribute = value.strip().partition(":")
    module = import_module(module_name)
    origin = Path(getattr(module, "__file__", "") or "").resolve()
    if root.resolve() not in origin.parents:
        raise ImportError(f"{module_name} was imported from {origin}, not from the wheel")
    target = module
    for part in filter(None, attribute.strip().split(".")):
        target = getattr(target, part)
    return target


def _label(item: Any) -> str:
    return item if isinstance(item, str) else str(getattr(item, "style", None) or getattr(item, "__name__", repr(item)))


def describe(root: Path) -> dict[str, Any]:
    from repac_core.description import SkillDescription
    from repac_core.manager import SkillsManager

    result: dict[str, Any] = {"entry_points": [], "skills": [], "provides": {}, "problems": []}
    plugins = []
    for name, value in _entry_points(root):
        result["entry_points"].append(f"{name} = {value}")
        try:
            plugins.append((name, _load(root, value)))
        except Exception as error:  # noqa: BLE001 - reported as the package's fault
            hint = (" (publishing imports the package: its dependencies must be installed in the "
                    "publishing environment)") if isinstance(error, ImportError) else ""
            result["problems"].append(f"entry point {name!r}: cannot import {value.strip()!r}: "
                                      f"{type(error).__name__}: {error}{hint}")
    if result["problems"]:
        return result
    # The core's own checks (skill class, description, flow), as the robot would run them.
    manager = SkillsManager([p for _, p in plugins], installed=False)
    try:
        report = manager.load()
    except Exception as error:  # noqa: BLE001 - e.g. a hook with a wrong signature
        result["problems"].append(f"the core refuses the plugin: {type(error).__name__}: {error}")
        return result
    ours = {getattr(p, "__name__", f"plugin{i}") for i, (_, p) in enumerate(plugins)}
    for row in report.failures:
        if row.distribution in ours and not row.reason.startswith("needs skill(s) not installed"):
            result["problems"].append(f"{row.kind} {row.name!r}: {row.reason}")
    for _, plugin in plugins:
        hook = getattr(plugin, "repac_register_skills", None)
        if hook is not None:
            collected: list[Any] = []
            hook(register=collected.append)
            for cls in collected:
                description = getattr(cls, "description", None)
                if isinstance(description, SkillDescription):
                    result["skills"].append(description.to_dict())
        for hook_name, kind in _KINDS.items():
            hook = getattr(plugin, hook_name, None)
            if hook is None:
                continue
            names: list[str] = []
            hook(register=lambda item, *rest, _names=names, **_: _names.append(_label(item)))
            if hook_name == "repac_register_flow_styles":
                names = [n for n in names if n not in ("state_machine", "script")]
            if names:
                result["provides"].setdefault(kind, []).extend(names)
    return result


def main(argv: list[str]) -> int:
    root, out = Path(argv[0]), Path(argv[1])
    sys.path.insert(0, str(root))
    try:
        result = describe(root)
    except Exception:  # noqa: BLE001 - the whole traceback is the package author's clue
        result = {"problems": ["reading the descriptions failed:\n" + traceback.format_exc(limit=5)]}
    out.write_text(json.dumps(result), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

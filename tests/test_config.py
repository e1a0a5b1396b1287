"""The application configuration: robot, stage and components, with errors naming file and key."""

from __future__ import annotations

import pytest

from repac_core import ConfigError
from repac_core.config import load_config


def _load(tmp_path, text: str):
    path = tmp_path / "repac.toml"
    path.write_text(text)
    return load_config(path)


def test_a_stage_1_configuration_names_the_robot_and_its_settings(tmp_path):
    config = _load(tmp_path, '[application]\nname = "cell"\nstage = 1\n[robot]\nname = "mujoco_cell"\nseed = 3\n')
    assert (config.name, config.stage, config.robot, config.robot_config) == ("cell", 1, "mujoco_cell", {"seed": 3})
    assert config.components == {}


def test_stage_3_needs_the_blackboard_the_knowledge_base_and_the_planner(tmp_path):
    config = _load(tmp_path, "[application]\nstage = 3\n[components.blackboard]\npath = 'bb.sqlite'\n"
                             "[components.knowledge_base]\n[components.planner]\nbackend = 'fast_downward'\n")
    assert set(config.components) == {"blackboard", "knowledge_base", "planner"}


@pytest.mark.parametrize("text, key, problem", [
    ("[application]\nstage = 4\n", "application.stage", "must be 1, 2 or 3"),
    ("[application]\nstage = true\n", "application.stage", "must be 1, 2 or 3"),
    ("[application]\nstgae = 1\n", "application.stgae", "unknown key"),
    ("[robots]\nname = 'x'\n", "robots", "unknown section"),
    ("[robot]\nseed = 1\n", "robot.name", "missing"),
    ("[application]\nstage = 1\n[components.blackboard]\n", "components.blackboard", "not part of stage 1"),
    ("[application]\nstage = 2\n", "components.blackboard", "missing: stage 2 needs it"),
    ("[application]\nstage = 2\n[components]\nblackboard = 3\n", "components.blackboard", "must be a table"),
    ("[application\n", "-", "not valid TOML"),
])
def test_errors_name_the_file_and_the_key(tmp_path, text, key, problem):
    with pytest.raises(ConfigError) as caught:
        _load(tmp_path, text)
    assert caught.value.key == key and problem in caught.value.problem
    assert str(caught.value).startswith(f"{tmp_path / 'repac.toml'}: {key}: ")


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match="nope.toml: -: cannot read"):
        load_config(tmp_path / "nope.toml")


def test_an_unknown_robot_or_component_is_named_with_file_and_key(tmp_path):
    from support import manager_with

    from repac_core.app import Application

    path = tmp_path / "repac.toml"
    path.write_text('[robot]\nname = "ur5"\n')
    with pytest.raises(ConfigError) as caught:
        Application.from_file(path, manager=manager_with())
    assert str(caught.value).startswith(f"{path}: robot.name: unknown robot 'ur5'")
    path.write_text("[application]\nstage = 2\n[components.blackboard]\npath = 3\n")
    with pytest.raises(ConfigError) as caught:
        Application.from_file(path, manager=manager_with())
    assert str(caught.value).startswith(f"{path}: components.blackboard: ") and "path: must be a file path" in str(caught.value)


def test_the_robot_factory_gets_the_robot_table(tmp_path):
    from support import manager_with

    from repac_core.app import Application

    built = []
    manager = manager_with(repac_register_robots=lambda register: register(
        "recorder", lambda config: built.append(config) or "a robot"))
    path = tmp_path / "repac.toml"
    path.write_text('[robot]\nname = "recorder"\nspeed = 0.5\n')
    app = Application.from_file(path, manager=manager)
    assert app.robot == "a robot" and built == [{"speed": 0.5}]
    assert app.context.robot == "a robot"


def test_an_unknown_blackboard_setting_is_named(tmp_path):
    from support import manager_with

    from repac_core.app import Application

    path = tmp_path / "repac.toml"
    path.write_text("[application]\nstage = 2\n[components.blackboard]\npth = 'x.sqlite'\n")
    with pytest.raises(ConfigError, match="components.blackboard: .*pth: unknown key"):
        Application.from_file(path, manager=manager_with())

"""The application configuration: robot, stage and components, with errors naming file and key."""

from __future__ import annotations

from pathlib import Path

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
    ("[application\n", "line 1, column 13", "not valid TOML: Expected ']'"),
    ("[application]\nstage = 1\nstage = 2\n", "line 3, column 10", "not valid TOML: Cannot overwrite"),
])
def test_errors_name_the_file_and_the_key(tmp_path, text, key, problem):
    with pytest.raises(ConfigError) as caught:
        _load(tmp_path, text)
    assert caught.value.key == key and problem in caught.value.problem
    assert str(caught.value).startswith(f"{tmp_path / 'repac.toml'}: {key}: ")


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match="nope.toml: cannot read: No such file"):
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
    assert str(caught.value) == f"{path}: components.blackboard.path: must be a file path"  # one key path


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
    with pytest.raises(ConfigError, match=r"components\.blackboard\.pth: unknown key \(keys: path, aliases, subtypes\)"):
        Application.from_file(path, manager=manager_with())


def test_the_files_a_configuration_names_are_relative_to_it(tmp_path, monkeypatch):
    folder = tmp_path / "cell"
    folder.mkdir()
    (folder / "repac.toml").write_text(
        "[application]\nstage = 3\n[components.blackboard]\npath = 'world.sqlite'\n"
        "[components.knowledge_base]\ndomain = 'planning/domain.pddl'\nsymbols = '/abs/symbols.yaml'\n"
        "[components.planner]\nrefresh = 'look.yaml'\nworkdir = 'plans'\n")
    monkeypatch.chdir(tmp_path)
    config = load_config("cell/repac.toml")
    assert config.components["knowledge_base"] == {"domain": str(Path("cell/planning/domain.pddl")),
                                                   "symbols": "/abs/symbols.yaml"}
    assert config.components["planner"]["refresh"] == str(Path("cell/look.yaml"))
    # what the application writes stays relative to the working directory
    assert config.components["blackboard"]["path"] == "world.sqlite"
    assert config.components["planner"]["workdir"] == "plans"


def test_the_lego_stage_3_configuration_names_files_that_exist_from_anywhere(tmp_path, monkeypatch):
    path = Path(__file__).resolve().parents[1] / "domains" / "lego" / "stage3" / "repac.toml"
    monkeypatch.chdir(tmp_path)
    config = load_config(path)
    for file in (*config.components["knowledge_base"].values(), config.components["planner"]["refresh"]):
        assert Path(file).is_file(), file


def test_unknown_robot_keys_are_refused_with_the_keys_the_factory_declares(tmp_path):
    from support import manager_with

    from repac_core.app import Application

    def factory(config):
        return "a robot"

    factory.keys = ("speed", "seed")
    manager = manager_with(repac_register_robots=lambda register: register("recorder", factory))
    path = tmp_path / "repac.toml"
    path.write_text('[robot]\nname = "recorder"\nsped = 0.5\n')
    with pytest.raises(ConfigError) as caught:
        Application.from_file(path, manager=manager)
    assert str(caught.value) == (f"{path}: robot.name: robot 'recorder': unknown key 'sped' "
                                 "(keys: name, speed, seed)")
    path.write_text('[robot]\nname = "recorder"\nspeed = 0.5\n')
    assert Application.from_file(path, manager=manager).robot == "a robot"


def test_the_simulated_cell_refuses_a_key_it_does_not_read(tmp_path):
    from repac_core import SkillsManager
    from repac_core.app import Application

    manager = SkillsManager()
    manager.load()
    path = tmp_path / "repac.toml"
    path.write_text('[robot]\nname = "mujoco_cell"\nlayuot = "layout.yaml"\n')
    with pytest.raises(ConfigError, match=r"robot 'mujoco_cell': unknown key 'layuot' \(keys: name, data_dir, layout, "
                                          r"seed\)"):
        Application.from_file(path, manager=manager)


def test_a_yaml_error_names_the_file_and_the_line(tmp_path):
    from support import manager_with

    from repac_core.errors import PlanError
    from repac_core.plan import load_plan

    path = tmp_path / "broken.yaml"
    path.write_text("steps:\n  - skill: state_machine\n    parameters: {a: [1, 2}\n")
    with pytest.raises(PlanError) as caught:
        load_plan(path, manager_with().describe)
    assert "<unicode string>" not in str(caught.value)
    assert f'in "{path}", line 3' in str(caught.value)


def test_repac_config_names_the_default_configuration(tmp_path, monkeypatch, capsys):
    from support import manager_with

    from repac_core.cli import main

    config = tmp_path / "elsewhere.toml"
    config.write_text('[robot]\nname = "nope"\n')
    plan = tmp_path / "plan.yaml"
    plan.write_text("steps: []\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("REPAC_CONFIG", str(config))
    assert main(["run", str(plan)], manager=manager_with()) == 2
    assert f"{config}: robot.name: unknown robot 'nope'" in capsys.readouterr().err
    monkeypatch.setenv("REPAC_CONFIG", str(tmp_path / "missing.toml"))
    assert main(["run", str(plan)], manager=manager_with()) == 2
    assert f"{tmp_path / 'missing.toml'}: no such file (named by $REPAC_CONFIG)" in capsys.readouterr().err

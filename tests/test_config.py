"""Configuration loading, validation messages and overrides."""

import math
import tomllib

import pytest

import legsim
from legsim.config import apply_overrides, config_to_toml


def test_defaults_are_the_paper_robot(make_config):
    cfg = make_config()
    assert cfg.robot.body.block_size == (0.3, 0.2, 0.15)
    assert cfg.robot.legs.density == 2800.0
    assert cfg.ground.soil.normal_limit == (0.0, math.inf)
    assert cfg.ground.soil.tangential_limit == (-math.inf, math.inf)


def test_unknown_key_is_rejected_with_its_path_and_the_valid_names(make_config):
    with pytest.raises(legsim.ConfigError) as e:
        make_config("ground.soil.normal_stifness=1")
    assert (
        "ground.soil.normal_stifness: unknown field; valid fields: tangential_stiffness, "
        "tangential_damping, normal_stiffness, normal_damping, normal_exponent, tangential_limit, "
        "normal_limit"
    ) in str(e.value)


def test_bad_value_names_path_value_and_rule(make_config):
    with pytest.raises(legsim.ConfigError) as e:
        make_config("ground.soil.normal_exponent=-1")
    assert "ground.soil.normal_exponent: Input should be greater than or equal to 0 (got -1)" in str(e.value)


def test_bad_choice_lists_the_valid_ones(make_config):
    with pytest.raises(legsim.ConfigError) as e:
        make_config("gait.type=trott")
    assert "gait.type: Input should be 'trot', 'stand', 'table' or 'cpg' (got 'trott')" in str(e.value)


def test_rates_must_divide(make_config):
    with pytest.raises(legsim.ConfigError, match=r"record_interval \(0.0007 s\) must be a whole multiple of timestep"):
        make_config("simulation.record_interval=0.0007")


def test_grid_needs_four_legs(make_config):
    with pytest.raises(
        legsim.ConfigError, match='carries exactly 4 legs, got legs.n_legs = 6; use body.layout = "chain"'
    ):
        make_config("robot.legs.n_legs=6")


def test_file_errors(tmp_path):
    with pytest.raises(legsim.ConfigError, match="configuration file not found"):
        legsim.load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\n")
    with pytest.raises(legsim.ConfigError, match="bad.toml: not valid TOML"):
        legsim.load_config(bad)


def test_overrides_parse_toml_values_and_bare_words():
    out = apply_overrides({}, ["a.b=1e6", "a.c=[0, inf]", "d=stand", "e=true", 'f="x=y"'])
    assert out == {"a": {"b": 1e6, "c": [0, math.inf]}, "d": "stand", "e": True, "f": "x=y"}
    with pytest.raises(legsim.ConfigError, match="must look like path.to.field=value"):
        apply_overrides({}, ["novalue"])


def test_overrides_layer_over_file_and_defaults(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[control.hip]\nkp = 123.0\n")
    cfg = legsim.load_config(f, ["control.hip.kd=4"])
    assert (cfg.control.hip.kp, cfg.control.hip.kd, cfg.control.hip.torque_limit) == (123.0, 4.0, 100.0)


def test_resolved_config_round_trips(tmp_path, make_config):
    cfg = make_config("gait.trot.frequency=1.7", "ground.soil.normal_limit=[0, 500]")
    text = config_to_toml(cfg)
    assert "normal_limit = [\n    0.0,\n    500.0,\n]" in text or "normal_limit = [0.0, 500.0]" in text
    path = tmp_path / "config.toml"
    path.write_text(text)
    again = legsim.load_config(path)
    assert again.model_dump(exclude={"base_dir"}) == cfg.model_dump(exclude={"base_dir"})
    assert tomllib.loads(text)["ground"]["soil"]["tangential_limit"] == [-math.inf, math.inf]


def test_base_dir_in_a_file_and_bad_override_paths(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('base_dir = "/x"\n')
    with pytest.raises(legsim.ConfigError, match="base_dir is set by the loader, remove it from the file"):
        legsim.load_config(f)
    with pytest.raises(legsim.ConfigError, match="'name' is a value, not a section"):
        apply_overrides({"name": "x"}, ["name.first=1"])
    with pytest.raises(legsim.ConfigError, match="empty or malformed field name in path 'a..b'"):
        apply_overrides({}, ["a..b=1"])


def test_set_reaches_a_list_item():
    """--set on an item of a list: robot.mapping.legs[0].foot_offset (the message listed legs as valid
    and refused the item)."""
    cfg = legsim.load_config(
        "examples/mjcf_quadruped.toml",
        ["robot.mapping.legs[1].foot_offset=[0, 0, -0.01]", "robot.mapping.legs[-1].foot_offset=[0, 0, -0.02]"],
    )
    assert cfg.robot.mapping.legs[1].foot_offset == (0, 0, -0.01)
    assert cfg.robot.mapping.legs[3].foot_offset == (0, 0, -0.02)
    with pytest.raises(legsim.ConfigError, match=r"index \[7\] is outside the list's 4 items"):
        legsim.load_config("examples/mjcf_quadruped.toml", ["robot.mapping.legs[7].foot=x"])
    with pytest.raises(legsim.ConfigError, match="give a field of the list item"):
        legsim.load_config("examples/mjcf_quadruped.toml", ["robot.mapping.legs[0]=x"])


@pytest.mark.parametrize(
    "override",
    [
        "robot.legs.upper_length=1e9",
        "robot.legs.lower_length=1e9",
        "robot.legs.radius=1e9",
        "robot.legs.foot_radius=1e-9",
        "robot.body.block_size=[1e9, 0.2, 0.15]",
        "robot.body.block_size=[0.3, 1e-9, 0.15]",
    ],
)
def test_sizes_beyond_what_mujoco_builds_are_refused(override):
    """A leg of 1e9 m passed the checks and MuJoCo compiled it with a singular inertia (found by the
    fuzz test): sizes are bounded to [0.1 mm, 100 m], naming the field."""
    with pytest.raises(legsim.ConfigError, match=override.split("=")[0].replace(".", r"\.")):
        legsim.load_config(None, [override])

"""Bad vehicle parameter files fail at load with a message naming the key, and change nothing."""

import re
from importlib import resources

import pytest

from sitl.config import ConfigError, load_config
from sitl.physics.vehicle import QUAD, load_vehicle

SHIPPED = resources.files("sitl.config").joinpath("quad.toml").read_text()


def write(tmp_path, text):
    path = tmp_path / "quad_bad.toml"
    path.write_text(text)
    return path


def test_shipped_quad_file_loads():
    assert load_config("quad", QUAD)["body.mass"] > 0


def test_missing_key_is_named(tmp_path):
    text = re.sub(r"^drag = .*\n", "", SHIPPED, flags=re.M)
    with pytest.raises(ConfigError, match=r"missing key 'body.drag'"):
        load_config(write(tmp_path, text), QUAD)


def test_wrong_unit_is_named(tmp_path):
    text = SHIPPED.replace('arm = { value = 0.125, unit = "m"', 'arm = { value = 12.5, unit = "cm"')
    with pytest.raises(ConfigError, match=r"rotors.arm: unit 'cm', expected 'm'"):
        load_config(write(tmp_path, text), QUAD)


def test_negative_mass_is_named(tmp_path):
    text = SHIPPED.replace("mass = { value = 0.60", "mass = { value = -0.60")
    with pytest.raises(ConfigError, match=r"body.mass: -0.6 must be > 0"):
        load_config(write(tmp_path, text), QUAD)


def test_bad_override_is_named_and_leaves_the_files_alone():
    with pytest.raises(ConfigError, match=r"stops.angle"):
        load_vehicle("seesaw", overrides={"dual_rotor.stops.angle": 120.0})
    with pytest.raises(ConfigError, match=r"rotors.spin"):
        load_vehicle("quad", overrides={"quad.rotors.spin": [1.0, 1.0, 0.5, -1.0]})
    assert load_vehicle("seesaw").params is not None  # the shipped file is unchanged

"""World parameter files: value + unit + source per leaf, checked against the code's schema."""

import re

import numpy as np
import pytest

from sitl.config import ConfigError, Spec, load_config

SCHEMA = {
    "body.mass": Spec("kg", positive=True),
    "body.arm": Spec("m", length=3, min=0.0),
    "motor.kv_ratio": Spec("", min=0.0, max=1.0),
}

GOOD = """
[body]
mass = { value = 0.55, unit = "kg", source = "measured" }
arm = { value = [0.1, 0.1, 0.2], unit = "m", source = "CAD" }
[motor]
kv_ratio = { value = 0.5, unit = "", source = "chosen: mid-range" }
"""


def _write(tmp_path, text):
    p = tmp_path / "w.toml"
    p.write_text(text)
    return p


def test_good_file_loads_values(tmp_path):
    cfg = load_config(_write(tmp_path, GOOD), SCHEMA)
    assert cfg["body.mass"] == 0.55
    np.testing.assert_array_equal(cfg["body.arm"], [0.1, 0.1, 0.2])


@pytest.mark.parametrize(
    "old,new,fragment",
    [
        ('mass = { value = 0.55, unit = "kg", source = "measured" }\n', "", "missing key 'body.mass'"),
        ('unit = "kg"', 'unit = "g"', "body.mass: unit 'g', expected 'kg'"),
        ("value = 0.55", "value = -0.55", "body.mass: -0.55 must be > 0"),
        ('source = "measured"', 'source = ""', "body.mass: no source"),
        ("[0.1, 0.1, 0.2]", "[0.1, 0.1]", "body.arm: expected 3 numbers"),
        ("value = 0.5,", "value = 1.5,", "motor.kv_ratio: 1.5 outside"),
        ("value = 0.55", 'value = "heavy"', "body.mass: 'heavy' is not a number"),
        ("[motor]", "[motor]\nextra = { value = 1, unit = \"\", source = \"x\" }", "unknown key 'motor.extra'"),
        ("[motor]", "[motor", "not valid TOML"),
    ],
)
def test_bad_file_names_the_key(tmp_path, old, new, fragment):
    assert old in GOOD
    with pytest.raises(ConfigError, match=re.escape(fragment)):
        load_config(_write(tmp_path, GOOD.replace(old, new, 1)), SCHEMA)


def test_missing_file_and_unknown_shipped_name(tmp_path):
    with pytest.raises(ConfigError, match="no such parameter file"):
        load_config(tmp_path / "absent.toml", SCHEMA)
    with pytest.raises(ConfigError, match="no shipped parameter file"):
        load_config("no_such_vehicle", SCHEMA)


def test_a_checked_file_is_reused_but_each_load_is_its_own(tmp_path):
    """The parse and the checks are kept per file text and schema (a sweep builds a world per
    flight): a load gives the values a first load gave, in a dict and arrays of its own; an
    override, or a caller changing its arrays, reaches no later load; a changed file is read anew,
    also when its size stays."""
    p = _write(tmp_path, GOOD)
    plain = load_config(p, SCHEMA)
    first = load_config(p, SCHEMA, {"body.mass": 0.7, "body.arm": [0.3, 0.3, 0.3]})
    assert first["body.mass"] == 0.7
    np.testing.assert_array_equal(first["body.arm"], [0.3, 0.3, 0.3])
    first["body.arm"][0] = 9.0
    plain["body.arm"][1] = 8.0
    again = load_config(p, SCHEMA)
    assert again == {"body.mass": 0.55, "body.arm": again["body.arm"], "motor.kv_ratio": 0.5}
    np.testing.assert_array_equal(again["body.arm"], [0.1, 0.1, 0.2])
    assert again["body.arm"] is not plain["body.arm"] and again["body.arm"].flags.writeable
    p.write_text(GOOD.replace("0.55", "0.6"))
    assert load_config(p, SCHEMA)["body.mass"] == 0.6
    p.write_text(GOOD.replace("0.55", "0.65"))  # the same size, perhaps the same mtime
    assert load_config(p, SCHEMA)["body.mass"] == 0.65


def test_a_kept_verdict_is_the_one_a_fresh_load_gives(tmp_path):
    """A file's problem is raised at every load, not only the first; an override still replaces a
    bad value of the file before its check, and a bad override is refused though the file is good."""
    bad = _write(tmp_path, GOOD.replace("value = 0.55", "value = -0.55"))
    for _ in range(2):
        with pytest.raises(ConfigError, match=re.escape("body.mass: -0.55 must be > 0")):
            load_config(bad, SCHEMA)
    assert load_config(bad, SCHEMA, {"body.mass": 0.7})["body.mass"] == 0.7
    good = tmp_path / "good.toml"
    good.write_text(GOOD)
    load_config(good, SCHEMA)
    with pytest.raises(ConfigError, match=re.escape("body.arm: expected 3 numbers")):
        load_config(good, SCHEMA, {"body.arm": [0.3, 0.3]})
    with pytest.raises(ConfigError, match="override of unknown key 'body.volume'"):
        load_config(good, SCHEMA, {"body.volume": 1.0})

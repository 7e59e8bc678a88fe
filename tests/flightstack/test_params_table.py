"""ParamTable: metadata rules, range checks that change nothing on failure, atomic save/load."""

import math
import re

import pytest

from flightstack.params import ParamDef, ParamError, ParamTable, ParamType


def _table() -> ParamTable:
    return ParamTable(
        [
            ParamDef("TFB_ENABLE", ParamType.INT, "", 0, 1, 1, "thrust feedback on"),
            ParamDef("ATT_P", ParamType.FLOAT, "N m/rad", 0.0, 10.0, 0.5, "attitude P gain"),
        ]
    )


def test_defaults_and_order():
    t = _table()
    assert t.names() == ["TFB_ENABLE", "ATT_P"]
    assert t["TFB_ENABLE"] == 1 and isinstance(t["TFB_ENABLE"], int)
    assert t["ATT_P"] == 0.5


@pytest.mark.parametrize(
    "name,value,fragment",
    [
        ("TFB_ENABLE", 2, "outside [0, 1]"),
        ("TFB_ENABLE", 0.5, "not an integer"),
        ("ATT_P", math.nan, "not a finite number"),
        ("ATT_P", "abc", "not a number"),
        ("ATT_P", -0.1, "outside"),
        ("NOPE_X", 1, "no such parameter"),
    ],
)
def test_rejected_set_names_the_parameter_and_changes_nothing(name, value, fragment):
    t = _table()
    before = t.snapshot()
    with pytest.raises(ParamError, match=re.escape(fragment)):
        t.set(name, value)
    assert t.snapshot() == before


def test_real32_for_integer_parameter_is_accepted_as_int():
    t = _table()
    assert t.set("TFB_ENABLE", 0.0) == 0 and isinstance(t["TFB_ENABLE"], int)


def test_update_is_all_or_nothing():
    t = _table()
    with pytest.raises(ParamError):
        t.update({"ATT_P": 2.0, "TFB_ENABLE": 7})
    assert t["ATT_P"] == 0.5


def test_listeners_see_accepted_sets_only():
    t = _table()
    seen = []
    t.subscribe(lambda n, v: seen.append((n, v)))
    t.set("ATT_P", 1.25)
    with pytest.raises(ParamError):
        t.set("ATT_P", 99)
    assert seen == [("ATT_P", 1.25)]


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(name="TOO_LONG_NAME_1234", type=ParamType.INT, unit="", min=0, max=1, default=0, description=""),
        dict(name="lower_case", type=ParamType.INT, unit="", min=0, max=1, default=0, description=""),
        dict(name="NOPREFIX", type=ParamType.INT, unit="", min=0, max=1, default=0, description=""),
        dict(name="ATT_X", type=ParamType.FLOAT, unit="", min=0, max=1, default=2, description=""),
        dict(name="ATT_Y", type=ParamType.INT, unit="", min=0, max=1.5, default=0, description=""),
    ],
)
def test_bad_definitions_are_refused(kwargs):
    with pytest.raises(ParamError):
        ParamDef(**kwargs)


def test_save_load_roundtrip(tmp_path):
    t = _table()
    t.set("ATT_P", 3.75)
    t.set("TFB_ENABLE", 0)
    path = tmp_path / "p.toml"
    t.save(path)
    fresh = _table()
    fresh.load(path)
    assert fresh.snapshot() == t.snapshot()
    assert not [p for p in tmp_path.iterdir() if p.name != "p.toml"], "temporary file left behind"


@pytest.mark.parametrize(
    "text,fragment",
    [
        ("ATT_P = 2.0\nTFB_ENABLE = 5\n", "TFB_ENABLE"),
        ("ATT_P = \n", "not valid TOML"),
        ("BOGUS_P = 1\n", "no such parameter"),
        ("[ATT]\nP = 1\n", "is a table"),
    ],
)
def test_bad_file_changes_nothing(tmp_path, text, fragment):
    t = _table()
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParamError, match=re.escape(fragment)):
        t.load(path)
    assert t["ATT_P"] == 0.5 and t["TFB_ENABLE"] == 1


def test_missing_file(tmp_path):
    with pytest.raises(ParamError, match="no such parameter file"):
        _table().load(tmp_path / "absent.toml")

"""QGC WPL 110: round trip, agreement with MAVProxy's own loader, errors naming the line."""

import math

import pytest
from mission.mavlink2 import mavutil  # noqa: F401  (MAVLink 2 before mavwp loads mavutil)
from pymavlink import mavwp  # noqa: E402

from mission import wpl
from mission.wpl import MissionItem, WplError

ITEMS = [
    MissionItem(seq=0, frame=0, command=16, params=(0, 0, 0, 0), x=-27.4975, y=153.0137, z=20.0, current=True),
    MissionItem(seq=1, frame=3, command=22, params=(0, 0, 0, math.nan), x=0.0, y=0.0, z=1.5),
    MissionItem(seq=2, frame=3, command=19, params=(12.5, 0, 0, 0), x=-27.49751234, y=153.01371234, z=1.5),
    MissionItem(seq=3, frame=3, command=21, params=(0, 0, 0, 0), x=0.0, y=0.0, z=0.0, autocontinue=False),
]


def test_round_trip(tmp_path):
    path = tmp_path / "m.waypoints"
    wpl.save(ITEMS, path)
    back = wpl.load(path)
    assert [(i.seq, i.frame, i.command, i.x, i.y, i.z, i.current, i.autocontinue) for i in back] == [
        (i.seq, i.frame, i.command, i.x, i.y, i.z, i.current, i.autocontinue) for i in ITEMS
    ]
    assert back[2].params[0] == 12.5 and math.isnan(back[1].params[3])
    assert back[2].command_name == "MAV_CMD_NAV_LOITER_TIME"


def test_mavproxy_loader_reads_what_we_write(tmp_path):
    path = tmp_path / "m.waypoints"
    wpl.save(ITEMS, path)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == 4
    w = loader.wp(2)
    assert (w.command, w.frame, w.param1, w.z) == (19, 3, 12.5, 1.5)
    assert w.x == pytest.approx(-27.49751234, abs=1e-8)


def test_we_read_what_mavproxy_writes(tmp_path):
    loader = mavwp.MAVWPLoader()
    loader.load(str(wpl.shipped("hover_over_fan")))
    path = tmp_path / "mavproxy.waypoints"
    loader.save(str(path))
    items = wpl.load(path)
    assert [i.command for i in items] == [16, 22, 19, 21]


def test_shipped_hover_over_fan_mission():
    items = wpl.load(wpl.shipped("hover_over_fan"))
    names = [i.command_name for i in items]
    assert names == ["MAV_CMD_NAV_WAYPOINT", "MAV_CMD_NAV_TAKEOFF", "MAV_CMD_NAV_LOITER_TIME", "MAV_CMD_NAV_LAND"]
    assert items[1].z > 0 and items[2].params[0] > 0


def test_comments_and_blank_lines_are_skipped():
    text = "QGC WPL 110\n# home\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n\n"
    assert wpl.parse(text)[0].z == 3.0


@pytest.mark.parametrize(
    "body, message",
    [
        ("0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t1\n", r"m:3: expected 12 fields, got 11"),
        ("0\t1\t0\t16\t0\t0\t0\t0\tabc\t2\t3\t1\n", r"m:3: x 'abc' is not a number"),
        ("0\t1\t0\t16\t0\t0\t0\t0\t1\t2\tinf\t1\n", r"m:3: z 'inf' is not a finite number"),
        ("0\t1\t0\t99999\t0\t0\t0\t0\t1\t2\t3\t1\n", r"m:3: command 99999 is not a known value"),
        ("0\t1\t77\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", r"m:3: frame 77 is not a known value"),
        ("0\t2\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", r"m:3: current flag 2"),
        ("1\t0\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", r"m:3: index 1, expected 0"),
        ("", r"m: no mission items"),
    ],
)
def test_corrupt_file_names_the_line(body, message):
    with pytest.raises(WplError, match=message):
        wpl.parse("QGC WPL 110\n# comment\n" + body, "m")


def test_wrong_header():
    with pytest.raises(WplError, match=r"m:1: expected header"):
        wpl.parse("QGC WPL 100\n", "m")


def test_missing_file(tmp_path):
    with pytest.raises(WplError, match="cannot read mission file"):
        wpl.load(tmp_path / "nope.waypoints")

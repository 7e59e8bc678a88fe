"""Mission items as the vehicle stores them, and the checks an uploaded item must pass.

Item 0 is home, as in ArduPilot (MAVProxy's QGC WPL files and MAVSDK's ArduPilot uploads both send
it); execution starts at item 1. x/y are degrees in global frames and metres in local ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack.commander.geo import GeoOrigin
from flightstack.types import Vec3

NAV_COMMANDS = frozenset({
    mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_TIME, mav.MAV_CMD_NAV_TAKEOFF,
    mav.MAV_CMD_NAV_LAND, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, mav.MAV_CMD_NAV_DELAY,
})
DO_COMMANDS = frozenset({mav.MAV_CMD_DO_CHANGE_SPEED, mav.MAV_CMD_DO_SET_PARAMETER})
GLOBAL_FRAMES = frozenset({
    mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT,
    mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
})
RELATIVE_FRAMES = frozenset({mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
LOCAL_FRAMES = frozenset({mav.MAV_FRAME_LOCAL_NED})
MISSION_FRAMES = GLOBAL_FRAMES | LOCAL_FRAMES | {mav.MAV_FRAME_MISSION}


@dataclass(frozen=True, slots=True)
class MissionItem:
    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: float  # deg (global frames) or m (local)
    y: float
    z: float  # m: altitude (global frames, up) or NED down (local)
    mission_type: int = mav.MAV_MISSION_TYPE_MISSION


def item_problem(item: MissionItem) -> tuple[int, str] | None:
    """(MAV_MISSION_RESULT, reason) if the vehicle cannot fly this item, else None."""
    if item.seq == 0:
        return None  # home: stored and echoed, never flown
    if item.command not in NAV_COMMANDS | DO_COMMANDS:
        return mav.MAV_MISSION_UNSUPPORTED, f"item {item.seq}: command {item.command} not supported"
    if item.command in NAV_COMMANDS and item.frame not in MISSION_FRAMES:
        return mav.MAV_MISSION_UNSUPPORTED_FRAME, f"item {item.seq}: frame {item.frame} not supported"
    if item.command in NAV_COMMANDS and not all(math.isfinite(v) for v in (item.x, item.y, item.z)):
        return mav.MAV_MISSION_INVALID, f"item {item.seq}: position is not finite"
    if item.frame in GLOBAL_FRAMES and not (abs(item.x) <= 90.0 and abs(item.y) <= 180.0):
        return mav.MAV_MISSION_INVALID_PARAM5_X, f"item {item.seq}: latitude/longitude out of range"
    if item.command in (mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_TIME, mav.MAV_CMD_NAV_DELAY):
        if not (_default(item.param1, 0.0) >= 0.0):  # NAV_DELAY's -1 (time of day) is not supported
            return mav.MAV_MISSION_INVALID_PARAM1, f"item {item.seq}: hold time must be >= 0 s"
    if item.command == mav.MAV_CMD_DO_CHANGE_SPEED and not (0.0 < _default(item.param2, -1.0) <= 20.0):
        return mav.MAV_MISSION_INVALID_PARAM2, f"item {item.seq}: speed must be in (0, 20] m/s"
    if item.command == mav.MAV_CMD_DO_SET_PARAMETER and not (
        math.isfinite(item.param1) and item.param1 == int(item.param1) and math.isfinite(item.param2)
    ):
        return mav.MAV_MISSION_INVALID_PARAM1, f"item {item.seq}: parameter index and value must be numbers"
    return None


def _default(value: float, default: float) -> float:
    """Unused mission parameters may arrive as NaN: they mean 'default'."""
    return default if math.isnan(value) else value


def hold_time_s(item: MissionItem) -> float:
    return _default(item.param1, 0.0)


def item_target(item: MissionItem, origin: GeoOrigin, home: Vec3, here: Vec3) -> Vec3:
    """The NED point an item flies to; lat = lon = 0 means 'here', as in ArduPilot."""
    if item.frame in LOCAL_FRAMES:
        return (item.x, item.y, item.z)
    if item.x == 0.0 and item.y == 0.0:
        north, east = here[0], here[1]
    else:
        north, east = origin.to_ned_xy(item.x, item.y)
    down = home[2] - item.z if item.frame in RELATIVE_FRAMES or item.frame == mav.MAV_FRAME_MISSION else origin.alt_m - item.z
    return (north, east, down)

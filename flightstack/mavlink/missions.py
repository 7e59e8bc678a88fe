"""The MAVLink mission protocol: upload, download, clear, set-current; mission, fence and rally types.

Upload is driven by the vehicle (MISSION_COUNT -> MISSION_REQUEST_INT per item -> MISSION_ACK);
each item is checked on arrival and a bad one ends the upload with the matching MISSION_ACK error,
leaving the stored mission as it was. Fence and rally are answered (count 0) but not stored:
this vehicle enforces neither, so an upload of them is refused as unsupported.
"""

from __future__ import annotations

from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack.commander.commander import CommandRefused, Commander
from flightstack.commander.mission import GLOBAL_FRAMES, MissionItem, item_problem

MAX_ITEMS = 500
MISSION = mav.MAV_MISSION_TYPE_MISSION


def _scale(frame: int) -> float:
    """MISSION_ITEM_INT's x/y scale: 1e7 for degrees, 1e4 for metres (local frames)."""
    return 1e7 if frame in GLOBAL_FRAMES else 1e4


def item_from_message(msg, is_int: bool) -> MissionItem:
    s = _scale(msg.frame) if is_int else 1.0
    return MissionItem(
        msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue,
        msg.param1, msg.param2, msg.param3, msg.param4, msg.x / s, msg.y / s, msg.z, msg.mission_type,
    )


def item_message(item: MissionItem, target: tuple[int, int], as_int: bool):
    if as_int:
        s = _scale(item.frame)
        return mav.MAVLink_mission_item_int_message(
            *target, item.seq, item.frame, item.command, item.current, item.autocontinue,
            item.param1, item.param2, item.param3, item.param4,
            int(round(item.x * s)), int(round(item.y * s)), item.z, item.mission_type,
        )
    return mav.MAVLink_mission_item_message(
        *target, item.seq, item.frame, item.command, item.current, item.autocontinue,
        item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z, item.mission_type,
    )


def _src(msg) -> tuple[int, int]:
    return msg.get_srcSystem(), msg.get_srcComponent()


def _acker(msg, reply: Callable, mission_type: int) -> Callable[[int], None]:
    return lambda code: reply(mav.MAVLink_mission_ack_message(*_src(msg), code, mission_type))


class MissionProtocol:
    def __init__(self, commander: Commander, say: Callable[[int, str], None]) -> None:
        self.cmd = commander
        self.say = say
        self._upload: dict | None = None  # source, count, items so far

    def request_list(self, msg, reply: Callable) -> None:
        count = len(self.cmd.mission) if msg.mission_type == MISSION else 0
        reply(mav.MAVLink_mission_count_message(*_src(msg), count, msg.mission_type))

    def request_item(self, msg, reply: Callable, as_int: bool) -> None:
        items = self.cmd.mission if msg.mission_type == MISSION else []
        if not 0 <= msg.seq < len(items):
            reply(mav.MAVLink_mission_ack_message(*_src(msg), mav.MAV_MISSION_INVALID_SEQUENCE, msg.mission_type))
            return
        reply(item_message(items[msg.seq], _src(msg), as_int))

    def count(self, msg, reply: Callable) -> None:
        ack = _acker(msg, reply, msg.mission_type)
        if msg.mission_type != MISSION:
            ack(mav.MAV_MISSION_ACCEPTED if msg.count == 0 else mav.MAV_MISSION_UNSUPPORTED)
            return
        if msg.count == 0:
            self._commit([], ack)
            return
        if msg.count > MAX_ITEMS:
            self.say(4, f"Mission: {msg.count} items, at most {MAX_ITEMS}")
            ack(mav.MAV_MISSION_NO_SPACE)
            return
        self._upload = {"src": _src(msg), "count": msg.count, "items": []}
        reply(mav.MAVLink_mission_request_int_message(*_src(msg), 0, MISSION))

    def item(self, msg, reply: Callable, is_int: bool) -> None:
        up = self._upload
        if up is None or up["src"] != _src(msg) or msg.mission_type != MISSION:
            return  # not part of an upload we run: ignore
        ack = _acker(msg, reply, MISSION)
        expected = len(up["items"])
        if msg.seq != expected:
            if msg.seq < expected:  # a retransmission: ask again for the one we need
                reply(mav.MAVLink_mission_request_int_message(*_src(msg), expected, MISSION))
            return
        item = item_from_message(msg, is_int)
        problem = item_problem(item)
        if problem is not None:
            self._upload = None
            self.say(4, f"Mission rejected: {problem[1]}")
            ack(problem[0])
            return
        up["items"].append(item)
        if len(up["items"]) < up["count"]:
            reply(mav.MAVLink_mission_request_int_message(*_src(msg), len(up["items"]), MISSION))
            return
        self._upload = None
        self._commit(up["items"], ack)

    def clear_all(self, msg, reply: Callable) -> None:
        ack = _acker(msg, reply, msg.mission_type)
        if msg.mission_type in (MISSION, mav.MAV_MISSION_TYPE_ALL):
            self._commit([], ack)
        else:
            ack(mav.MAV_MISSION_ACCEPTED)  # nothing stored for fence / rally

    def _commit(self, items: list[MissionItem], ack: Callable) -> None:
        try:
            self.cmd.load_mission(items)
        except CommandRefused as e:
            self.say(4, e.reason)
            ack(mav.MAV_MISSION_DENIED)
            return
        if items:
            self.say(6, f"Mission: {len(items) - 1} items stored")
        ack(mav.MAV_MISSION_ACCEPTED)

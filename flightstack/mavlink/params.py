"""The MAVLink parameter protocol over the ParamTable (plain-number, C-cast encoding).

PARAM_REQUEST_LIST queues every PARAM_VALUE (sent in bursts by `pump`, so a long list does not
flood a socket in one frame). PARAM_SET range-checks through the table and echoes the stored value
in the parameter's own type; a refusal echoes the unchanged value, says why in a STATUSTEXT and
answers PARAM_ERROR, as does an unknown name (so MAVSDK fails at once with DOES_NOT_EXIST).
Every accepted change, whoever made it, is announced on all links at the next `pump`.
"""

from __future__ import annotations

from collections import deque
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack.params import ParamError, ParamTable, ParamType

BURST = 64  # PARAM_VALUEs per frame per request


class ParamProtocol:
    def __init__(self, table: ParamTable, say: Callable[[int, str], None]) -> None:
        self.table = table
        self.say = say
        self._names = table.names()
        self._index = {n: i for i, n in enumerate(self._names)}
        self._queue: deque = deque()  # (reply, index)
        self._changed: list[str] = []  # accepted sets from anywhere (GCS, mission, SITL), to announce
        table.subscribe(lambda name, value: self._changed.append(name))

    def value_message(self, name: str):
        d = self.table.definition(name)
        ptype = mav.MAV_PARAM_TYPE_INT32 if d.type is ParamType.INT else mav.MAV_PARAM_TYPE_REAL32
        return mav.MAVLink_param_value_message(
            name.encode(), float(self.table[name]), ptype, len(self._names), self._index[name]
        )

    def request_list(self, reply: Callable) -> None:
        self._queue.extend((reply, i) for i in range(len(self._names)))

    def pump(self, broadcast: Callable) -> None:
        """Announce changed values on every link, then the next burst of requested lists."""
        if not (self._changed or self._queue):  # every frame but a few
            return
        for name in dict.fromkeys(self._changed):
            broadcast(self.value_message(name))
        self._changed.clear()
        for _ in range(min(BURST, len(self._queue))):
            reply, i = self._queue.popleft()
            reply(self.value_message(self._names[i]))

    def request_read(self, msg, reply: Callable) -> None:
        name = self._lookup(msg.param_id, msg.param_index)
        if name is None:
            reply(self._error(msg, mav.MAV_PARAM_ERROR_DOES_NOT_EXIST))
        else:
            reply(self.value_message(name))

    def set(self, msg, reply: Callable) -> None:
        name = self._lookup(msg.param_id, -1)
        if name is None:
            self.say(4, f"Param {str(msg.param_id)[:16]!r} does not exist")
            reply(self._error(msg, mav.MAV_PARAM_ERROR_DOES_NOT_EXIST))
            return
        try:
            self.table.set(name, msg.param_value)
        except ParamError as e:
            self.say(4, f"Param refused: {e}")
            reply(self._error(msg, mav.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE))
            reply(self.value_message(name))

    def _lookup(self, param_id, index: int) -> str | None:
        if index == -1:
            name = param_id if isinstance(param_id, str) else ""
            return name if name in self._index else None
        if 0 <= index < len(self._names):
            return self._names[index]
        return None

    @staticmethod
    def _error(msg, code: int):
        name = msg.param_id if isinstance(msg.param_id, str) else ""
        index = getattr(msg, "param_index", -1)
        return mav.MAVLink_param_error_message(
            msg.get_srcSystem(), msg.get_srcComponent(), name.encode("utf-8", "replace")[:16], index, code
        )

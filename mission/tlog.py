"""Read a MAVLink telemetry log (.tlog: 8-byte big-endian wall-clock us, then one packet) into arrays.

Time stamps come from the messages' own vehicle-time fields (time_boot_ms / time_usec), never
from the log's wall-clock prefix: a SITL running faster than real time, or a log replayed, keeps
its simulated timing. Only messages of one vehicle are read (the first system whose heartbeat
names an autopilot), so logs with several systems or the GCS's own traffic stay apart.
Anything that carries LOCAL_POSITION_NED or ATT_POS_MOCAP (ArduPilot, PX4, this SITL) is enough
for the position error.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from operator import itemgetter
from pathlib import Path

import numpy as np

from mission.fastmav import HOT, HotMessage
from mission.mavlink2 import mavutil
from mission.record import Series

MAV = mavutil.mavlink


class TlogError(ValueError):
    """An unreadable log, or one without the messages a computation needs."""


@dataclass(frozen=True)
class Telemetry:
    path: str
    system: int
    local_position: Series | None  # LOCAL_POSITION_NED x, y, z (m, NED)
    mocap: Series | None  # ATT_POS_MOCAP x, y, z (m, NED)
    attitude: Series | None  # ATTITUDE roll, pitch, yaw (rad)
    target: Series | None  # POSITION_TARGET_LOCAL_NED x, y, z (m, NED): the set-point, where sent
    named: dict[str, Series] = field(default_factory=dict)  # NAMED_VALUE_FLOAT by name
    texts: tuple[tuple[int, str], ...] = ()  # STATUSTEXT, stamped with the latest vehicle time seen before it

    def position(self) -> Series:
        """The vehicle's position: LOCAL_POSITION_NED where logged, else the mocap stream."""
        if self.local_position is not None:
            return self.local_position
        if self.mocap is not None:
            return self.mocap
        raise TlogError(f"{self.path}: no LOCAL_POSITION_NED or ATT_POS_MOCAP from system {self.system}")


class _Stream:
    def __init__(self) -> None:
        self.t: list[int] = []
        self.v: list[tuple[float, ...]] = []

    def add(self, t_us: int, values: tuple[float, ...]) -> None:
        # repeats and out-of-order packets carry no new information for a time series
        if not self.t or t_us > self.t[-1]:
            self.t.append(t_us)
            self.v.append(values)

    def series(self) -> Series | None:
        if not self.t:
            return None
        v = np.asarray(self.v, dtype=float)
        return Series(np.asarray(self.t, dtype=np.int64), v[:, 0] if v.shape[1] == 1 else v)


TYPES = frozenset({"LOCAL_POSITION_NED", "ATT_POS_MOCAP", "ATTITUDE", "POSITION_TARGET_LOCAL_NED", "NAMED_VALUE_FLOAT", "STATUSTEXT"})


# per hot message: its time_boot_ms and the values a stream keeps, read from a mission.fastmav
# HotMessage's values (the payload in the wire order of its layout) without an attribute per field
# (a hundred messages a simulated second each, in a trial's station)
_KEPT = {
    "ATTITUDE": ("time_boot_ms", "roll", "pitch", "yaw"),
    "LOCAL_POSITION_NED": ("time_boot_ms", "x", "y", "z"),
    "POSITION_TARGET_LOCAL_NED": ("time_boot_ms", "x", "y", "z", "type_mask"),
    "NAMED_VALUE_FLOAT": ("time_boot_ms", "name", "value"),
}
_HOT = {layout.kind: itemgetter(*(layout.index[n] for n in _KEPT[layout.kind])) for layout in HOT.values()}


class Collector:
    """Accumulates one vehicle's messages, from a file or live from a link (the trials feed it)."""

    def __init__(self, system: int) -> None:
        self.system = system
        self._lpos, self._mocap, self._att, self._target = _Stream(), _Stream(), _Stream(), _Stream()
        self._named: dict[str, _Stream] = {}
        self.texts: list[tuple[int, str]] = []
        self.last_t_us = 0  # the latest vehicle time seen

    def feed(self, m) -> None:
        kind = m.get_type()
        if kind not in TYPES or m.get_srcSystem() != self.system:
            return
        if type(m) is HotMessage:
            self._feed_hot(kind, _HOT[kind](m.values))
            return
        if kind == "STATUSTEXT":
            self.texts.append((self.last_t_us, m.text))
            return
        t = int(m.time_usec) if kind == "ATT_POS_MOCAP" else int(m.time_boot_ms) * 1000
        self.last_t_us = max(self.last_t_us, t)
        if kind == "LOCAL_POSITION_NED":
            self._lpos.add(t, (m.x, m.y, m.z))
        elif kind == "ATT_POS_MOCAP":
            self._mocap.add(t, (m.x, m.y, m.z))
        elif kind == "ATTITUDE":
            self._att.add(t, (m.roll, m.pitch, m.yaw))
        elif kind == "POSITION_TARGET_LOCAL_NED":
            if not m.type_mask & 0b111:  # a velocity- or acceleration-only target holds no position
                self._target.add(t, (m.x, m.y, m.z))
        else:
            self._named.setdefault(m.name, _Stream()).add(t, (m.value,))

    def _feed_hot(self, kind: str, v: tuple) -> None:
        """`feed`'s branches for a hot message's fields (`_HOT`: time_boot_ms first)."""
        t = v[0] * 1000
        if t > self.last_t_us:
            self.last_t_us = t
        if kind == "ATTITUDE":
            self._att.add(t, v[1:])
        elif kind == "LOCAL_POSITION_NED":
            self._lpos.add(t, v[1:])
        elif kind == "NAMED_VALUE_FLOAT":
            self._named.setdefault(v[1], _Stream()).add(t, v[2:])
        elif not v[4] & 0b111:  # POSITION_TARGET_LOCAL_NED: a velocity- or acceleration-only target holds no position
            self._target.add(t, v[1:4])

    def latest_position(self) -> tuple[float, float, float] | None:
        """The newest LOCAL_POSITION_NED (else mocap) sample, cheaply, for waits on a live link."""
        for stream in (self._lpos, self._mocap):
            if stream.v:
                return stream.v[-1]
        return None

    def telemetry(self, path: str = "<link>") -> Telemetry:
        return Telemetry(
            path=path,
            system=self.system,
            local_position=self._lpos.series(),
            mocap=self._mocap.series(),
            attitude=self._att.series(),
            target=self._target.series(),
            named={k: s for k, st in self._named.items() if (s := st.series()) is not None},
            texts=tuple(self.texts),
        )


def _messages(path: str):
    # the reader class directly: mavlink_connection would take a path with ':' for a UDP address
    conn = mavutil.mavlogfile(path, robust_parsing=True)
    try:
        while (m := conn.recv_msg()) is not None:
            yield m
    finally:
        conn.close()


def _vehicle_system(path: str) -> int:
    for m in _messages(path):
        if m.get_type() == "HEARTBEAT" and m.autopilot != MAV.MAV_AUTOPILOT_INVALID:
            return m.get_srcSystem()
    raise TlogError(f"{path}: no autopilot heartbeat: not a vehicle's telemetry log")


def read(path: str | os.PathLike, system: int | None = None) -> Telemetry:
    p = str(path)
    if not Path(p).is_file():
        raise TlogError(f"{p}: no such log file")
    c = Collector(_vehicle_system(p) if system is None else system)
    for m in _messages(p):
        c.feed(m)
    return c.telemetry(p)

"""A small pymavlink ground station for any ArduPilot-identified copter (this SITL, ArduPilot SITL).

Every wait goes through one receive loop (`wait`), so no message is lost while the station waits
for another: each one is written to the tlog (when recording), fed to the telemetry collector, and
passed to the registered hooks. On UDP the datagrams are decoded by mission.fastmav (the 100 Hz
telemetry without pymavlink's byte-by-byte parser, everything else with it). Timeouts are wall-clock guards only; what is measured comes from
the vehicle's own time stamps.

For a record that must be whole (a trial's), two options: `lossless` fails the next wait with
GcsError as soon as the vehicle's MAVLink sequence numbers show a message that never arrived, and
`ack_us` echoes the vehicle's time stamps back in a TIMESYNC (tc1 the station's clock, ts1 the
vehicle time it has read up to) each time they advance that much: a `flightstack sitl` started
with SIM_ACK_LEAD runs no further ahead of that echo, so it never sends more than the socket holds.
"""

from __future__ import annotations

import math
import select
import struct
import time
from collections import deque
from typing import Callable

from mission.fastmav import Decoder
from mission.mavlink2 import mavutil
from mission.tlog import Collector
from mission.wpl import MissionItem

MAV = mavutil.mavlink
MODES = {name: number for number, name in mavutil.mode_mapping_acm.items()}  # ArduCopter custom modes
_LOCAL_FRAMES = {MAV.MAV_FRAME_LOCAL_NED, MAV.MAV_FRAME_LOCAL_ENU, MAV.MAV_FRAME_LOCAL_OFFSET_NED, MAV.MAV_FRAME_BODY_OFFSET_NED}
GCS_SYSTEM, GCS_COMPONENT = 255, MAV.MAV_COMP_ID_MISSIONPLANNER
RESEND_S = 1.0  # wall-clock silence on the link after which an unanswered request is sent again
LINGER_S = 0.005  # wall-clock wait after the link wakes the station, to read what follows with it


class GcsError(RuntimeError):
    """The vehicle refused, or did not answer in time; the message says what was asked."""


def mission_item_int(item: MissionItem, target_system: int, target_component: int):
    """MISSION_ITEM_INT for an item: degrees * 1e7 in global frames, metres * 1e4 in local ones."""
    scale = 1e4 if item.frame in _LOCAL_FRAMES else 1e7
    return MAV.MAVLink_mission_item_int_message(
        target_system, target_component, item.seq, item.frame, item.command, int(item.current),
        int(item.autocontinue), *item.params, int(round(item.x * scale)), int(round(item.y * scale)),
        float(item.z), MAV.MAV_MISSION_TYPE_MISSION,
    )


class GroundStation:
    """Over a pymavlink connection (UDP, or anything that quacks like one)."""

    def __init__(self, conn, tlog_path: str | None = None, lossless: bool = False, ack_us: int | None = None) -> None:
        self.conn = conn
        # pymavlink's own logfile is not written by its UDP links: record here, in the tlog format
        self.tlog = open(tlog_path, "wb") if tlog_path is not None else None
        self.hooks: list[Callable] = []
        self.collector: Collector | None = None
        self.system = 0
        self.component = 0
        self.custom_mode = -1
        self.armed = False
        self._last_beat: int | None = None
        self._decoder = Decoder(conn.mav) if isinstance(conn, mavutil.mavudp) else None
        self._queue: deque = deque()  # decoded, not yet handled
        if lossless and self._decoder is None:
            raise ValueError("a lossless ground station follows the sequence numbers of a UDP link (udpin:/udpout:)")
        self.lossless = lossless
        self.ack_us = ack_us
        self.acked_us: int | None = None  # the vehicle time last echoed
        # whether the vehicle's process still runs (None: not known); a wait fails as soon as the link
        # is silent and it does not, instead of at its timeout
        self.alive: Callable[[], bool] | None = None

    @classmethod
    def open(cls, url: str, tlog_path: str | None = None, **options) -> "GroundStation":
        """`options`: `lossless`, `ack_us` (see the module's text)."""
        conn = mavutil.mavlink_connection(url, source_system=GCS_SYSTEM, source_component=GCS_COMPONENT)
        return cls(conn, tlog_path, **options)

    def close(self) -> None:
        self.conn.close()
        if self.tlog is not None:
            self.tlog.close()

    def __enter__(self) -> "GroundStation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the one receive loop ------------------------------------------------------------------
    def _handle(self, m) -> None:
        if self.tlog is not None:
            self.tlog.write(struct.pack(">Q", int(time.time() * 1e6)) + m.get_msgbuf())
        if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == self.system and m.get_srcComponent() == self.component:
            self.custom_mode = m.custom_mode
            self.armed = bool(m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
        if self.collector is not None:
            self.collector.feed(m)
        for hook in self.hooks:
            hook(m)

    def _t_us(self) -> int:
        """The latest vehicle time read (0 before connecting)."""
        return self.collector.last_t_us if self.collector is not None else 0

    def _beat(self) -> None:
        # a GCS heartbeat every second of vehicle time keeps its GCS-loss failsafe quiet, however
        # fast the vehicle's clock runs
        now = self._t_us()
        if self._last_beat is None or now - self._last_beat >= 1_000_000 or now < self._last_beat:
            self._last_beat = now
            self.conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def _ack(self, again: bool = False) -> None:
        """With `ack_us`: the vehicle time read up to, echoed once it has advanced `ack_us` since the
        last echo (or `again`: the link went silent, and an echo lost would hold the vehicle)."""
        if self.ack_us is None or self.collector is None:
            return
        now = self.collector.last_t_us
        if again or self.acked_us is None or now - self.acked_us >= self.ack_us:
            self.acked_us = now
            self.conn.mav.timesync_send(time.monotonic_ns(), now * 1000)

    def _check_whole(self, what: str) -> None:
        if self.lossless and self._decoder.lost:
            raise GcsError(f"telemetry lost while waiting for {what}: {self._decoder.gap}, {self._decoder.lost} "
                           f"message(s) in all by simulated time {self._t_us() * 1e-6:.2f} s; "
                           f"a record with holes is not measured")

    def wait(self, predicate: Callable, timeout: float, what: str, resend: Callable[[], None] | None = None):
        """The first received message for which predicate(msg) is true, or GcsError after `timeout` s.

        `resend` is called again only while the link stays silent for RESEND_S: a request sent
        before the vehicle listened, or lost. While messages flow it is never repeated: the answer
        is queued behind them, and a repeated take-off or schedule start would be obeyed twice."""
        if resend is not None:
            resend()
        now = time.monotonic()
        deadline, heard = now + timeout, now
        while True:
            self._beat()
            self._ack()
            now = time.monotonic()
            if now >= deadline:
                raise GcsError(f"no answer within {timeout:g} s while waiting for {what}")
            if now - heard >= RESEND_S:
                if resend is not None:
                    resend()
                self._ack(again=True)
                heard = now
            batch = self._receive(min(deadline - now, 0.2), linger=resend is None)
            self._check_whole(what)
            if not batch:
                if self.alive is not None and not self.alive():
                    raise GcsError(f"the vehicle's process exited while waiting for {what}")
                continue
            heard = time.monotonic()
            # the clocks, the resend and the heartbeat once per batch (a datagram is a vehicle frame),
            # not per message: at 500 messages a simulated second that was about a tenth of the station's time
            for i, m in enumerate(batch):
                if m.get_type() == "BAD_DATA":
                    continue
                self._handle(m)
                if predicate(m):
                    self._queue.extendleft(reversed(batch[i + 1:]))  # the rest, for the next wait
                    return m

    def _receive(self, timeout: float, linger: bool = True) -> list:
        """The messages received and not yet handled, waiting up to `timeout` s for one; [] if none
        came. `linger` False: read what woke the station at once (a wait for an answer: a vehicle
        holding its clock sends it alone, and the 5 ms were most of each of a trial's round trips)."""
        if self._decoder is None:
            m = self.conn.recv_match(blocking=True, timeout=timeout)
            return [] if m is None else [m]
        if not self._queue:
            if not self._read() and select.select([self.conn.port], [], [], timeout)[0]:
                # a vehicle many times faster than real time sends a datagram every few hundred us:
                # woken for each one, the station spent more on waking than on decoding; a few ms
                # later it reads a burst in one go (the socket buffer holds seconds of it)
                if linger:
                    time.sleep(LINGER_S)
                self._read()
        batch = list(self._queue)
        self._queue.clear()
        return batch

    def _read(self) -> bool:
        """Decode every datagram waiting on the socket into the queue; whether there was one."""
        got = False
        while True:
            try:
                data = self.conn.recv()  # pymavlink's: keeps a udpin link's reply address
            except OSError:
                return got
            if not data:
                return got
            got = True
            self._queue.extend(self._decoder.datagram(bytes(data)))

    def pump(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        """Receive until the station's own state satisfies predicate()."""
        if predicate():
            return
        self.wait(lambda m: predicate(), timeout, what)

    def _from_vehicle(self, m, kind: str) -> bool:
        return m.get_type() == kind and m.get_srcSystem() == self.system

    # -- connection ----------------------------------------------------------------------------
    def connect(self, timeout: float = 30.0) -> None:
        """Wait for an autopilot heartbeat and lock onto that system; ask for telemetry streams."""
        hb = self.wait(
            lambda m: m.get_type() == "HEARTBEAT" and m.autopilot != MAV.MAV_AUTOPILOT_INVALID and m.type != MAV.MAV_TYPE_GCS,
            timeout, "a vehicle heartbeat",
        )
        self.system, self.component = hb.get_srcSystem(), hb.get_srcComponent()
        self.conn.target_system, self.conn.target_component = self.system, self.component
        self.collector = Collector(self.system)
        self._handle(hb)
        # ArduPilot streams only on request; a vehicle that streams anyway ignores it
        self.conn.mav.request_data_stream_send(self.system, self.component, MAV.MAV_DATA_STREAM_ALL, 10, 1)

    # -- parameters and commands ---------------------------------------------------------------
    def set_param(self, name: str, value: float, timeout: float = 30.0) -> float:
        """Set and wait for the echo; GcsError if the vehicle refuses or does not know the name."""
        m = self.wait(
            lambda m: self._from_vehicle(m, "PARAM_VALUE") and m.param_id == name or self._from_vehicle(m, "PARAM_ERROR") and m.param_id == name,
            timeout, f"PARAM_VALUE {name}",
            resend=lambda: self.conn.mav.param_set_send(self.system, self.component, name.encode(), float(value), MAV.MAV_PARAM_TYPE_REAL32),
        )
        if m.get_type() == "PARAM_ERROR":
            raise GcsError(f"{name}: the vehicle has no such parameter (PARAM_ERROR {m.error})")
        if not math.isclose(m.param_value, float(value), rel_tol=1e-6, abs_tol=1e-6):
            raise GcsError(f"{name}: the vehicle refused {value} and kept {m.param_value}")
        return m.param_value

    def command(self, cmd: int, *params: float, timeout: float = 30.0) -> None:
        """COMMAND_LONG until acknowledged; GcsError unless ACCEPTED."""
        p = (list(params) + [0.0] * 7)[:7]
        sent = [0]

        def send() -> None:
            self.conn.mav.command_long_send(self.system, self.component, cmd, min(sent[0], 255), *p)
            sent[0] += 1

        def answered(m) -> bool:
            return self._from_vehicle(m, "COMMAND_ACK") and m.command == cmd and m.result != MAV.MAV_RESULT_IN_PROGRESS

        ack = self.wait(answered, timeout, f"COMMAND_ACK {cmd}", resend=send)
        if ack.result != MAV.MAV_RESULT_ACCEPTED:
            name = MAV.enums["MAV_CMD"][cmd].name
            result = MAV.enums["MAV_RESULT"][ack.result].name if ack.result in MAV.enums["MAV_RESULT"] else ack.result
            raise GcsError(f"{name} refused: {result}{self._reason()}")

    def _reason(self) -> str:
        """The warning a refusal comes with (ArduPilot and this SITL send it as STATUSTEXT just after)."""
        try:
            m = self.wait(lambda m: self._from_vehicle(m, "STATUSTEXT") and m.severity <= MAV.MAV_SEVERITY_WARNING, 0.5, "")
        except GcsError:
            return ""
        return f" ({m.text})"

    def set_mode(self, name: str, timeout: float = 30.0) -> None:
        if name not in MODES:
            raise GcsError(f"{name}: not an ArduCopter mode ({', '.join(sorted(MODES))})")
        mode = MODES[name]
        self.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)
        self.pump(lambda: self.custom_mode == mode, timeout, f"mode {name} in the heartbeat")

    def arm(self, timeout: float = 30.0) -> None:
        self.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        self.pump(lambda: self.armed, timeout, "the armed flag in the heartbeat")

    # -- missions ------------------------------------------------------------------------------
    def upload(self, items: list[MissionItem], timeout: float = 10.0) -> None:
        """MISSION_COUNT, then one MISSION_ITEM_INT per MISSION_REQUEST_INT (or MISSION_REQUEST)."""
        self.conn.mav.mission_count_send(self.system, self.component, len(items), MAV.MAV_MISSION_TYPE_MISSION)
        while True:
            m = self.wait(
                lambda m: self._from_vehicle(m, "MISSION_REQUEST_INT") or self._from_vehicle(m, "MISSION_REQUEST") or self._from_vehicle(m, "MISSION_ACK"),
                timeout, "a MISSION_REQUEST_INT or MISSION_ACK",
            )
            if m.get_type() == "MISSION_ACK":
                if m.type != MAV.MAV_MISSION_ACCEPTED:
                    raise GcsError(f"mission refused: {MAV.enums['MAV_MISSION_RESULT'][m.type].name}{self._reason()}")
                return
            if not 0 <= m.seq < len(items):
                raise GcsError(f"the vehicle asked for item {m.seq} of a {len(items)}-item mission")
            self.conn.mav.send(mission_item_int(items[m.seq], self.system, self.component))

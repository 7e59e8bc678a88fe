"""Which telemetry message is due when: per-message intervals in simulated microseconds.

SET_MESSAGE_INTERVAL sets one message; REQUEST_DATA_STREAM sets ArduPilot's groups. The endpoint
runs once per 10 ms outer frame, so rates above 100 Hz (simulated) come out as 100 Hz.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

DEFAULT_INTERVAL_US: dict[str, int] = {
    "HEARTBEAT": 1_000_000,
    "SYS_STATUS": 1_000_000,
    "BATTERY_STATUS": 1_000_000,
    "EXTENDED_SYS_STATE": 1_000_000,
    "MISSION_CURRENT": 1_000_000,
    "ATTITUDE": 100_000,
    "ATTITUDE_QUATERNION": 100_000,
    "LOCAL_POSITION_NED": 100_000,
    "GLOBAL_POSITION_INT": 100_000,
    "POSITION_TARGET_LOCAL_NED": 100_000,
    "VFR_HUD": 250_000,
    "NAMED_VALUE_FLOAT": 100_000,  # the per-rotor thrust / target / command set
    "GPS_RAW_INT": 200_000,  # the mocap position as a position fix (DroneKit's connect waits for it)
    "EKF_STATUS_REPORT": 1_000_000,
    "FENCE_STATUS": 1_000_000,  # only while a fence is on (ArduPilot's); also at once on a breach
    "SERVO_OUTPUT_RAW": 250_000,
    "RC_CHANNELS": 250_000,
    # also on request and on every change; streamed because MAVSDK's subscribe_home only reports a
    # HOME_POSITION that arrives after it subscribes (it stops asking once it has one)
    "HOME_POSITION": 1_000_000,
}

# ArduPilot's stream groups, restricted to the messages this vehicle has.
DATA_STREAM_GROUPS: dict[int, tuple[str, ...]] = {
    mav.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS", "MISSION_CURRENT", "POSITION_TARGET_LOCAL_NED", "GPS_RAW_INT",
                                         "FENCE_STATUS"),
    mav.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
    mav.MAV_DATA_STREAM_RC_CHANNELS: ("SERVO_OUTPUT_RAW", "RC_CHANNELS"),
    mav.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE", "ATTITUDE_QUATERNION"),
    mav.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    mav.MAV_DATA_STREAM_EXTRA3: ("BATTERY_STATUS", "EXTENDED_SYS_STATE", "EKF_STATUS_REPORT"),
}
MAX_INTERVAL_US = 60_000_000


class Streams:
    def __init__(self) -> None:
        self.interval_us = dict(DEFAULT_INTERVAL_US)
        self._next_us = {name: 0 for name in self.interval_us}
        self._first_us = 0  # no stream is due before this (due's loop skipped on most frames)
        self._on = self._streaming()  # (name, interval) of the streams on, in interval_us's order

    def knows(self, name: str) -> bool:
        return name in DEFAULT_INTERVAL_US

    def set_interval(self, name: str, interval_us: float, t_us: int) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL semantics: -1 off, 0 default, else the interval in us."""
        if interval_us == -1:
            self.interval_us[name] = 0
        elif interval_us == 0:
            self.interval_us[name] = DEFAULT_INTERVAL_US[name]
        elif 0 < interval_us <= MAX_INTERVAL_US:
            self.interval_us[name] = int(interval_us)
        else:
            raise ValueError(f"interval {interval_us!r} us: expected -1, 0 or (0, {MAX_INTERVAL_US}]")
        interval = self.interval_us[name]
        self._on = self._streaming()
        # on the interval's own grid of simulated time, so the stamps a stream carries do not depend
        # on when (in wall-clock terms) a ground station asked for it
        self._next_us[name] = -(-t_us // interval) * interval if interval else t_us
        self._first_us = min(self._first_us, self._next_us[name])

    def set_group_rate(self, stream_id: int, rate_hz: float, on: bool, t_us: int) -> None:
        """REQUEST_DATA_STREAM: one group (or all, MAV_DATA_STREAM_ALL) at rate_hz, or off."""
        if stream_id == mav.MAV_DATA_STREAM_ALL:
            names = [n for group in DATA_STREAM_GROUPS.values() for n in group]
        else:
            names = list(DATA_STREAM_GROUPS.get(stream_id, ()))
        if not (0.0 <= rate_hz <= 1000.0):
            raise ValueError(f"stream rate {rate_hz!r} Hz: expected 0..1000")
        for name in names:
            self.set_interval(name, int(1e6 / rate_hz) if on and rate_hz > 0 else -1, t_us)

    def _streaming(self) -> list[tuple[str, int]]:
        return [(name, interval) for name, interval in self.interval_us.items() if interval]

    def due(self, t_us: int) -> list[str]:
        if t_us < self._first_us:
            return []
        out = []
        first = None
        next_us = self._next_us
        for name, interval in self._on:  # every frame at 100 Hz: the streams off are not looked at
            nxt = next_us[name]
            if t_us >= nxt:
                out.append(name)
                nxt += interval
                if nxt <= t_us:
                    nxt = t_us + interval
                next_us[name] = nxt
            if first is None or nxt < first:
                first = nxt
        self._first_us = first if first is not None else t_us + MAX_INTERVAL_US
        return out

"""Motion-capture input: ATT_POS_MOCAP, VISION_POSITION_ESTIMATE and ODOMETRY in LOCAL_NED
(NED, metres; MAVSDK's mocap plugin sends all three) -> MocapSample.

Every field is untrusted: a non-finite or implausible pose is dropped, as is a sample older than
the last one taken from the same sender (out-of-order delivery). The stamp is the sample's exposure time when the
sender gives one in our clock (within MAX_AGE_US before now), else its arrival time.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack.mavlink.telemetry import euler_to_quat
from flightstack.types import MocapSample

MAX_AGE_US = 500_000
MAX_RANGE_M = 1000.0


class MocapInput:
    def __init__(self) -> None:
        self.last_t_us: dict[tuple[int, int], int] = {}  # per sender (system, component)
        self.rejected = 0

    def decode(self, msg, now_us: int) -> MocapSample | None:
        kind = msg.get_type()
        if kind == "ODOMETRY" and msg.frame_id != mav.MAV_FRAME_LOCAL_NED:
            return self._reject()  # other frames would need a transform this vehicle does not know
        if kind in ("ATT_POS_MOCAP", "ODOMETRY"):
            pos = (msg.x, msg.y, msg.z)
            q = tuple(msg.q)
        else:  # VISION_POSITION_ESTIMATE
            pos = (msg.x, msg.y, msg.z)
            angles = (msg.roll, msg.pitch, msg.yaw)
            if not all(math.isfinite(a) for a in angles):
                return self._reject()
            q = euler_to_quat(*angles)
        if not all(math.isfinite(v) and abs(v) < MAX_RANGE_M for v in pos) or not all(math.isfinite(v) for v in q):
            return self._reject()
        norm = math.sqrt(sum(v * v for v in q))
        if not 0.9 < norm < 1.1:
            return self._reject()
        stamp = msg.usec if kind == "VISION_POSITION_ESTIMATE" else msg.time_usec
        t_us = stamp if stamp > 0 and 0 <= now_us - stamp <= MAX_AGE_US else now_us  # 0: "not stamped"
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        if t_us <= self.last_t_us.get(sender, -1):
            return self._reject()
        self.last_t_us[sender] = t_us
        return MocapSample(int(t_us), pos, tuple(v / norm for v in q))

    def _reject(self) -> None:
        self.rejected += 1
        return None

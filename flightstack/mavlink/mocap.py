"""Motion-capture input: ATT_POS_MOCAP and VISION_POSITION_ESTIMATE (NED, metres) -> MocapSample.

Every field is untrusted: a non-finite or implausible pose is dropped, as is a sample older than
the last one taken (out-of-order delivery). The stamp is the sample's exposure time when the
sender gives one in our clock (within MAX_AGE_US before now), else its arrival time.
"""

from __future__ import annotations

import math

from flightstack.mavlink.telemetry import euler_to_quat
from flightstack.types import MocapSample

MAX_AGE_US = 500_000
MAX_RANGE_M = 1000.0


class MocapInput:
    def __init__(self) -> None:
        self.last_t_us = -1
        self.rejected = 0

    def decode(self, msg, now_us: int) -> MocapSample | None:
        if msg.get_type() == "ATT_POS_MOCAP":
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
        stamp = msg.usec if msg.get_type() == "VISION_POSITION_ESTIMATE" else msg.time_usec
        t_us = stamp if 0 <= now_us - stamp <= MAX_AGE_US else now_us
        if t_us <= self.last_t_us:
            return self._reject()
        self.last_t_us = t_us
        return MocapSample(int(t_us), pos, tuple(v / norm for v in q))

    def _reject(self) -> None:
        self.rejected += 1
        return None

"""MAVLink 2 signing with replay protection shared across every link of the vehicle.

pymavlink's own check stores a packet's timestamp *before* it verifies the signature, so one
forged packet with a far-future timestamp would make every later genuine packet look like a
replay. This check verifies the HMAC first and only then advances the per-stream timestamp, and
one timestamp table serves all links, so a packet captured on one link cannot be replayed on another.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mav

# Unsigned (or badly signed) messages admitted anyway, as ArduPilot does: they cannot change state.
UNSIGNED_ALLOWED = frozenset({mav.MAVLINK_MSG_ID_HEARTBEAT, mav.MAVLINK_MSG_ID_RADIO_STATUS})
NEW_STREAM_SLACK = 6_000_000  # 10-us units: a new stream may start up to 60 s behind our clock
_TS = struct.Struct("<IH")


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte secret MAVProxy's `signing key <passphrase>` derives: SHA-256 of the passphrase."""
    if not passphrase:
        raise ValueError("signing passphrase is empty")
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def make_checker(stream_timestamps: dict) -> Callable:
    """A replacement for MAVLink.check_signature that shares `stream_timestamps` between links."""

    def check_signature(self, msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        key = self.signing.secret_key
        expected = hashlib.sha256(key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(expected, bytes(msgbuf[-6:])):
            return False
        tlow, thigh = _TS.unpack(bytes(msgbuf[-12:-6]))
        timestamp = tlow + (thigh << 32)
        stream = (msgbuf[-13], src_system, src_component)
        last = stream_timestamps.get(stream)
        if last is not None and timestamp <= last:
            return False  # a replay, or a packet older than one already taken
        if last is None and timestamp + NEW_STREAM_SLACK < self.signing.timestamp:
            return False
        stream_timestamps[stream] = timestamp
        self.signing.timestamp = max(self.signing.timestamp, timestamp)
        return True

    return check_signature


def allow_unsigned(_mav, msg_id: int) -> bool:
    return msg_id in UNSIGNED_ALLOWED

"""A fast decoder for the MAVLink 2 telemetry a trial reads at 100 Hz, with pymavlink for the rest.

pymavlink parses a packet byte by byte in Python (its x25 checksum too), about 30 us a message,
which made the ground station, not the simulation, the limit of a trial over MAVLink. Here a
datagram is cut into its packets with struct, and the hot messages (ATTITUDE, LOCAL_POSITION_NED,
NAMED_VALUE_FLOAT, POSITION_TARGET_LOCAL_NED), when unsigned, are checked (the same CRC-16/MCRF4XX
with the message's CRC extra, computed by binascii: flightstack.mavlink.codec.x25) and unpacked with pymavlink's own layout into a
`HotMessage` that answers what a pymavlink message would (get_type, get_srcSystem, the fields).
Every other packet, a signed one, or bytes that do not frame go to pymavlink's parser as they are,
so the results are the same message for message (tests/mission/test_fastmav.py).

Each sender's MAVLink sequence number (one byte, +1 a packet on a link) is followed over every
packet that decodes: a jump is a message lost on the way (a dropped datagram, a corrupted packet),
counted in `lost` with the first one kept in `gap`, so a station can refuse a record with holes.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from flightstack.mavlink.codec import x25
from mission.mavlink2 import mavutil

MAV = mavutil.mavlink
_MAGIC = MAV.PROTOCOL_MARKER_V2
_HEADER = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sysid, compid, msgid low 16, high 8
_HEADER_LEN = 10


class HotMessage:
    """A decoded hot message: the fields as attributes, and pymavlink's accessors the station uses."""

    def __init__(self, kind: str, system: int, component: int, packet: bytes, fields: dict) -> None:
        fields.update(_kind=kind, _system=system, _component=component, _packet=packet)
        self.__dict__ = fields  # the decoder's own dict, taken as it is: no copy per message

    def get_type(self) -> str:
        return self._kind

    def get_srcSystem(self) -> int:  # noqa: N802 (pymavlink's names)
        return self._system

    def get_srcComponent(self) -> int:  # noqa: N802
        return self._component

    def get_msgbuf(self) -> bytes:
        return self._packet


def _layout(cls) -> tuple:
    """(name, CRC extra as a byte, unpacker of the whole payload, field names in wire order, index of a char[] field or -1)."""
    names = list(cls.ordered_fieldnames)
    chars = [i for i, (n, t) in enumerate(zip(names, (cls.fieldtypes[cls.fieldnames.index(n)] for n in names)))
             if t == "char"]
    return cls.msgname, bytes((cls.crc_extra,)), cls.unpacker, names, chars[0] if chars else -1


HOT = {c.id: _layout(c) for c in (MAV.MAVLink_attitude_message, MAV.MAVLink_local_position_ned_message,
                                  MAV.MAVLink_named_value_float_message, MAV.MAVLink_position_target_local_ned_message)}


@dataclass(frozen=True)
class Gap:
    """A hole in a sender's sequence: `got` came where `expected` should have."""

    system: int
    component: int
    expected: int
    got: int

    @property
    def missing(self) -> int:
        return (self.got - self.expected) % 256

    def __str__(self) -> str:
        return (f"{self.missing} MAVLink message(s) from {self.system}/{self.component} never arrived "
                f"(sequence {self.got} came after {(self.expected - 1) % 256})")


class Decoder:
    """Datagrams in, messages out; `fallback` is a pymavlink MAVLink parser (the connection's)."""

    def __init__(self, fallback) -> None:
        self.fallback = fallback
        self._next: dict[int, int] = {}  # system << 8 | component -> the sequence number expected next
        self.lost = 0  # messages missing from the senders' sequences, all senders together
        self.gap: Gap | None = None  # the first hole

    def _see(self, system: int, component: int, seq: int) -> None:
        """A packet that decoded: its sender's sequence number against the one expected."""
        sender = system << 8 | component
        expected = self._next.get(sender, seq)
        if seq != expected:
            self.lost += (seq - expected) % 256
            if self.gap is None:
                self.gap = Gap(system, component, expected, seq)
        self._next[sender] = (seq + 1) & 255

    def datagram(self, data: bytes) -> list:
        out = []
        n, k = len(data), 0
        while k < n:
            if n - k < _HEADER_LEN + 2 or data[k] != _MAGIC:
                out.extend(self._slow(data[k:]))
                break
            _, length, incompat, _, seq, system, component, low, high = _HEADER.unpack_from(data, k)
            end = k + _HEADER_LEN + length + 2 + (MAV.MAVLINK_SIGNATURE_BLOCK_LEN if incompat & 1 else 0)
            if end > n:
                out.extend(self._slow(data[k:]))
                break
            packet = data[k:end]
            layout = HOT.get(low | high << 16)
            message = self._hot(packet, length, system, component, layout) if layout and not incompat else None
            if message is None:
                out.extend(self._slow(packet))
            else:
                self._see(system, component, seq)
                out.append(message)
            k = end
        return out

    @staticmethod
    def _hot(packet: bytes, length: int, system: int, component: int, layout) -> HotMessage | None:
        kind, crc_extra, unpacker, names, char = layout
        body = _HEADER_LEN + length
        if x25(packet[1:body] + crc_extra) != packet[body] | packet[body + 1] << 8:
            return None  # let pymavlink say what is wrong with it
        payload = packet[_HEADER_LEN:body]
        if length < unpacker.size:  # MAVLink 2 trims the payload's trailing zeros
            payload += bytes(unpacker.size - length)
        values = list(unpacker.unpack(payload[: unpacker.size]))
        if char >= 0:
            raw = values[char].split(b"\0", 1)[0]
            if not raw.isascii():
                return None  # pymavlink's own text decoding
            values[char] = raw.decode()
        return HotMessage(kind, system, component, packet, dict(zip(names, values)))

    def _slow(self, data: bytes) -> list:
        parser = self.fallback
        try:
            got = [m for m in parser.parse_buffer(data) or () if m.get_type() != "BAD_DATA"]
        except MAV.MAVError:  # a bad checksum or length (a parser without robust parsing raises)
            got = []
        parser.buf, parser.buf_index = bytearray(), 0  # a datagram carries whole frames: drop a cut-off one
        parser.expected_length = MAV.HEADER_LEN_V1 + 2
        for m in got:
            self._see(m.get_srcSystem(), m.get_srcComponent(), m.get_seq())
        return got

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
    """A decoded hot message: pymavlink's accessors the station uses and the fields as attributes,
    read from the payload's values in wire order (`values`), which the station's collector takes as
    they are (mission.tlog `Collector.feed`): no dict of fields built per message."""

    __slots__ = ("_layout", "_system", "_component", "_packet", "values")

    def __init__(self, layout: "Layout", system: int, component: int, packet: bytes, values) -> None:
        self._layout, self._system, self._component, self._packet = layout, system, component, packet
        self.values = values

    def __getattr__(self, name: str):  # a field (the slots are found before this is asked)
        index = self._layout.index.get(name)
        if index is None:
            raise AttributeError(f"{self._layout.kind} has no field {name!r}")
        return self.values[index]

    def get_type(self) -> str:
        return self._layout.kind

    def get_srcSystem(self) -> int:  # noqa: N802 (pymavlink's names)
        return self._system

    def get_srcComponent(self) -> int:  # noqa: N802
        return self._component

    def get_msgbuf(self) -> bytes:
        return self._packet

    def get_fieldnames(self) -> list[str]:
        return list(self._layout.index)


@dataclass(frozen=True)
class Layout:
    """A hot message's wire layout, from pymavlink's class."""

    kind: str
    crc_extra: bytes  # the CRC extra as the byte the checksum ends with
    unpacker: struct.Struct  # of the whole (untrimmed) payload
    index: dict  # field name -> its place in wire order
    char: int  # the place of its char[] field, or -1


def _layout(cls) -> Layout:
    names = list(cls.ordered_fieldnames)
    chars = [i for i, n in enumerate(names) if cls.fieldtypes[cls.fieldnames.index(n)] == "char"]
    return Layout(cls.msgname, bytes((cls.crc_extra,)), cls.unpacker, {n: i for i, n in enumerate(names)},
                  chars[0] if chars else -1)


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
        hot, see = HOT, self._see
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
            layout = hot.get(low | high << 16)
            message = _hot(packet, length, system, component, layout) if layout and not incompat else None
            if message is None:
                out.extend(self._slow(packet))
            else:
                see(system, component, seq)
                out.append(message)
            k = end
        return out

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


def _hot(packet: bytes, length: int, system: int, component: int, layout: Layout) -> HotMessage | None:
    """The hot message of a whole unsigned packet, or None where pymavlink must say what it is
    (a checksum that does not match, a name that is not ASCII)."""
    body = _HEADER_LEN + length
    if x25(packet[1:body] + layout.crc_extra) != packet[body] | packet[body + 1] << 8:
        return None
    unpacker = layout.unpacker
    size = unpacker.size
    # MAVLink 2 trims the payload's trailing zeros
    values = unpacker.unpack(packet[_HEADER_LEN:body] + bytes(size - length) if length < size else packet[_HEADER_LEN:_HEADER_LEN + size])
    char = layout.char
    if char >= 0:
        raw = values[char].split(b"\0", 1)[0]
        if not raw.isascii():
            return None  # pymavlink's own text decoding
        values = (*values[:char], raw.decode(), *values[char + 1:])
    return HotMessage(layout, system, component, packet, values)

"""MAVLink 2 packing of the 100 Hz telemetry (and of the in-process mocap for the tlog) without
pymavlink's per-byte Python checksum.

pymavlink computes the x25 checksum of every packet byte by byte in Python, most of a packet's
cost. `pack(msg, mav)` builds the packet pymavlink's `msg.pack(mav)` would, byte for byte (its
payload packer, MAVLink 2's trailing-zero trim, header, the checksum with the message's CRC extra),
for the messages in FIELDS, with the checksum computed by binascii; a signing link and every other
message are packed by pymavlink (tests/mavlink/test_codec.py holds the two to the byte).
The vehicle's telemetry builders give the hot messages as (class, wire-order values) payloads
(flightstack/mavlink/telemetry.py `payloads`), which `pack_values` packs without the message object
pymavlink would build and `pack` take apart again; `message` makes that object where one is needed
(a signing link, a REQUEST_MESSAGE answer).
"""

from __future__ import annotations

import binascii
import struct

from pymavlink.dialects.v20 import ardupilotmega as mav

_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_EXTRA = [bytes((b,)) for b in range(256)]  # a CRC extra as the byte the checksum ends with
_REV8 = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))


def x25(data: bytes) -> int:
    """MAVLink's checksum (CRC-16/MCRF4XX: CCITT polynomial, reflected, initial 0xFFFF) of data: it is
    binascii's CRC-CCITT (not reflected) of the bit-reversed bytes, bit-reversed."""
    c = binascii.crc_hqx(data.translate(_REV8), 0xFFFF)
    return _REV8[c >> 8] | _REV8[c & 0xFF] << 8


# the payload values in wire order, as each message's own pymavlink `pack` passes them
FIELDS = {
    mav.MAVLink_attitude_message: lambda m: (m.time_boot_ms, m.roll, m.pitch, m.yaw, m.rollspeed, m.pitchspeed,
                                             m.yawspeed),
    mav.MAVLink_local_position_ned_message: lambda m: (m.time_boot_ms, m.x, m.y, m.z, m.vx, m.vy, m.vz),
    mav.MAVLink_named_value_float_message: lambda m: (m.time_boot_ms, m.value, m._name_raw),
    mav.MAVLink_position_target_local_ned_message: lambda m: (m.time_boot_ms, m.x, m.y, m.z, m.vx, m.vy, m.vz, m.afx,
                                                              m.afy, m.afz, m.yaw, m.yaw_rate, m.type_mask,
                                                              m.coordinate_frame),
    # the in-process mocap's 120 Hz samples, packed for the vehicle's tlog (Endpoint.feed_mocap)
    mav.MAVLink_att_pos_mocap_message: lambda m: (m.time_usec, *m.q[:4], m.x, m.y, m.z, *m.covariance[:21]),
}


def message(kind, values):
    """The pymavlink message of class `kind` (no array fields) from its payload values in wire order."""
    return kind(**dict(zip(kind.ordered_fieldnames, values)))


def pack(msg, link) -> bytes:
    """The packet of msg on the pymavlink MAVLink object `link` (its seq, system and component)."""
    values = FIELDS.get(type(msg))
    if values is None or link.signing.sign_outgoing:
        return msg.pack(link)
    return pack_values(type(msg), values(msg), link)


def pack_values(kind, values, link) -> bytes:
    """The unsigned packet of a message of class `kind` whose payload values, in wire order (as
    FIELDS gives them), are `values`: `pack` without building the message object."""
    payload = kind.unpacker.pack(*values)
    trimmed = payload.rstrip(b"\0") or payload[:1]  # MAVLink 2 trims the payload's trailing zeros, keeps one byte
    msg_id = kind.id
    body = _HEADER.pack(mav.PROTOCOL_MARKER_V2, len(trimmed), 0, 0, link.seq, link.srcSystem, link.srcComponent,
                        msg_id & 0xFFFF, msg_id >> 16) + trimmed
    return body + _CRC.pack(x25(body[1:] + _EXTRA[kind.crc_extra]))

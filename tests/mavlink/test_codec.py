"""flightstack.mavlink.codec packs the hot telemetry exactly as pymavlink does, checksum included."""

from __future__ import annotations

import math
import random

from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack.mavlink import codec


def _link(seq: int):
    m = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    m.seq = seq
    return m


def test_the_checksum_is_pymavlinks():
    rng = random.Random(4)
    for n in (0, 1, 9, 40, 255):
        data = bytes(rng.randrange(256) for _ in range(n))
        assert codec.x25(data) == mav.x25crc(bytearray(data)).crc


def test_hot_messages_pack_to_pymavlinks_bytes():
    rng = random.Random(7)
    for k in range(300):
        v = [rng.uniform(-5, 5) if rng.random() > 0.2 else 0.0 for _ in range(6)]  # zeros: trailing ones are trimmed
        if k % 50 == 0:
            v[2] = math.nan
        t = rng.randrange(0, 2**32)
        for msg in (mav.MAVLink_attitude_message(t, *v), mav.MAVLink_local_position_ned_message(t, *v),
                    mav.MAVLink_named_value_float_message(t, f"THR{k % 4}".encode(), v[0]),
                    mav.MAVLink_named_value_float_message(t, b"ABCDEFGHIJ", v[1]),
                    mav.MAVLink_position_target_local_ned_message(t, 1, rng.randrange(1 << 12), *v, *v[:3], v[4], v[5]),
                    mav.MAVLink_att_pos_mocap_message(t * 1000 + k, [1.0, *v[:3]], *v[3:]),
                    mav.MAVLink_att_pos_mocap_message(t, v[:4], *v[3:], [rng.uniform(0, 1) for _ in range(21)])):
            seq = k % 256
            assert codec.pack(msg, _link(seq)) == msg.pack(_link(seq))


def test_other_messages_and_signed_links_are_pymavlinks():
    hb = mav.MAVLink_heartbeat_message(2, 3, 81, 4, 4, 3)
    assert codec.pack(hb, _link(5)) == hb.pack(_link(5))
    signed, ref = _link(9), _link(9)
    for link in (signed, ref):
        link.signing.secret_key, link.signing.sign_outgoing, link.signing.timestamp = bytes(32), True, 1
    att = mav.MAVLink_attitude_message(1, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
    packet = codec.pack(att, signed)
    assert packet == att.pack(ref) and packet[2] & mav.MAVLINK_IFLAG_SIGNED


def test_a_payload_is_the_message_it_stands_for():
    """codec.message rebuilds pymavlink's message from wire-order values (the telemetry builders'
    payloads); pack_values packs those values to that message's own packet."""
    rng = random.Random(11)
    for k in range(100):
        v = [rng.uniform(-5, 5) for _ in range(6)]
        t = rng.randrange(0, 2**32)
        for msg in (mav.MAVLink_attitude_message(t, *v), mav.MAVLink_local_position_ned_message(t, *v),
                    mav.MAVLink_named_value_float_message(t, f"MOT{k % 8}".encode(), v[0]),
                    mav.MAVLink_position_target_local_ned_message(t, 1 + k % 3, rng.randrange(1 << 12), *v, *v[:3], v[4], v[5])):
            kind = type(msg)
            values = codec.FIELDS[kind](msg)
            rebuilt = codec.message(kind, values)
            assert rebuilt.to_dict() == msg.to_dict()
            assert codec.pack_values(kind, values, _link(k)) == msg.pack(_link(k))

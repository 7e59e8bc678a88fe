"""mission.fastmav decodes what pymavlink decodes: the hot messages field for field, the rest (and
signed, corrupted or cut-off packets) through pymavlink itself; several packets to a datagram."""

from __future__ import annotations

import pytest

from mission.fastmav import HOT, Decoder, HotMessage
from mission.mavlink2 import mavutil

MAV = mavutil.mavlink


def _sender():
    return MAV.MAVLink(None, srcSystem=1, srcComponent=1)


def _parser():
    return MAV.MAVLink(None, srcSystem=255, srcComponent=190)


def _fields(m) -> dict:
    return {n: getattr(m, n) for n in m.get_fieldnames()}


MESSAGES = [
    MAV.MAVLink_attitude_message(123456, 0.01, -0.25, 3.1, 0.0, 1e-3, -2.0),
    MAV.MAVLink_local_position_ned_message(4000, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0),  # trailing zeros trimmed on the wire
    MAV.MAVLink_named_value_float_message(77, b"THR3", 2.345),
    MAV.MAVLink_named_value_float_message(78, b"TGT10CHARS", -1.5),  # a name of the full 10 bytes
    MAV.MAVLink_position_target_local_ned_message(90, MAV.MAV_FRAME_LOCAL_NED, 0b110111000000, 0.5, -0.5, -1.0,
                                                  0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 1.57, 0.0),
    MAV.MAVLink_heartbeat_message(2, 3, 81, 4, 4, 3),  # not hot: pymavlink's
    MAV.MAVLink_statustext_message(6, b"fan schedule started at t_us=100000"),
]


def test_hot_and_other_messages_decode_as_pymavlink_does_several_to_a_datagram():
    tx = _sender()
    packets = [m.pack(tx) for m in MESSAGES]
    got = Decoder(_parser()).datagram(b"".join(packets))
    want = [_parser().decode(bytearray(p)) for p in packets]
    assert [m.get_type() for m in got] == [m.get_type() for m in want]
    assert sum(isinstance(m, HotMessage) for m in got) == 5
    for g, w, p in zip(got, want, packets):
        assert _fields(g) == pytest.approx(_fields(w)) and _fields(g).keys() == _fields(w).keys()
        assert (g.get_srcSystem(), g.get_srcComponent()) == (1, 1) and bytes(g.get_msgbuf()) == p
        if isinstance(g, HotMessage):  # the payload's values, one a field, in wire order
            assert list(g.values) == [_fields(w)[n] if n != "name" else w.name for n in type(w).ordered_fieldnames]
    assert got[2].name == "THR3" and got[3].name == "TGT10CHARS" and got[4].type_mask == 0b110111000000


def test_a_corrupted_hot_packet_is_dropped_and_the_rest_of_the_datagram_survives():
    tx = _sender()
    bad = bytearray(MESSAGES[0].pack(tx))
    bad[12] ^= 0x40  # a payload bit flipped: the checksum no longer matches
    good = MESSAGES[2].pack(tx)
    got = Decoder(_parser()).datagram(bytes(bad) + good)
    assert [m.get_type() for m in got] == ["NAMED_VALUE_FLOAT"] and got[0].value == pytest.approx(2.345)
    cut = Decoder(_parser()).datagram(good + good[:-3])  # a datagram cut short: its last frame is junk
    assert [m.name for m in cut] == ["THR3"]


def test_signed_hot_packets_go_to_pymavlink():
    key = bytes(range(32))
    tx = _sender()
    tx.signing.secret_key, tx.signing.sign_outgoing, tx.signing.link_id = key, True, 0
    tx.signing.timestamp = 1
    rx = _parser()
    rx.signing.secret_key = key
    got = Decoder(rx).datagram(MESSAGES[0].pack(tx))
    assert len(got) == 1 and not isinstance(got[0], HotMessage) and got[0].pitch == pytest.approx(-0.25)


def test_the_hot_set_is_the_trials_telemetry():
    assert {layout.kind for layout in HOT.values()} == {"ATTITUDE", "LOCAL_POSITION_NED", "NAMED_VALUE_FLOAT",
                                                      "POSITION_TARGET_LOCAL_NED"}


def test_the_collector_keeps_the_same_telemetry_from_hot_messages_as_from_pymavlinks():
    from mission.tlog import Collector

    tx = _sender()
    stream = [MAV.MAVLink_attitude_message(10 * k, 0.01 * k, -0.02 * k, 0.03 * k, 0.1, 0.2, 0.3) for k in range(1, 4)]
    stream += [MAV.MAVLink_local_position_ned_message(10 * k, 0.5 * k, -0.25 * k, -1.0 - k, 0.1, 0.2, 0.3) for k in range(1, 4)]
    stream += [MAV.MAVLink_named_value_float_message(40, name, v) for name, v in ((b"THR0", 1.25), (b"THR1", -2.5))]
    stream += [MAV.MAVLink_position_target_local_ned_message(ms, MAV.MAV_FRAME_LOCAL_NED, mask, 1.5, -0.5, -2.0,
                                                             0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
               for ms, mask in ((50, 0b110111000000), (60, 0b110111000111))]  # the second: velocity-only, no position kept
    packets = [m.pack(tx) for m in stream]
    hot, slow = Collector(1), Collector(1)
    for m in Decoder(_parser()).datagram(b"".join(packets)):
        assert isinstance(m, HotMessage)
        hot.feed(m)
    for p in packets:
        slow.feed(_parser().decode(bytearray(p)))
    a, b = hot.telemetry(), slow.telemetry()
    assert hot.last_t_us == slow.last_t_us == 60_000
    for name in ("attitude", "local_position", "target"):
        sa, sb = getattr(a, name), getattr(b, name)
        assert (sa.t_us == sb.t_us).all() and (sa.values == sb.values).all() and sa.values.shape == sb.values.shape
    assert a.attitude.values[:, 1].tolist() == pytest.approx([-0.02, -0.04, -0.06])
    assert a.target.values.tolist() == [[1.5, -0.5, -2.0]]
    assert sorted(a.named) == sorted(b.named) == ["THR0", "THR1"]
    assert [a.named[n].values.tolist() for n in ("THR0", "THR1")] == [[1.25], [-2.5]] == \
        [b.named[n].values.tolist() for n in ("THR0", "THR1")]

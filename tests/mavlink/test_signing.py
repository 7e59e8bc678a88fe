"""MAVLink 2 signing: with a key, only correctly signed, fresh messages act (HEARTBEAT and
RADIO_STATUS excepted); unsigned, wrongly signed and replayed ones change nothing."""

from __future__ import annotations

import pytest
from pymavlink import mavutil

from flightstack.mavlink.signing import key_from_passphrase

MAV = mavutil.mavlink
KEY = key_from_passphrase("correct horse")


@pytest.fixture
def signed_vehicle(make_fake_vehicle):
    return make_fake_vehicle(signing_key=KEY)


def _param_set(gcs, value: float) -> bytes:
    return gcs.mav.param_set_encode(1, 1, b"TFB_ENABLE", value, MAV.MAV_PARAM_TYPE_REAL32).pack(gcs.mav)


def _settles(gcs, vehicle) -> None:
    """A signed round trip after the packets under test: they have all been handled by then, and
    their echoes (sent before the streams of the same frame) passed by the next stream message."""
    assert gcs.param("SIM_FAN_THR").get_type() == "PARAM_VALUE"
    gcs.wait("ATTITUDE")


def test_key_is_the_one_mavproxy_makes_from_the_passphrase():
    signing = pytest.importorskip("MAVProxy.modules.mavproxy_signing")
    assert KEY == signing.SigningModule.passphrase_to_key(None, "correct horse") and len(KEY) == 32
    with pytest.raises(ValueError):
        key_from_passphrase("")


def test_vehicle_signs_and_refuses_unsigned(signed_vehicle, gcs):
    hb = gcs.wait("HEARTBEAT")
    assert hb.get_msgbuf()[2] & MAV.MAVLINK_IFLAG_SIGNED  # the vehicle signs what it sends
    for name in ("ATTITUDE", "LOCAL_POSITION_NED", "NAMED_VALUE_FLOAT"):  # the hot telemetry too (codec's payloads)
        assert gcs.wait(name).get_msgbuf()[2] & MAV.MAVLINK_IFLAG_SIGNED
    gcs.conn.write(_param_set(gcs, 0.0))  # unsigned: refused
    gcs.conn.setup_signing(key_from_passphrase("wrong"), sign_outgoing=True)
    gcs.conn.write(_param_set(gcs, 0.0))  # wrong key: refused
    gcs.conn.setup_signing(KEY, sign_outgoing=True)
    _settles(gcs, signed_vehicle)
    assert signed_vehicle.params["TFB_ENABLE"] == 1
    assert gcs.set_param("TFB_ENABLE", 0).param_value == 0.0  # signed: accepted
    assert signed_vehicle.params["TFB_ENABLE"] == 0


def test_replays_are_refused_and_forgeries_do_not_block_the_stream(signed_vehicle, gcs):
    gcs.conn.setup_signing(KEY, sign_outgoing=True)
    captured = _param_set(gcs, 0.0)
    gcs.conn.write(captured)
    _settles(gcs, signed_vehicle)
    assert signed_vehicle.params["TFB_ENABLE"] == 0
    assert gcs.set_param("TFB_ENABLE", 1).param_value == 1.0
    gcs.conn.write(captured)  # the same bytes again: a replay
    _settles(gcs, signed_vehicle)
    assert signed_vehicle.params["TFB_ENABLE"] == 1
    # a forged packet with a far-future time stamp and a bad signature must not poison the stream
    forged = bytearray(_param_set(gcs, 0.0))
    forged[-12:-6] = (2**47).to_bytes(6, "little")
    gcs.conn.write(bytes(forged))
    assert gcs.set_param("TFB_ENABLE", 0).param_value == 0.0  # genuine, later, still accepted
    assert signed_vehicle.params["TFB_ENABLE"] == 0


def test_unsigned_heartbeat_is_admitted_but_holds_no_link(signed_vehicle, gcs):
    """Admitted (parsed, no error), as ArduPilot does; but with signing on it does not count as the
    GCS link, so an unsigned sender cannot hold off the GCS failsafe; a signed one does."""
    gcs.heartbeat()
    gcs.conn.setup_signing(KEY, sign_outgoing=True)
    _settles(gcs, signed_vehicle)
    assert signed_vehicle.sim.commander.failsafes.last_gcs_us is None
    assert signed_vehicle.sim.endpoint.handler_errors == 0
    gcs.heartbeat()
    _settles(gcs, signed_vehicle)
    assert signed_vehicle.sim.commander.failsafes.last_gcs_us is not None

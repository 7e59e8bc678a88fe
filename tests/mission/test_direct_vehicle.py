"""The in-process vehicle (mission.direct_vehicle): its record is what the telemetry would carry, to
the bit, and its typed commands are refused as the MAVLink endpoint refuses them."""

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack.mavlink import codec
from mission import protocols, script
from mission.direct_vehicle import DirectVehicle
from mission.fastmav import Decoder
from mission.gcs import GcsError
from mission.tlog import Collector
from mission.trial_vehicle import FLIGHT_INTERVALS_US, INTERVALS_US


class WireLink:
    """A link on the vehicle's endpoint that packs every message and parses it as a ground station
    would, into the trial's telemetry collector (the MAVLink trial's path, in memory)."""

    url = "wire"

    def __init__(self):
        self.vehicle = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        self.decoder = Decoder(mav.MAVLink(None))
        self.collector = Collector(1)
        self.queued: list[bytes] = []

    def receive(self):
        return []

    def send(self, msg):
        buf = codec.pack(msg, self.vehicle)  # as links.Link packs
        self.vehicle.seq = (self.vehicle.seq + 1) % 256
        self.queued.append(buf)
        return buf

    def send_values(self, kind, values):  # a hot message as its payload (links.Link.send_values)
        return self.send(codec.message(kind, values))

    def flush(self):
        """A frame's packets as one datagram, decoded as the trial's ground station decodes it."""
        for m in self.decoder.datagram(b"".join(self.queued)):
            self.collector.feed(m)
        self.queued.clear()

    def close(self):
        pass


def test_the_record_is_the_telemetry_the_trial_asks_for():
    p = protocols.get("hover-over-fan")
    with DirectVehicle(p, 2) as v:
        ep = v.sim.endpoint
        wire = WireLink()
        ep.links.append(wire)
        # the streams the MAVLink trial sets on connecting (SET_MESSAGE_INTERVAL, REQUEST_DATA_STREAM ALL at 10 Hz)
        for name, interval in {**INTERVALS_US, **FLIGHT_INTERVALS_US, "POSITION_TARGET_LOCAL_NED": 100_000}.items():
            ep.streams.set_interval(name, interval, v.sim.lockstep.t_us)
        v.run_until(2_000_000)
        v.set_mode("GUIDED")
        v.arm()
        v.takeoff(1.0)
        v.run_until(6_000_000)
        rec = v.record("thrust", ())
    t = wire.collector.telemetry()
    assert np.array_equal(rec.pitch.t_us, t.attitude.t_us) and np.array_equal(rec.pitch.values, t.attitude.values[:, 1])
    assert np.array_equal(rec.position.t_us, t.local_position.t_us) and np.array_equal(rec.position.values, t.local_position.values)
    assert np.array_equal(rec.setpoint.t_us, t.target.t_us) and np.array_equal(rec.setpoint.values, t.target.values)
    for i in range(4):
        thr = t.named[f"THR{i}"]
        assert np.array_equal(rec.thrust.t_us, thr.t_us) and np.array_equal(rec.thrust.values[:, i], thr.values)
    mot = v.motor_commands()
    assert np.array_equal(mot.values[:, 0], t.named["MOT0"].values)
    assert rec.position.values[-1, 2] == pytest.approx(-1.0, abs=0.1)  # it flew, to the take-off height


def test_typed_commands_are_refused_as_over_mavlink():
    p = protocols.get("hover-over-fan")
    with DirectVehicle(p, 1) as v:
        v.run_until(script.ARM_AT_US)
        with pytest.raises(GcsError, match="take-off refused: Takeoff needs GUIDED"):
            v.takeoff(1.0)
        v.set_mode("GUIDED")
        with pytest.raises(GcsError, match="take-off refused: Takeoff: not armed"):
            v.takeoff(1.0)
        with pytest.raises(GcsError, match="ATT_P_P: the vehicle refused -1"):
            v.set_param("ATT_P_P", -1.0)
        before = v.sim.params["ATT_P_P"]
        with pytest.raises(GcsError, match="NO_SUCH: the vehicle refused"):
            v.set_param("NO_SUCH", 1.0)
        assert v.sim.params["ATT_P_P"] == before
        with pytest.raises(GcsError, match="ACRO: not a mode"):
            v.set_mode("ACRO")
        v.set_param("ATT_P_P", 0.15)
        assert v.sim.params["ATT_P_P"] == float(np.float32(0.15)) != 0.15  # REAL32, as PARAM_SET carries it

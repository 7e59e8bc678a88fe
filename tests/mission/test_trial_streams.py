"""What a trial asks the vehicle to stream (mission.trial_vehicle.stream_intervals, TRIAL_PARAMS): the
messages its record reads, at their rates, and nothing it does not read; a ground station that asks
only for ArduPilot's stream groups still gets the whole ArduCopter telemetry."""

from __future__ import annotations

from collections import Counter

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack.mavlink import codec
from mission import protocols
from mission.trial_vehicle import TRIAL_PARAMS, stream_intervals
from sitl.process import build_sim

READ = {"ATTITUDE", "LOCAL_POSITION_NED", "NAMED_VALUE_FLOAT", "POSITION_TARGET_LOCAL_NED", "HEARTBEAT"}


class CountingLink:
    """A link on the vehicle's endpoint that counts what it is sent, per message type, after `since_us`."""

    url = "count"

    def __init__(self, sim, since_us: int) -> None:
        self.sim, self.since_us = sim, since_us
        self.link = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        self.sent: Counter = Counter()

    def receive(self):
        return []

    def send(self, msg):
        if self.sim.lockstep.t_us >= self.since_us:
            self.sent[msg.get_type()] += 1
            if msg.get_type() == "NAMED_VALUE_FLOAT":
                self.sent[msg.name[:3]] += 1
        return codec.pack(msg, self.link)

    def send_values(self, kind, values):  # a hot message as its payload (Link.send_values)
        return self.send(codec.message(kind, values))

    def flush(self):
        pass

    def close(self):
        pass


def _streamed(intervals: dict[str, int], params: dict | None = None, vehicle: str = "quad",
              seconds: float = 3.0) -> tuple[Counter, int]:
    """Messages a second after the first second (start-up events over), with REQUEST_DATA_STREAM ALL
    at 10 Hz (mission.gcs connecting), then `intervals` and `params`; per type, and the per-rotor
    NAMED_VALUE_FLOAT per set (THR, TGT, MOT); and the vehicle's rotor count."""
    sim = build_sim(vehicle, 1, [])
    sim.params.update(params or {})
    link = CountingLink(sim, 1_000_000)
    sim.endpoint.links.append(link)
    streams, t = sim.endpoint.streams, sim.lockstep.t_us
    streams.set_group_rate(mav.MAV_DATA_STREAM_ALL, 10, True, t)
    for name, interval in intervals.items():
        streams.set_interval(name, interval, t)
    while sim.lockstep.t_us < (1 + seconds) * 1e6:
        sim.step()
    return Counter({k: v / seconds for k, v in link.sent.items()}), sim.fc.n_rotors


@pytest.mark.parametrize("trial", ["hover-over-fan", "rotor-in-fan"])
def test_a_trial_gets_what_its_record_reads_at_its_rates_and_nothing_else(trial):
    p = protocols.get(trial)
    rate, rotors = _streamed(stream_intervals(p), TRIAL_PARAMS, p.vehicle)
    assert set(rate) <= READ | {"THR"}
    assert rate["ATTITUDE"] == pytest.approx(100, abs=1)  # the pitch at the paper's 100 Hz
    assert rate["NAMED_VALUE_FLOAT"] == rate["THR"] == pytest.approx(25 * rotors, abs=rotors)  # THR<i> at 25 Hz
    assert rate["HEARTBEAT"] == pytest.approx(1, abs=0.4)  # mode and armed
    assert rate["LOCAL_POSITION_NED"] == pytest.approx(100 if p.flight else 10, abs=1)


def test_an_ordinary_ground_station_still_gets_the_whole_arducopter():
    rate, _ = _streamed({})
    for name in ("SYS_STATUS", "GPS_RAW_INT", "EKF_STATUS_REPORT", "BATTERY_STATUS", "RC_CHANNELS", "SERVO_OUTPUT_RAW",
                 "ATTITUDE", "GLOBAL_POSITION_INT", "VFR_HUD", "HOME_POSITION", "EXTENDED_SYS_STATE"):
        assert rate[name] > 0, name
    assert rate["SYS_STATUS"] == pytest.approx(10, abs=1)  # REQUEST_DATA_STREAM ALL at 10 Hz
    for rotor_set in ("THR", "TGT", "MOT"):  # every per-rotor set, at NAMED_VALUE_FLOAT's default 10 Hz
        assert rate[rotor_set] == pytest.approx(10 * 4, abs=4), rotor_set


@pytest.mark.parametrize("chosen, sets", [(0, ()), (2, ("TGT",)), (5, ("THR", "MOT")), (7, ("THR", "TGT", "MOT"))])
def test_tel_rotor_set_chooses_the_per_rotor_sets(chosen, sets):
    rate, rotors = _streamed({}, {"TEL_ROTOR_SET": chosen}, seconds=1.0)
    assert {k for k in ("THR", "TGT", "MOT") if rate[k]} == set(sets)
    assert rate["NAMED_VALUE_FLOAT"] == pytest.approx(10 * rotors * len(sets), abs=rotors)

"""A trial's link is whole or the run fails: the station follows the vehicle's MAVLink sequence
numbers (mission.fastmav) and fails its wait on the first message that never arrived; it echoes the
vehicle's time stamps (TIMESYNC) so a `flightstack sitl` with SIM_ACK_LEAD never runs further ahead
of what it has read; and the trial's vehicle holds at the arming instant from its command line, not
from a parameter that might arrive after it. Real `flightstack sitl` processes on loopback UDP."""

from __future__ import annotations

import socket
import threading

import pytest

from mission import protocols, script
from mission.fastmav import Decoder, Gap
from mission.gcs import GcsError, GroundStation
from mission.mavlink2 import mavutil
from mission.trial_vehicle import over_mavlink

MAV = mavutil.mavlink
STARTUP_S = 300.0  # guard: a vehicle's first start may compile the numba cache
WAIT_S = 60.0  # guard on every other wait


def packet(msg, system: int, seq: int) -> bytes:
    mav = MAV.MAVLink(None, srcSystem=system, srcComponent=1)
    mav.seq = seq
    return msg.pack(mav)


def attitude(t_ms: int):
    return MAV.MAVLink_attitude_message(t_ms, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0)


def test_the_decoder_counts_the_messages_a_sequence_skips():
    d = Decoder(MAV.MAVLink(None))
    text = MAV.MAVLink_statustext_message(6, b"fan schedule started at t_us=18000000")
    # through the wrap (255 -> 0) and across the fast path (ATTITUDE) and pymavlink's (STATUSTEXT)
    whole = [packet(attitude(10), 1, 254), packet(text, 1, 255), packet(attitude(20), 1, 0)]
    assert len(d.datagram(b"".join(whole))) == 3 and d.lost == 0 and d.gap is None
    # another sender keeps its own count; then system 1 skips two (seq 1 and 2 never came)
    d.datagram(packet(attitude(30), 2, 77) + packet(attitude(30), 2, 78))
    d.datagram(packet(text, 1, 3) + packet(attitude(40), 1, 4))
    assert d.lost == 2 and d.gap == Gap(1, 1, 1, 3)
    assert str(d.gap) == "2 MAVLink message(s) from 1/1 never arrived (sequence 3 came after 0)"
    # a packet that does not check out is as good as lost: the next one shows the hole
    bad = bytearray(packet(attitude(50), 1, 5))
    bad[-1] ^= 0xFF
    assert d.datagram(bytes(bad) + packet(attitude(60), 1, 6))[-1].time_boot_ms == 60
    assert d.lost == 3 and d.gap == Gap(1, 1, 1, 3)  # the first hole is the one kept


def frames(data: bytes) -> int:
    """MAVLink 2 packets in a datagram (unsigned: 12 bytes around the payload)."""
    n = k = 0
    while k < len(data):
        k += 12 + data[k + 1] + (13 if data[k + 2] & 1 else 0)
        n += 1
    return n


class Relay:
    """From a vehicle sending to `port` on to a ground station at `station`, and back: every
    datagram, except the vehicle's first one after `drop()`, whose packets it counts."""

    def __init__(self, port: int, station: tuple[str, int]) -> None:
        self.vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle_side.bind(("127.0.0.1", port))
        self.station_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the station's peer
        self.station_side.bind(("127.0.0.1", 0))
        for s in (self.vehicle_side, self.station_side):
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
            s.settimeout(0.1)
        self.station = station
        self.vehicle: tuple[str, int] | None = None
        self.dropped: int | None = None  # packets in the datagram dropped
        self._drop, self._stop = threading.Event(), threading.Event()
        self._threads = [threading.Thread(target=f, daemon=True) for f in (self._down, self._up)]
        for t in self._threads:
            t.start()

    def drop(self) -> None:
        self._drop.set()

    def _down(self) -> None:  # vehicle -> station
        while not self._stop.is_set():
            try:
                data, self.vehicle = self.vehicle_side.recvfrom(65535)
            except socket.timeout:
                continue
            if self._drop.is_set() and self.dropped is None:
                self.dropped = frames(data)
            else:
                self.station_side.sendto(data, self.station)

    def _up(self) -> None:  # station -> vehicle
        while not self._stop.is_set():
            try:
                data, _ = self.station_side.recvfrom(65535)
            except socket.timeout:
                continue
            if self.vehicle is not None:
                self.vehicle_side.sendto(data, self.vehicle)

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join()
        self.vehicle_side.close()
        self.station_side.close()


def test_a_datagram_lost_between_vehicle_and_station_fails_the_next_wait(sitl, tmp_path):
    port = sitl("quad", "--speed", "20", "--param", "SIM_ACK_LEAD=2", "--log-dir", str(tmp_path))
    with GroundStation.open("udpin:127.0.0.1:0", lossless=True, ack_us=200_000) as gs:
        relay = Relay(port, gs.conn.port.getsockname())
        try:
            gs.connect(STARTUP_S)
            # the vehicle's whole default telemetry, through the relay: no hole where none was made
            gs.pump(lambda: gs.collector.last_t_us >= 3_000_000, WAIT_S, "3 s")
            relay.drop()
            with pytest.raises(GcsError) as e:
                gs.pump(lambda: gs.collector.last_t_us >= 60_000_000, WAIT_S, "60 s")
        finally:
            relay.close()
    assert relay.dropped >= 1
    message = str(e.value)
    assert message.startswith(f"telemetry lost while waiting for 60 s: {relay.dropped} MAVLink message(s) from 1/1 never arrived")
    assert message.endswith("a record with holes is not measured")
    # failed at the hole: the drop came at most SIM_ACK_LEAD (2 s) past the station's last echo (<= 3.2 s)
    assert gs.collector.last_t_us <= 5_300_000


def vehicle_time(gs: GroundStation, token: int) -> int:
    """The vehicle's clock now (us), from its answer to a TIMESYNC request (tc1 0, ts1 the token)."""
    answer = gs.wait(lambda m: m.get_type() == "TIMESYNC" and m.ts1 == token and m.tc1 != 0, WAIT_S, "TIMESYNC",
                     resend=lambda: gs.conn.mav.timesync_send(0, token))
    return answer.tc1 // 1000


def settled_time(gs: GroundStation, at_least_us: int) -> int:
    """The vehicle's clock once it has reached `at_least_us`, asked until then (it may still be on its way)."""
    token = 1
    while (t := vehicle_time(gs, token)) < at_least_us:
        token += 1
    return t


def test_the_vehicle_runs_on_the_stations_echoes_and_waits_without_them(sitl, tmp_path):
    # flat out: only the flow control keeps it from outrunning a station on the default socket buffer
    port = sitl("quad", "--speed", "inf", "--param", "SIM_ACK_LEAD=1", "--log-dir", str(tmp_path))
    with GroundStation.open(f"udpin:127.0.0.1:{port}", lossless=True, ack_us=200_000) as gs:
        gs.connect(STARTUP_S)
        gs.pump(lambda: gs.collector.last_t_us >= 8_000_000, WAIT_S, "8 s")  # 1 s at a time, on the echoes
        gs.ack_us = None  # the station stops echoing: the vehicle waits SIM_ACK_LEAD past the last echo
        echoed = gs.acked_us
        held = settled_time(gs, echoed + 1_000_000)
        assert held == echoed + 1_000_000 and echoed >= 7_000_000  # 8 s read: echoes carried it past 1 s
        assert vehicle_time(gs, 10**6) == held  # and stays there, its links served
        gs.conn.mav.timesync_send(1, (held + 10_000) * 1000)  # an echo of a time it has not reached: ignored
        assert vehicle_time(gs, 10**6 + 1) == held
        gs.conn.mav.timesync_send(1, held * 1000)  # an echo of its newest stamp: another second
        assert settled_time(gs, held + 1_000_000) == held + 1_000_000


def test_the_trials_vehicle_holds_at_the_arming_instant_whenever_the_station_asks(tmp_path):
    # the station does not send its SIM_HOLD_AT here at all: the command line holds the vehicle
    with over_mavlink(protocols.get("hover-over-fan"), 1, 50, str(tmp_path)) as v:
        v.run_until(script.ARM_AT_US)
        v.gs.ack_us = None
        assert settled_time(v.gs, script.ARM_AT_US) == script.ARM_AT_US
        assert vehicle_time(v.gs, 10**6) == script.ARM_AT_US

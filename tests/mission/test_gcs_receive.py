"""mission.gcs's one receive loop over UDP: a datagram's messages are handled in order, and those
after the one a wait returns on stay for the next wait (none lost, none handled twice)."""

from __future__ import annotations

import socket

import pytest

from mission.gcs import GcsError, GroundStation
from mission.mavlink2 import mavutil

MAV = mavutil.mavlink


def test_the_messages_after_the_awaited_one_are_kept_for_the_next_wait():
    gs = GroundStation.open("udpin:127.0.0.1:0")
    seen = []
    gs.hooks.append(lambda m: seen.append((m.get_type(), getattr(m, "time_boot_ms", None))))
    vehicle = MAV.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs = [MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_QUADROTOR, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 3, 3),
            MAV.MAVLink_attitude_message(10, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0),
            MAV.MAVLink_statustext_message(6, b"one"),
            MAV.MAVLink_attitude_message(20, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0),
            MAV.MAVLink_attitude_message(30, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0)]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        tx.sendto(b"".join(m.pack(vehicle) for m in msgs), gs.conn.port.getsockname())
        try:
            text = gs.wait(lambda m: m.get_type() == "STATUSTEXT", 5.0, "the text")
            later = gs.wait(lambda m: m.get_type() == "ATTITUDE", 5.0, "the next attitude")
            last = gs.wait(lambda m: m.get_type() == "ATTITUDE", 5.0, "the last attitude")
        finally:
            gs.close()
    assert text.text == "one" and later.time_boot_ms == 20 and last.time_boot_ms == 30
    assert seen == [("HEARTBEAT", None), ("ATTITUDE", 10), ("STATUSTEXT", None), ("ATTITUDE", 20), ("ATTITUDE", 30)]


def test_the_station_echoes_the_vehicle_time_it_has_read_once_it_has_advanced_ack_us():
    gs = GroundStation.open("udpin:127.0.0.1:0", ack_us=200_000)
    vehicle = MAV.MAVLink(None, srcSystem=1, srcComponent=1)

    def datagram(*msgs) -> bytes:
        out = b""
        for m in msgs:
            out += m.pack(vehicle)
            vehicle.seq = (vehicle.seq + 1) % 256
        return out

    def attitudes(first_ms: int, last_ms: int) -> list:
        return [MAV.MAVLink_attitude_message(t, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) for t in range(first_ms, last_ms + 1, 10)]

    def echoes() -> list[int]:
        """The ts1 of every TIMESYNC response the station has sent so far (us)."""
        rx.settimeout(0.05)
        out = []
        try:
            while True:
                for m in MAV.MAVLink(None).parse_buffer(rx.recv(65535)) or ():
                    if m.get_type() == "TIMESYNC" and m.tc1 != 0:
                        out.append(m.ts1 // 1000)
        except socket.timeout:
            return out

    heartbeat = MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_QUADROTOR, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 3, 3)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx:
        station = gs.conn.port.getsockname()
        try:
            rx.sendto(datagram(heartbeat), station)
            gs.connect(5.0)
            rx.sendto(datagram(*attitudes(0, 150)), station)
            gs.pump(lambda: gs.collector.last_t_us >= 150_000, 5.0, "150 ms")
            rx.sendto(datagram(*attitudes(160, 300)), station)
            gs.pump(lambda: gs.collector.last_t_us >= 300_000, 5.0, "300 ms")
            rx.sendto(datagram(*attitudes(310, 400)), station)
            gs.pump(lambda: gs.collector.last_t_us >= 400_000, 5.0, "400 ms")
            rx.sendto(datagram(*attitudes(410, 700)), station)
            gs.pump(lambda: gs.collector.last_t_us >= 700_000, 5.0, "700 ms")
            rx.sendto(datagram(heartbeat), station)
            gs.wait(lambda m: True, 5.0, "a heartbeat")  # one more wait: it echoes what it read
        finally:
            gs.close()
        # the first wait after connecting echoes 0; then each wait's first turn echoes the time read
        # once it is 200 ms past the last echo: 150 is not, 300 is, 400 is not, 700 is
        assert echoes() == [0, 300_000, 700_000]


def test_a_wait_for_an_answer_reads_it_at_once_a_wait_on_telemetry_lingers(monkeypatch):
    """Woken by the socket, a wait on telemetry sleeps LINGER_S to read the burst behind it; a wait
    for the answer to a request (one it would resend) reads at once: a held vehicle sends it alone."""
    import threading

    import mission.gcs as gcs

    naps = []
    monkeypatch.setattr(gcs.time, "sleep", naps.append)
    gs = GroundStation.open("udpin:127.0.0.1:0")
    vehicle = MAV.MAVLink(None, srcSystem=1, srcComponent=1)
    answer = MAV.MAVLink_param_value_message(b"SIM_HOLD_AT", 10.0, MAV.MAV_PARAM_TYPE_REAL32, 300, 7)
    att = MAV.MAVLink_attitude_message(10, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:

        def later(msg):  # arrives while the station waits in select (threading's timer: no time.sleep)
            threading.Timer(0.05, lambda: tx.sendto(msg.pack(vehicle), gs.conn.port.getsockname())).start()

        try:
            got = gs.wait(lambda m: m.get_type() == "PARAM_VALUE", 5.0, "the echo", resend=lambda: later(answer))
            naps.append("|")
            later(att)
            got2 = gs.wait(lambda m: m.get_type() == "ATTITUDE", 5.0, "an attitude")
        finally:
            gs.close()
    assert got.param_value == 10.0 and got2.time_boot_ms == 10
    assert naps == ["|", gcs.LINGER_S]


def test_a_wait_ends_as_soon_as_the_vehicles_process_is_gone():
    # a vehicle stopped (Ctrl-C) or crashed ends a wait with that reason at once,
    # not with the wait's own timeout
    gs = GroundStation.open("udpin:127.0.0.1:0")
    gs.alive = lambda: False
    try:
        with pytest.raises(GcsError, match="process exited while waiting for the heartbeat"):
            gs.wait(lambda m: True, 3.0, "the heartbeat")
    finally:
        gs.close()

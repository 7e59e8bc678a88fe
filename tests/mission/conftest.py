"""Shared fixtures: a writer of synthetic .tlog files in the exact on-disk format MAVProxy records."""

import struct

import pytest
from mission import child
from mission.mavlink2 import mavutil

MAV = mavutil.mavlink


class TlogWriter:
    """Packs messages as system `sysid` and writes them with the 8-byte big-endian time prefix."""

    def __init__(self, path, sysid=1):
        self.conn = mavutil.mavlogfile(str(path), write=True, source_system=sysid, source_component=1)
        self.wall_us = 1_700_000_000_000_000

    def send(self, msg):
        self.wall_us += 1000
        self.conn.write(struct.pack(">Q", self.wall_us) + msg.pack(self.conn.mav))

    def heartbeat(self, autopilot=MAV.MAV_AUTOPILOT_ARDUPILOTMEGA):
        self.send(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_QUADROTOR, autopilot, 0, 0, 0, 3))

    def close(self):
        self.conn.close()


@pytest.fixture
def tlog_writer():
    writers = []

    def make(path, sysid=1):
        w = TlogWriter(path, sysid)
        writers.append(w)
        return w

    yield make
    for w in writers:
        w.close()


def free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def sitl():
    """Start `flightstack sitl` sending to a fresh loopback port; returns (start(vehicle, *args) -> port)."""
    import subprocess
    import sys

    procs = []

    def start(vehicle="quad", *extra):
        port = free_udp_port()
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "flightstack", "sitl", "--vehicle", vehicle, "--seed", "4",
             "--mavlink", f"udpout:127.0.0.1:{port}", *extra],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        ))
        return port

    yield start
    for p in procs:
        child.stop(p)

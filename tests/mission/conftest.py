"""Shared fixtures: a writer of synthetic .tlog files in the exact on-disk format MAVProxy records."""

import struct

import pytest
from pymavlink import mavutil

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

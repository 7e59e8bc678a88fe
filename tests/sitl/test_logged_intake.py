"""The SITL's compiled intake with its logs (sitl/logged_intake.py) against the Python intake it
stands in for (sitl.process._MocapOverMavlink's methods: Endpoint.feed_mocap, which tlogs each
ATT_POS_MOCAP, and FlightLog.on_* per sample): a flight with a log directory, through mocap
faults the compiled gate hands over to feed_mocap (a freeze, a jump, late frames) and a saturated
load cell, writes the same tlog packet for packet (stamp, bytes, in order) and the same ULog byte
for byte, and flies the same estimate."""

from __future__ import annotations

import struct
from pathlib import Path

from flightstack.commander.modes import Mode
from sitl.logged_intake import LoggedIntake
from sitl.process import _MocapOverMavlink, build_sim

# (simulated s, parameter, value): faults the compiled gate cannot take, then a late stream
SCRIPT = [(4.0, "SIM_MOCAP_FAIL", 2), (4.5, "SIM_MOCAP_FAIL", 0), (5.5, "SIM_MOCAP_FAIL", 3), (6.0, "SIM_MOCAP_FAIL", 0),
          (6.5, "SIM_MOCAP_LAT", 300.0), (7.0, "SIM_MOCAP_LAT", 0.0), (7.5, "SIM_LC_FAIL", 1), (7.6, "SIM_LC_FTYPE", 3),
          (8.0, "SIM_LC_FAIL", 0)]
END_S = 9.0
PARAMS = {"FS_EKF_ACTION": 0, "EST_MOC_RETRY": 1.0}  # warn only: the faults do not land it


def _tlog_packets(path: Path, epoch_us: int) -> list[tuple[int, bytes]]:
    """(simulated stamp, packet) of every tlog entry (MAVLink 2 framing: length at byte 1)."""
    data, out, k = path.read_bytes(), [], 0
    while k < len(data):
        (stamp,) = struct.unpack_from(">Q", data, k)
        n = 12 + data[k + 9] + (13 if data[k + 10] & 1 else 0)
        out.append((stamp - epoch_us, data[k + 8 : k + 8 + n]))
        k += 8 + n
    return out


def _fly(compiled: bool, folder: Path, monkeypatch) -> tuple[list, bytes, bytes, tuple]:
    if not compiled:
        monkeypatch.setattr(_MocapOverMavlink, "compiled_intake", lambda self, world: None)
    sim = build_sim("quad", 5, urls=[], log_dir=str(folder), speed=float("inf"))
    try:
        assert isinstance(sim.lockstep._gated, LoggedIntake) == compiled
        epoch = sim.endpoint.tlog._epoch_us
        for name, value in PARAMS.items():
            sim.params.set(name, value)
        sim.lockstep.run_until(1_000_000)
        sim.commander.set_mode(Mode.GUIDED)
        sim.commander.arm()
        sim.commander.takeoff(1.0)
        script = list(SCRIPT)
        while sim.world.t_us < END_S * 1e6:
            while script and sim.world.t_us >= script[0][0] * 1e6:
                sim.params.set(*script.pop(0)[1:])
            sim.step()
        gate, ep = sim.commander.health.gate, sim.endpoint
        seen = (tuple(gate.counts), ep.mocap.rejected, ep.mocap.late, sim.fc.fast.kf_x.tobytes())
    finally:
        sim.close()
    tlog, ulog = next(folder.glob("*.tlog")), next(folder.glob("*.ulg"))
    return _tlog_packets(tlog, epoch), ulog.read_bytes(), seen


def test_the_compiled_intake_logs_what_the_python_intake_logs(tmp_path, monkeypatch):
    with monkeypatch.context() as m:
        tlog_p, ulog_p, seen_p = _fly(False, tmp_path / "python", m)
    tlog_c, ulog_c, seen_c = _fly(True, tmp_path / "compiled", monkeypatch)
    assert seen_c == seen_p
    counts, rejected, late, _ = seen_c
    assert counts[1] > 0 and counts[2] > 0 and late > 0, seen_c  # frozen, jumped and late frames were handed over
    mocap = [p for p in tlog_c if p[1][7:10] == (138).to_bytes(3, "little")]
    assert len(mocap) > 0.9 * 120 * END_S  # every in-process frame (120 Hz) has its ATT_POS_MOCAP
    assert len(tlog_c) == len(tlog_p)
    first = next((i for i, (a, b) in enumerate(zip(tlog_c, tlog_p)) if a != b), None)
    assert first is None, f"tlog entry {first}: {tlog_c[first]} != {tlog_p[first]}"
    assert len(ulog_c) == len(ulog_p) > 1_000_000
    first = next((i for i, (a, b) in enumerate(zip(ulog_c, ulog_p)) if a != b), None)
    assert first is None, f"ULog byte {first} differs"


def test_delivery_rows_are_polls_rows_across_the_rings_wrap():
    """Delivery.rows (the load-cell log's read) hands out the rows poll would, in order, as lists:
    only those visible by now, the rest kept for later, across the ring's end."""
    import numpy as np

    from sitl.sensors.clock import STAMP, VISIBLE, Delivery

    def fill(ring, state, first, count):
        for k in range(first, first + count):
            ring[k % len(ring)] = (k * 100, k * 100 + 250, float(k))  # stamp, visible 250 us later, a value
        state[0] = first + count

    rings = [np.zeros((8, 3)) for _ in range(2)]
    states = [np.zeros(1) for _ in range(2)]
    by_poll, by_rows = Delivery(rings[0], states[0], 0), Delivery(rings[1], states[1], 0)
    got_poll, got_rows, written = [], [], 0
    for now in range(0, 4000, 330):  # a row every 100 us up to 3 ms, polled every 330 us
        due = min(now // 100 + 1, 30) - written
        for ring, state in zip(rings, states):
            fill(ring, state, written, due)
        written += due
        got_poll.append([r.tolist() for r in by_poll.poll(now)])
        got_rows.append(by_rows.rows(now))
        assert all(r[VISIBLE] <= now for r in got_rows[-1])
    assert got_rows == got_poll
    assert [r[STAMP] for b in got_rows for r in b] == [k * 100.0 for k in range(written)]  # all of them, in order
    assert by_rows.read == by_poll.read == written

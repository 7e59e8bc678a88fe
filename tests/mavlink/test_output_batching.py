"""The SITL's output (sitl.process Sitl.run / step(flush=False), Endpoint.flush): paced at --speed,
each frame's packets leave with that frame; flat out, up to OUTPUT_FRAMES frames leave together
in full datagrams of whole packets; nothing leaves before the tlog holds it."""

from __future__ import annotations

import socket
import struct
from pathlib import Path

import pytest

from flightstack.mavlink.links import MAX_DATAGRAM
from sitl.process import OUTPUT_FRAMES, build_sim

ATTITUDE = 30


def _packets(data: bytes) -> list[bytes]:
    out, k = [], 0
    while k < len(data):
        n = 12 + data[k + 1] + (13 if data[k + 2] & 1 else 0)
        out.append(data[k : k + n])
        k += n
    assert k == len(data)  # whole packets only
    return out


def _msg_id(packet: bytes) -> int:
    return packet[7] | packet[8] << 8 | packet[9] << 16


def _tlog_packets(path: Path) -> list[bytes]:
    data, out, k = path.read_bytes(), [], 0
    while k < len(data):
        n = 12 + data[k + 9] + (13 if data[k + 10] & 1 else 0)
        out.append(data[k + 8 : k + 8 + n])
        k += 8 + n
    return out


@pytest.fixture
def station():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    yield s
    s.close()


def _datagrams(s) -> list[bytes]:
    out = []
    while True:
        try:
            out.append(s.recv(65536))
        except BlockingIOError:
            return out


def _sim(station, tmp_path, speed: float, duration_s: float | None = None):
    sim = build_sim("quad", 1, [f"udpout:127.0.0.1:{station.getsockname()[1]}"], log_dir=str(tmp_path), speed=speed,
                    duration_s=duration_s)
    sim.endpoint.streams.set_interval("ATTITUDE", 10_000, sim.world.t_us)  # one every frame
    return sim


@pytest.mark.parametrize("paced", [True, False])
def test_paced_each_frame_leaves_with_it_flat_out_frames_leave_together(station, tmp_path, paced):
    # paced at real time, a frame has 10 ms of wall time to wait in (a frame that overran one may share a
    # datagram with the next: the median is the rule)
    sim = _sim(station, tmp_path, 1.0 if paced else float("inf"), duration_s=1.0)
    sim.run()
    got = _datagrams(station)
    per_datagram = sorted(sum(_msg_id(p) == ATTITUDE for p in _packets(d)) for d in got)
    assert all(len(d) <= MAX_DATAGRAM for d in got)
    assert sum(per_datagram) >= 99  # every frame's ATTITUDE arrived (1 s of 10 ms frames)
    if paced:
        assert per_datagram[len(got) // 2] == 1, per_datagram
    else:  # several frames a datagram (as many as fit, at most OUTPUT_FRAMES), far fewer datagrams than frames
        assert 8 <= per_datagram[-1] <= OUTPUT_FRAMES and len(got) < 100 / 4, per_datagram


def test_nothing_leaves_before_the_flush_and_the_tlog_has_it_all_first(station, tmp_path):
    sim = _sim(station, tmp_path, float("inf"))
    for name in ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT"):  # more than a datagram's worth in the batch
        sim.endpoint.streams.set_interval(name, 10_000, sim.world.t_us)
    try:
        tlog = Path(sim.endpoint.tlog.path)
        sim.step()
        _datagrams(station)
        logged = tlog.stat().st_size
        for _ in range(OUTPUT_FRAMES - 1):
            sim.step(flush=False)
        assert _datagrams(station) == [] and tlog.stat().st_size == logged  # queued, not yet written or sent
        conn = sim.endpoint.links[0].conn
        write, unlogged = conn.write, []

        def checked(data):  # every packet of a datagram is in the tlog file when it leaves
            on_disk = _tlog_packets(tlog)
            unlogged.extend(p for p in _packets(data) if p not in on_disk)
            return write(data)

        conn.write = checked
        sim.flush()
        sent = [p for d in _datagrams(station) for p in _packets(d)]
        assert sum(_msg_id(p) == ATTITUDE for p in sent) == OUTPUT_FRAMES - 1
        assert unlogged == [] and len(sent) > 1
        assert sum(map(len, sent)) > MAX_DATAGRAM  # the batch filled more than a datagram, yet left only now
        assert sent == [p for p in _tlog_packets(tlog) if p[5:7] == b"\x01\x01"][-len(sent):]  # logged, in order
    finally:
        sim.close()

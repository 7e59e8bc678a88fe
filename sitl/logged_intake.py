"""The SITL's compiled intake with the vehicle's logs: what sitl.process._MocapOverMavlink's
on_imu / on_mocap / on_power log, written from the ring rows the compiled intake read.

A MAVLink trial's vehicle keeps a tlog (every ATT_POS_MOCAP the in-process Optitrack "sends") and a
ULog (every sample); written by the wrapper's Python methods, a dataclass per sample, they kept the
whole Python intake on (a fifth of the vehicle's time). Here the compiled intake runs as without
logs and the logs follow from the rows it consumed.
"""

from __future__ import annotations

from sitl.mocap_intake import GatedIntake
from sitl.sensors.clock import STAMP
from sitl.sensors.imu import RING_VALUES
from sitl.sensors.loadcell import RING_HEALTHY, RING_THRUST
from sitl.sensors.mocap import RING_POS, RING_Q
from sitl.sensors.power import RING_I, RING_V
from sitl.world import READ_IMU, READ_MOCAP, READ_POWER


class LoggedIntake:
    """The compiled intake (sitl/mocap_intake.py GatedIntake) for the wrapper with a log or a tlog,
    then what the wrapper's methods would have logged, from the same ring rows (no sample made):
    each mocap frame's ATT_POS_MOCAP to the tlog in ring order (a frame the compiled gate hands
    over goes through feed_mocap, which logs it itself, after the accepted ones before it), and
    every sample to the ULog in the Python intake's order (IMU and mocap by stamp, IMU first on
    equal stamps, then the power readings). Both logs come out byte for byte as the Python
    intake writes them (tests/sitl/test_logged_intake.py)."""

    def __init__(self, world, endpoint, log) -> None:
        self._ep, self._log = endpoint, log
        self._tlog = endpoint.tlog is not None
        self._gated = GatedIntake(world, endpoint, self._handed_over)
        self._reads = world.kernel_arrays["reads"]
        self._rings = world.imu.ring, world.mocap.ring, world.power.ring
        self._tlogged = 0  # mocap rows up to which the tlog has its ATT_POS_MOCAP

    def deliver(self, frame, now_us: int) -> bool:
        reads = self._reads
        i0, m0, p0 = int(reads[READ_IMU]), int(reads[READ_MOCAP]), int(reads[READ_POWER])
        self._tlogged = m0
        if not self._gated.deliver(frame, now_us):
            return False
        i1, m1, p1 = int(reads[READ_IMU]), int(reads[READ_MOCAP]), int(reads[READ_POWER])
        imu, mocap, power = self._rings
        moc = [mocap[j % mocap.shape[0]].tolist() for j in range(m0, m1)]
        if self._tlog:
            self._tlog_accepted(moc, m0, m1)
        if self._log is not None:
            self._ulog([imu[j % imu.shape[0]].tolist() for j in range(i0, i1)], moc,
                       [power[j % power.shape[0]].tolist() for j in range(p0, p1)])
        return True

    def _handed_over(self, s) -> None:
        """A frame the compiled gate leaves to feed_mocap (its row is the last one read)."""
        if self._tlog:
            row = int(self._reads[READ_MOCAP]) - 1
            mocap = self._rings[1]
            self._tlog_accepted([mocap[j % mocap.shape[0]].tolist() for j in range(self._tlogged, row)], self._tlogged, row)
            self._tlogged = row + 1  # feed_mocap logs this one
        self._ep.feed_mocap(s)

    def _tlog_accepted(self, rows: list, first: int, end: int) -> None:
        """The ATT_POS_MOCAP of the rows [self._tlogged, end) among `rows` (ring rows first..)."""
        for r in rows[self._tlogged - first : end - first]:
            self._ep.log_mocap(int(r[STAMP]), r[RING_POS : RING_POS + 3], r[RING_Q : RING_Q + 4])
        self._tlogged = end

    def _ulog(self, imu: list, mocap: list, power: list) -> None:
        log, v = self._log, RING_VALUES
        i = m = 0
        while i < len(imu) or m < len(mocap):
            if m >= len(mocap) or (i < len(imu) and imu[i][STAMP] <= mocap[m][STAMP]):
                r = imu[i]
                log.imu(int(r[STAMP]), r[v], r[v + 1], r[v + 2], r[v + 3 : v + 6], r[v + 6 : v + 9])
                i += 1
            else:
                r = mocap[m]
                log.mocap(int(r[STAMP]), r[RING_POS : RING_POS + 3], r[RING_Q : RING_Q + 4])
                m += 1
        for r in power:
            log.power(int(r[STAMP]), r[RING_V], r[RING_I])


def log_loadcell_rounds(log, cells, now_us: int) -> tuple[bool, ...] | None:
    """Every load-cell round visible by now_us to the log (FlightLog.on_loadcell's rows), from the
    ring in one copy; the newest round's ADC flags (None: no round): LoadCells.poll's rounds and
    the flags of its last sample, without a sample per round."""
    n = cells.n
    rows = cells.delivery.rows(now_us)
    for r in rows:
        log.loadcell(int(r[STAMP]), r[RING_THRUST : RING_THRUST + n], r[RING_HEALTHY : RING_HEALTHY + n])
    return cells.healthy_of(rows[-1]) if rows else None

"""The SITL's sensor intake compiled with its mocap input in front of the fusion.

In `flightstack sitl` the Optitrack's frames reach the estimator as a bridge's ATT_POS_MOCAP would
(Endpoint.feed_mocap): rounded to the message's float32 fields, through the input's checks
(flightstack/mavlink/mocap.py MocapInput.take: finite, in range, a unit quaternion, news by
EST_MOC_AGE, newer than the sender's last) and the gate (flightstack/health/mocap.py MocapGate:
not a jump beyond EST_MOC_GATE plus the estimate's speed times the frame's age, not frozen), then
fused, the failsafe's clock set (Commander.on_mocap) and the innovation kept for telemetry.

sitl/lockstep.py `deliver_gated` runs those checks (sitl/mocap_accept.py `accept`) for every frame
they accept beyond doubt, in compiled code, in the lockstep's order (IMU and mocap by stamp, IMU
first on equal ones, then the power readings); it stops before any other frame (late, out of order, a repeated pose, a
jump or within 1e-9 of a limit, where the two sides' rounding could differ), which `GatedIntake`
hands to feed_mocap itself, the one place that rejects, retries and re-acquires. So a frame's
verdict and everything it sets are those of the Python path: GatedIntake writes back what the
accepted frames set there (the input's last stamp, the gate's last pose and counts, the failsafe's
clock, the innovation) and gives the power readings to the telemetry and the battery monitor.
"""

from __future__ import annotations

import math

import numpy as np

from flightstack.health import mocap as gate_rules
from flightstack.mavlink.endpoint import MOCAP_COMPONENT
from flightstack.mavlink.links import SYSTEM_ID
from flightstack.mavlink.mocap import FOREIGN_CLOCK_US, MAX_RANGE_M
from flightstack.types import MocapSample, PowerSample
from sitl.sensors.clock import STAMP
from sitl.sensors.mocap import RING_POS, RING_Q
from sitl.sensors.power import RING_I, RING_V
from sitl.lockstep import deliver_gated
from sitl.mocap_accept import (DONE, G_ARMED, G_FOREIGN_US, G_FUSED, G_GATE_M, G_INNOV, G_JUDGE, G_LAST_T, G_LEN,
                               G_MAX_AGE_MS, G_N, G_NOW, G_PREV, G_PREV_Q, G_RANGE_M, OVERRUN,
                               STOPPED)  # fmt: skip
from sitl.world import READ_MOCAP, READ_POWER

SENDER = (SYSTEM_ID, MOCAP_COMPONENT)  # the in-process Optitrack as the endpoint's input knows it


class GatedIntake:
    """Lockstep's intake for the SITL's controller wrapper (sitl.process._MocapOverMavlink) without a
    log: what its on_imu / on_mocap / on_power do, compiled (`deliver_gated`) for every frame the
    vehicle's mocap input accepts, through `on_mocap` for the others."""

    def __init__(self, world, endpoint, on_mocap) -> None:
        self.kernel = world.kernel
        self.reads = world.kernel_arrays["reads"]  # the rings' read counts, shared with the compiled side
        self.mocap_ring, self.power_ring = world.mocap.ring, world.power.ring
        self.ep, self.on_mocap = endpoint, on_mocap  # the wrapper's: Endpoint.feed_mocap
        # the parts of the vehicle the endpoint's mocap input reads and sets (made once, never replaced)
        self.fc, self.params, self.builder = endpoint.fc, endpoint.cmd.params, endpoint.builder
        self.input, self.gate = endpoint.mocap, endpoint.cmd.health.gate
        self.cmd, self.health, self.failsafes = endpoint.cmd, endpoint.cmd.health, endpoint.cmd.failsafes
        self.g = np.zeros(G_LEN)
        self.g[G_RANGE_M], self.g[G_FOREIGN_US] = MAX_RANGE_M, FOREIGN_CLOCK_US
        self.g[G_JUDGE] = self.health.vehicle == "quad"  # VehicleHealth.mocap_verdict: no reference on a rig

    def deliver(self, frame, now_us: int) -> bool:
        """The frame's samples in (False: a ring overran, nothing read)."""
        g, reads = self.g, self.reads
        power_from = int(reads[READ_POWER])
        while True:
            self._load()
            code = deliver_gated(self.kernel, frame, now_us, g)
            if code == OVERRUN:
                return False
            if g[G_N] > 0.0:
                self._accepted(int(g[G_N]))
            if code == DONE:
                break
            ring = self.mocap_ring
            row = ring[int(reads[READ_MOCAP]) % ring.shape[0]].tolist()
            reads[READ_MOCAP] += 1
            self.on_mocap(MocapSample(int(row[STAMP]), tuple(row[RING_POS : RING_POS + 3]), tuple(row[RING_Q : RING_Q + 4])))
        power_to = int(reads[READ_POWER])
        if power_to > power_from:
            ring, on_power = self.power_ring, self.health.on_power
            for j in range(power_from, power_to):
                row = ring[j % ring.shape[0]].tolist()
                s = PowerSample(int(row[STAMP]), row[RING_V], row[RING_I])
                on_power(s)
            self.builder.power = s  # telemetry reads the newest
        return True

    def _load(self) -> None:
        """The Python side's state into g, as feed_mocap would read it for the next frame."""
        g, prev = self.g, self.gate._prev_pose
        g[G_ARMED] = 1.0 if self.fc.armed else 0.0
        g[G_FUSED] = 0.0 if self.failsafes.last_mocap_us is None else 1.0
        g[G_LAST_T] = self.input.last_t_us.get(SENDER, -1)
        g[G_PREV : G_PREV + 3] = prev[0] if prev is not None else math.nan
        g[G_PREV_Q : G_PREV_Q + 4] = prev[1] if prev is not None else math.nan
        g[G_MAX_AGE_MS] = self.params["EST_MOC_AGE"]
        g[G_GATE_M] = self.gate.gate_m
        g[G_NOW] = self.ep.t_us

    def _accepted(self, n: int) -> None:
        """What feed_mocap sets for n accepted frames, the last of them in g."""
        v = self.g.tolist()
        t = int(v[G_LAST_T])
        self.input.last_t_us[SENDER] = t
        gate = self.gate
        gate._prev_pose = (tuple(v[G_PREV : G_PREV + 3]), tuple(v[G_PREV_Q : G_PREV_Q + 4]))  # accept's unit q
        gate._repeats = 0
        gate._run_start_us = gate._run_last = None
        gate.counts[gate_rules.ACCEPT] += n
        self.builder.innovation = tuple(v[G_INNOV : G_INNOV + 3])
        self.cmd.on_mocap(t)  # the failsafe keeps the newest fused stamp: the last one

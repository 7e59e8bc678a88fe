"""World: one vehicle (quad, dual see-saw, single-rotor rig), its environment and its sensors.

Contract (for sitl/lockstep.py and the flight stack; see docs/architecture.md "The fast path"):

    w = World(vehicle, seed, lock_level=False, loadcell="column", overrides=None)
        vehicle   "quad" | "seesaw" | "single-rotor"
        seed      int; every generator is spawned from numpy SeedSequence(seed): same seed ->
                  bit-identical trace, different seed -> different trace
        lock_level  rigs only: hold the beam at 0 rad (the paper's open-loop thrust measurements)
        loadcell  "beam" (CE08685) | "column" (DYZ-100) parameter set
        overrides {"<file>.<dotted.key>": value} applied on top of the shipped parameter files
                  (e.g. "quad.body.mass", "rotor.radius", "fan.jet.test_speed",
                  "loadcell_column.cell.noise", "nau7802.adc.rate"); checked like the file
        The world starts at t_us = TARE_US (100 ms): the load cells tare at rest first, rotors
        stopped and the beam held.
    w.n_rotors                       4 for the quad, 2 for the see-saw, 1 for the single-rotor rig
    w.kernel                         the world's arrays (state, parameters, environment, sensors,
                                     pre-drawn noise, ring read cursors) as one numba structref whose
                                     fields KERNEL_FIELDS lists (flightstack.bundle: one argument to unbox per
                                     compiled call; a plain namespace with NUMBA_DISABLE_JIT); same
                                     field types for every vehicle (one compile). w.kernel_arrays: the
                                     same arrays by field name
    world_tick(kernel, throttle, t_us, loadcell_out) -> bool    (compiled, module-level)
        throttle      float64[n_rotors], ESC command 0..1 (clipped)
        t_us          int, the world's time on entry (== w.t_us); the tick integrates
                      [t_us, t_us + 1000) and leaves the world at t_us + 1000
        loadcell_out  float64[n_rotors]; when a load-cell conversion round k with stamp
                      (k * 1_000_000) // 320 <= t_us + 1000 became due, it is written here
                      (N, tared, positive = rotor pulling up) and the call returns True
    w.sync()                         after running world_tick from compiled code, call once per
                                     frame (at least every SYNC_TICKS = 500 ticks): refills noise
                                     blocks and collects the sensor samples the ticks produced
    w.advance(n_ticks, throttle)     the plant alone: n ticks of world_tick at constant throttle
    w.t_us                           current world time, integer us
    w.poll_imu() -> list[ImuSample]          samples whose stamp + latency <= w.t_us, not yet polled
    w.poll_mocap() -> list[MocapSample]      (dropped frames never appear)
    w.poll_power() -> list[PowerSample]
    w.poll_fc_gyro() -> list[GyroSample]     the flight controller's MEMS gyro (issue 18)
    w.poll_esc() -> list[EscSample]          ESC telemetry rounds (lost replies NaN)
    w.poll_loadcell() -> list[LoadCellSample]   same rule, for logging (the fast path uses
                                     loadcell_out); only the last ~0.5 s of rounds are kept
    w.delivered_sensors()            (imu, mocap, power, fc_gyro, esc) whose rings a compiled runner may read
                                     instead of poll_* (None while poll_* has samples pending)
    w.place(position, rotor_speed=None, yaw=0.0)  quad only: put it level, heading yaw (rad), at rest at `position` (NED)
    w.truth() -> Truth                 frozen: t_us, position, velocity (NED), q, roll, pitch, yaw,
                                       rates (FRD), rotor_speed, rotor_thrust, bus_voltage,
                                       bus_current
    Environment knobs (the SITL maps SIM_ parameters onto them):
    w.set_fan_throttle(pct)            0..100 %, constant
    w.start_fan_schedule()             the paper's ascending-then-descending step schedule, from now
    w.fan_schedule_duration_us         one schedule run including its settled air
    w.set_fan_placement(name)          "below-rotor0" (rigs' default) | "below-quad" (the quad's,
                                       aimed at QUAD_HOVER_POINT) | "crosswind-rotor0" (rigs: level
                                       with rotor 0, at fan.jet.crosswind_azimuth from the beam)
    w.start_plate_cycle(repetitions=None)  rigs: the paper's moving plate under rotor 0, from now
    w.plate_sequence_duration_us
    w.set_wind(speed, dir_deg, turbulence)   steady wind from dir_deg (compass, from) + Dryden
    w.faults                           injected faults (sitl/faults.py: load cells, mocap, motors,
                                       the battery's discharge), applied inside world_tick

Frames and units: NED world (ground plane z = 0), FRD body, quaternion (w, x, y, z) body -> NED,
SI units, integer-us time. Rig pitch is the beam angle about body y, positive when the +x end rises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np
from numba import njit
from numba import types as nbtypes
from numba.experimental import structref

from flightstack.types import EscSample, GyroSample, ImuSample, LoadCellSample, MocapSample, PowerSample, Quat, Vec3, fast_maker
from flightstack.bundle import bundle_maker, bundle_type
from sitl.borrowed import NO_NRT, borrowed
from sitl.config import ConfigError
from sitl.environment import FAN_PLACEMENTS
from sitl.environment.fan import S_BEND_ROTOR, S_LEVEL, Fan, fan_compose, fan_disc_shape, fan_set_deflection, fan_step, load_fan_params
from sitl.environment.noise import PCG_WORDS, refill_rows, take_row
from sitl.environment.plate import S_Z_GROUND, S_Z_TOP, Plate, load_plate_params, plate_cover, plate_moving, plate_placed, plate_step
from sitl.environment.wind import Wind, load_wind_params, wind_gusty, wind_step, wind_velocity
from sitl.fastmath import FASTMATH
from sitl.faults import F_BAT_ON, F_MOTOR_MASK, Faults, apply_loadcell_faults, apply_mocap_faults, apply_motor_faults, battery_step
from sitl.physics import layout as L
from sitl.physics.dynamics import beam_pitch
from sitl.physics.plant import Plant, plant_outputs, plant_tick
from sitl.physics.quaternion import euler, rotate
from sitl.physics.rotor import hover_induced, translational_inflow_drop
from sitl.physics.vehicle import VEHICLE_FILES, load_vehicle
from sitl.sensors.clock import H_COUNT, H_NEXT, clock_running, start_clock, stop_clock, visible_end
from sitl.sensors.esc import P_RATE as ESC_RATE
from sitl.sensors.esc import EscTelemetry, esc_sample, load_esc_params
from sitl.sensors.fc_gyro import P_RATE as GYRO_RATE
from sitl.sensors.fc_gyro import FcGyro, fc_gyro_sample, load_fc_gyro_params
from sitl.sensors.imu import Imu, imu_sample, load_imu_params
from sitl.sensors.loadcell import LoadCells, load_loadcell_params, loadcell_convert, loadcell_update
from sitl.sensors.mocap import Mocap, load_mocap_params, mocap_sample
from sitl.sensors.power import PowerMonitor, load_power_params, power_sample

TICK_US = 1000
FAN_DISC_TICKS = 4  # the fan's disc averages' geometry is refreshed every 4 ms (docs/architecture.md "Numerics")
SYNC_TICKS = 500  # most ticks between World.sync() calls: every noise block holds >= 1000 ticks' rows
LOADCELL_FILES = {"beam": "loadcell_beam", "column": "loadcell_column"}
TARE_SAMPLES = 32  # 100 ms of ADC rounds at 320 Hz, beam held still
TARE_US = 100_000
QUAD_HOVER_POINT = (0.0, 0.0, -1.0)  # m NED: where "below-quad" aims the fan (chosen: 1 m up)
# parameter files other than the vehicle's that overrides may address
OTHER_FILES = ("fan", "plate", "wind", "imu", "mocap", "power", "nau7802", "battery_charge", "fc_gyro", "esc",
               *LOADCELL_FILES.values())

F8, I8 = np.float64, np.int64
# World.kernel's fields (name, dtype, ndim): plant state, parameters, geometry, aux, bus, integrator scratch,
# the thrust fluctuation's noise and cursor, clipped throttle, clock (us), wind and fan air (m/s,
# NED) at the rotor being evaluated, the fan's held disc-average shapes per rotor (m/s at full
# throttle: mean at [i], rms at [MAX_ROTORS + 1 + i]; [MAX_ROTORS]: 1 while they are valid), then per model its state, parameters / coefficients, noise
# block and (sensors) ring, the faults and their noise, and the IMU/mocap/power read cursors
KERNEL_FIELDS = (
    ("x", F8, 1), ("p", F8, 1), ("g", F8, 2), ("a", F8, 2), ("b", F8, 1), ("work", F8, 2),
    ("vrs_noise", F8, 2), ("vrs_state", F8, 1), ("thr", F8, 1), ("clock", I8, 1),
    ("wind_air", F8, 1), ("fan_air", F8, 1), ("fan_shape", F8, 1),
    ("fan_s", F8, 1), ("fan_p", F8, 1), ("fan_n", F8, 2), ("plate_s", F8, 1), ("plate_p", F8, 1),
    ("wind_s", F8, 1), ("wind_c", F8, 1), ("wind_n", F8, 2),
    ("lc_s", F8, 1), ("lc_p", F8, 1), ("lc_n", F8, 2), ("lc_r", F8, 2),
    ("imu_s", F8, 1), ("imu_p", F8, 1), ("imu_n", F8, 2), ("imu_r", F8, 2),
    ("moc_s", F8, 1), ("moc_p", F8, 1), ("moc_n", F8, 2), ("moc_r", F8, 2),
    ("pow_s", F8, 1), ("pow_p", F8, 1), ("pow_n", F8, 2), ("pow_r", F8, 2),
    ("flt", F8, 1), ("flt_n", F8, 2), ("reads", I8, 1),
    ("gyr_s", F8, 1), ("gyr_p", F8, 1), ("gyr_n", F8, 2), ("gyr_r", F8, 2),
    ("esc_s", F8, 1), ("esc_p", F8, 1), ("esc_n", F8, 2), ("esc_r", F8, 2),
)  # fmt: skip
READ_IMU, READ_MOCAP, READ_POWER, READ_GYRO, READ_ESC = range(5)  # kernel.reads: rows of each ring delivered so far


@structref.register
class WorldKernelType(nbtypes.StructRef):
    """numba type of World.kernel (flightstack.bundle)."""


class WorldKernel(structref.StructRefProxy):
    """World.kernel seen from Python: a handle that compiled calls take as one argument. Its fields
    are views without a reference count (sitl.borrowed); `arrays` (set by make_kernel) owns them."""


KERNEL_TYPE = bundle_type(WorldKernelType, KERNEL_FIELDS)


@njit(cache=True)
def _new_kernel(x, p, g, a, b, work, vrs_noise, vrs_state, thr, clock, wind_air, fan_air, fan_shape, fan_s, fan_p, fan_n,
                plate_s, plate_p, wind_s, wind_c, wind_n, lc_s, lc_p, lc_n, lc_r, imu_s, imu_p, imu_n, imu_r,
                moc_s, moc_p, moc_n, moc_r, pow_s, pow_p, pow_n, pow_r, flt, flt_n, reads,
                gyr_s, gyr_p, gyr_n, gyr_r, esc_s, esc_p, esc_n, esc_r):  # fmt: skip
    k = structref.new(KERNEL_TYPE)
    k.x, k.p, k.g, k.a, k.b, k.work = borrowed(x), borrowed(p), borrowed(g), borrowed(a), borrowed(b), borrowed(work)
    k.vrs_noise, k.vrs_state, k.thr, k.clock, k.wind_air, k.fan_air = borrowed(vrs_noise), borrowed(vrs_state), borrowed(thr), borrowed(clock), borrowed(wind_air), borrowed(fan_air)
    k.fan_shape = borrowed(fan_shape)
    k.fan_s, k.fan_p, k.fan_n, k.plate_s, k.plate_p = borrowed(fan_s), borrowed(fan_p), borrowed(fan_n), borrowed(plate_s), borrowed(plate_p)
    k.wind_s, k.wind_c, k.wind_n = borrowed(wind_s), borrowed(wind_c), borrowed(wind_n)
    k.lc_s, k.lc_p, k.lc_n, k.lc_r = borrowed(lc_s), borrowed(lc_p), borrowed(lc_n), borrowed(lc_r)
    k.imu_s, k.imu_p, k.imu_n, k.imu_r = borrowed(imu_s), borrowed(imu_p), borrowed(imu_n), borrowed(imu_r)
    k.moc_s, k.moc_p, k.moc_n, k.moc_r = borrowed(moc_s), borrowed(moc_p), borrowed(moc_n), borrowed(moc_r)
    k.pow_s, k.pow_p, k.pow_n, k.pow_r = borrowed(pow_s), borrowed(pow_p), borrowed(pow_n), borrowed(pow_r)
    k.flt, k.flt_n, k.reads = borrowed(flt), borrowed(flt_n), borrowed(reads)
    k.gyr_s, k.gyr_p, k.gyr_n, k.gyr_r = borrowed(gyr_s), borrowed(gyr_p), borrowed(gyr_n), borrowed(gyr_r)
    k.esc_s, k.esc_p, k.esc_n, k.esc_r = borrowed(esc_s), borrowed(esc_p), borrowed(esc_n), borrowed(esc_r)
    return k


_make_kernel = bundle_maker(WorldKernelType, WorldKernel, KERNEL_FIELDS, _new_kernel)


def make_kernel(**arrays):
    """The world kernel over `arrays` (bundle_maker's checks). Its fields are views without a
    reference count (sitl.borrowed), so its proxy keeps the arrays for as long as it lives: a kernel
    made from temporaries would otherwise read freed memory."""
    k = _make_kernel(**arrays)
    if isinstance(k, WorldKernel):  # (with NUMBA_DISABLE_JIT a namespace of the arrays themselves)
        k.arrays = arrays
    return k


@njit(cache=True, fastmath=FASTMATH)
def world_tick(kernel, throttle, t_us, loadcell_out):
    """One base tick from t_us: environment, plant, sensors at t_us + 1000. True on a load-cell round."""
    k = kernel
    x, p, g, a, b, thr = k.x, k.p, k.g, k.a, k.b, k.thr
    fan_s, fan_p, plate_s, plate_p = k.fan_s, k.fan_p, k.plate_s, k.plate_p
    wind_s, wind_c, wind_air, fan_air = k.wind_s, k.wind_c, k.wind_air, k.fan_air
    n = g.shape[0]
    dt = p[L.P_DT]
    for i in range(n):  # an ESC given a NaN stops the motor (a plain clamp would pass it to the plant)
        thr[i] = min(max(throttle[i], 0.0), 1.0) if throttle[i] == throttle[i] else 0.0
    flt = k.flt
    # a hook or model is called only when it has work (its own first check, made here): each call
    # costs its array arguments' reference counts, as slices do
    if flt[F_MOTOR_MASK] != 0.0:
        apply_motor_faults(flt, thr)
    # environment over this tick, at each hub (positions of the last tick's end); vectors go as
    # tuples, outputs into whole arrays: a slice or row view costs a reference count in here
    fan_step(fan_s, fan_p, k.fan_n, t_us, dt)
    if plate_moving(plate_s):
        plate_step(plate_s, plate_p, t_us)
    if wind_gusty(wind_c):
        wind_step(wind_s, wind_c, k.wind_n)
    wind_velocity(wind_s, wind_c, wind_air)
    radius = p[L.P_RADIUS]
    j = int(fan_s[S_BEND_ROTOR])
    if j >= 0:  # a crosswind: rotor j's wake (along body +z) turns the jet for the rotors behind it
        omega = x[L.X_OMEGA + j]
        speed = math.hypot(a[j, L.A_AIRB], a[j, L.A_AIRB + 1])  # last tick's in-plane air at rotor j
        induced = hover_induced(p, omega) - translational_inflow_drop(p, omega, speed)
        hub = (a[j, L.A_HUB], a[j, L.A_HUB + 1], a[j, L.A_HUB + 2])
        fan_set_deflection(fan_s, fan_p, hub, rotate(x, L.X_Q, 0.0, 0.0, 1.0), induced, radius)
    # the fan's disc averages: their geometry part (fan_disc_shape, at full throttle) is refreshed
    # every FAN_DISC_TICKS-th tick and held in between; the level and the turbulence act every tick
    level, shape = fan_s[S_LEVEL], k.fan_shape
    if level <= 0.0:
        shape[L.MAX_ROTORS] = 0.0  # fan off: no jet, and the held shapes are void
        fan_air[0] = fan_air[1] = fan_air[2] = 0.0
    elif shape[L.MAX_ROTORS] == 0.0 or (t_us // TICK_US) % FAN_DISC_TICKS == 0:
        ex = rotate(x, L.X_Q, 1.0, 0.0, 0.0)  # the disc plane's axes (body x, y) in NED
        ey = rotate(x, L.X_Q, 0.0, 1.0, 0.0)
        for i in range(n):
            u, s = fan_disc_shape(fan_s, fan_p, (a[i, L.A_HUB], a[i, L.A_HUB + 1], a[i, L.A_HUB + 2]), ex, ey, radius)
            shape[i], shape[L.MAX_ROTORS + 1 + i] = u, s  # mean, then rms after the valid flag
        shape[L.MAX_ROTORS] = 1.0
    for i in range(n):
        hub = (a[i, L.A_HUB], a[i, L.A_HUB + 1], a[i, L.A_HUB + 2])
        if level > 0.0:
            fan_compose(fan_s, level * shape[i], level * shape[L.MAX_ROTORS + 1 + i], fan_air)
        for c in range(3):
            a[i, L.A_AIR + c] = wind_air[c] + fan_air[c]
        a[i, L.A_SURF] = plate_s[S_Z_GROUND]
        a[i, L.A_PLATE] = plate_s[S_Z_TOP]
        a[i, L.A_COVER] = plate_cover(plate_s, plate_p, hub, radius) if plate_placed(plate_s) else 0.0
    plant_tick(x, thr, p, g, a, b, k.work, k.vrs_noise, take_row(k.vrs_state, k.vrs_noise))
    if flt[F_BAT_ON] >= 0.5:
        battery_step(flt, p, b, dt)
    t_end = t_us + TICK_US
    # sensors sample the end-of-tick state
    lc_s, lc_p = k.lc_s, k.lc_p
    for i in range(n):
        loadcell_update(lc_s, lc_p, i, a[i, L.A_THRUST], a[i, L.A_FAXIAL], x[L.X_OMEGA + i], dt)
    # each sampler is called only when its clock has a sample due (the check it starts with): a
    # call with nothing to do would still cost its array arguments' reference counts
    got = False
    if t_end >= lc_s[H_NEXT]:
        got = loadcell_convert(lc_s, lc_p, k.lc_n, k.lc_r, t_end, loadcell_out)
        if got:
            apply_loadcell_faults(flt, k.flt_n, lc_s, k.lc_r, t_end, loadcell_out)
    q = (x[L.X_Q], x[L.X_Q + 1], x[L.X_Q + 2], x[L.X_Q + 3])
    if t_end >= k.imu_s[H_NEXT]:
        rates = (x[L.X_RATE], x[L.X_RATE + 1], x[L.X_RATE + 2])
        force = (b[L.B_ACC], b[L.B_ACC + 1], b[L.B_ACC + 2])
        imu_sample(k.imu_s, k.imu_p, k.imu_n, k.imu_r, t_end, q, rates, force)
    if t_end >= k.moc_s[H_NEXT]:
        position = (x[L.X_POS], x[L.X_POS + 1], x[L.X_POS + 2])
        wrote = mocap_sample(k.moc_s, k.moc_p, k.moc_n, k.moc_r, t_end, position, q)
        apply_mocap_faults(flt, k.moc_s, k.moc_r, wrote)
    if t_end >= k.pow_s[H_NEXT]:
        power_sample(k.pow_s, k.pow_p, k.pow_n, k.pow_r, t_end, b[L.B_VOLT], b[L.B_CURR])
    # the FC gyro and the ESC telemetry (issue 18's FC cascade, INDI, rotor-speed and power loops)
    if t_end >= k.gyr_s[H_NEXT]:
        fc_gyro_sample(k.gyr_s, k.gyr_p, k.gyr_n, k.gyr_r, t_end, x[L.X_RATE], x[L.X_RATE + 1], x[L.X_RATE + 2])
    if t_end >= k.esc_s[H_NEXT]:
        esc_sample(k.esc_s, k.esc_p, k.esc_n, k.esc_r, t_end, x, a, thr, b[L.B_VOLT], n)
    k.clock[0] = t_end
    return got


@njit(cache=True)
def fast_sensors_on(kernel):
    """Whether the FC gyro and ESC telemetry sample (they start and stop together)."""
    return clock_running(kernel.gyr_s)


@njit(cache=True)
def set_fast_sensors(kernel, on, t_us):
    """Start or stop the FC gyro and ESC telemetry at t_us (the last tick's end): a runner whose laws
    read neither stops them, so the world tick skips their samplers (docs/architecture.md "Keeping the
    compiled path cheap"). Started, they resume on their grids with the next sample an always-running
    clock would take, and rows written before the stop are dropped unread, so a law switched on in
    flight reads only fresh samples. Their own noise blocks alone are touched: the other sensors'
    and the plant's traces are the same either way."""
    k = kernel
    if on:
        start_clock(k.gyr_s, k.gyr_p[GYRO_RATE], t_us, TICK_US)
        start_clock(k.esc_s, k.esc_p[ESC_RATE], t_us, TICK_US)
        k.reads[READ_GYRO] = np.int64(k.gyr_s[H_COUNT])
        k.reads[READ_ESC] = np.int64(k.esc_s[H_COUNT])
    else:
        stop_clock(k.gyr_s)
        stop_clock(k.esc_s)


@njit(cache=True, **NO_NRT)
def _refill_if_due(noise, state, pcg, slot):
    if 2 * state[0] >= noise.shape[0]:
        refill_rows(noise, state, pcg, slot)


@njit(cache=True)
def refill_noise(kernel, pcg):
    """World.sync's noise refills in one compiled call: every block (World._noise's order, its
    PCG64 state in pcg[i]) at least half used is refilled (sitl.environment.noise.refill_rows).
    Returns -1, or the index of a block that overran (more rows used than it holds: nothing is
    refilled then, and NoiseBlock.check reports it)."""
    k = kernel
    blocks = ((k.vrs_noise, k.vrs_state), (k.fan_n, k.fan_s), (k.wind_n, k.wind_s), (k.lc_n, k.lc_s),
              (k.imu_n, k.imu_s), (k.moc_n, k.moc_s), (k.pow_n, k.pow_s), (k.gyr_n, k.gyr_s), (k.esc_n, k.esc_s))
    for i in range(len(blocks)):
        noise, state = blocks[i]
        if state[0] > noise.shape[0]:
            return i
    # one call a block, not a loop over the tuple: indexed by a loop variable, the tuple's arrays
    # were reloaded from memory on every draw (2x the draws' cost); the slot as np.int64, as a bare
    # literal numba compiles _refill_if_due and refill_rows once per value (9x, ~17 s of CPU cold)
    _refill_if_due(k.vrs_noise, k.vrs_state, pcg, np.int64(0))
    _refill_if_due(k.fan_n, k.fan_s, pcg, np.int64(1))
    _refill_if_due(k.wind_n, k.wind_s, pcg, np.int64(2))
    _refill_if_due(k.lc_n, k.lc_s, pcg, np.int64(3))
    _refill_if_due(k.imu_n, k.imu_s, pcg, np.int64(4))
    _refill_if_due(k.moc_n, k.moc_s, pcg, np.int64(5))
    _refill_if_due(k.pow_n, k.pow_s, pcg, np.int64(6))
    _refill_if_due(k.gyr_n, k.gyr_s, pcg, np.int64(7))
    _refill_if_due(k.esc_n, k.esc_s, pcg, np.int64(8))
    return -1


@njit(cache=True)
def drain_counts(kernel, t_us, out):
    """World.sync's check of the delivered sensors' rings in one compiled call: out[s] (READ_*
    order) is the number of rows to drain from ring s, those visible by t_us (visible_end) if
    at least half of the ring is unread, else 0; -1 for a ring that overran (Delivery.take raises)."""
    k = kernel
    rings = ((k.imu_r, k.imu_s), (k.moc_r, k.moc_s), (k.pow_r, k.pow_s), (k.gyr_r, k.gyr_s), (k.esc_r, k.esc_s))
    for s in range(len(rings)):
        ring, state = rings[s]
        read = k.reads[s]
        out[s] = 0
        if 2 * (np.int64(state[H_COUNT]) - read) >= ring.shape[0]:
            end = visible_end(ring, state, np.int64(H_COUNT), read, t_us)  # (int64: the one specialisation of every reader)
            out[s] = end - read if end >= 0 else end


@njit(cache=True)
def discard_rows(kernel):
    """World.place's drop of the delivered sensors' unread rows in one compiled call: each read
    cursor (READ_* order) set to its ring's write count, up to the first ring that overran (more
    rows unread than it holds, Delivery.discard raises), whose index is returned; else -1."""
    k = kernel
    rings = ((k.imu_r, k.imu_s), (k.moc_r, k.moc_s), (k.pow_r, k.pow_s), (k.gyr_r, k.gyr_s), (k.esc_r, k.esc_s))
    for s in range(len(rings)):
        ring, state = rings[s]
        written = np.int64(state[H_COUNT])
        if written - k.reads[s] > ring.shape[0]:
            return s
        k.reads[s] = written
    return -1


@njit(cache=True, fastmath=FASTMATH)
def run_ticks(kernel, throttle, t_us, n_ticks, loadcell_out):
    """n_ticks world ticks at constant throttle from t_us (the plant alone)."""
    for k in range(n_ticks):
        world_tick(kernel, throttle, t_us + k * TICK_US, loadcell_out)


@dataclass(frozen=True, slots=True)
class Truth:
    """The world's true state at t_us (for tests, logs and metrics; never fed to the controller)."""

    t_us: int
    position: Vec3  # m NED (the CoG; a rig's pivot)
    velocity: Vec3  # m/s NED
    q: Quat  # body FRD -> NED
    roll: float  # rad
    pitch: float  # rad (a rig's beam angle, +x end up)
    yaw: float  # rad
    rates: Vec3  # rad/s FRD
    rotor_speed: tuple[float, ...]  # rad/s
    rotor_thrust: tuple[float, ...]  # N, positive up
    bus_voltage: float  # V
    bus_current: float  # A


_make_truth = fast_maker(Truth)


def _unread(sensor) -> int:
    """Samples a sensor wrote to its ring that have not been polled yet."""
    d = sensor.delivery
    return int(sensor.state[d.count_index]) - d.read


def _split_overrides(overrides: Mapping[str, object] | None):
    """Physics overrides (checked by load_vehicle) and the other files' keys, by file."""
    physics: dict[str, object] = {}
    other: dict[str, dict[str, object]] = {f: {} for f in OTHER_FILES}
    for key, value in (overrides or {}).items():
        head, _, rest = key.partition(".")
        if head in other and rest:
            other[head][rest] = value  # nau7802 keys stay "adc.*", as its loader expects
        else:
            physics[key] = value
    return physics, other


class World:
    """One vehicle in its environment with its sensors; see the module docstring for the contract."""

    def __init__(
        self,
        vehicle: str,
        seed: int,
        lock_level: bool = False,
        loadcell: str = "column",
        overrides: Mapping[str, object] | None = None,
    ) -> None:
        if vehicle not in VEHICLE_FILES:
            raise ValueError(f"vehicle {vehicle!r}: expected one of {sorted(VEHICLE_FILES)}")
        if loadcell not in LOADCELL_FILES:
            raise ValueError(f"loadcell {loadcell!r}: expected one of {sorted(LOADCELL_FILES)}")
        physics, other = _split_overrides(overrides)
        v = load_vehicle(vehicle, lock_level, physics)
        cell = LOADCELL_FILES[loadcell]
        lc_over = {**other[cell], **other["nau7802"]}
        for f in LOADCELL_FILES.values():
            if f != cell and other[f]:
                raise ConfigError(f"override {next(iter(other[f]))!r} of {f}: this world uses {cell}")
        rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(10)]  # the first 8 as before 10 (spawn is by index)
        self.vehicle = vehicle
        self.lock_level = lock_level
        self.plant = Plant(v, rngs[0])
        self.fan = Fan(load_fan_params("fan", other["fan"]), rngs[1])
        self.plate = Plate(load_plate_params("plate", other["plate"]), ground_z=0.0)
        self.wind = Wind(load_wind_params("wind", other["wind"]), rngs[2], v.params[L.P_DT])
        self.loadcells = LoadCells(load_loadcell_params(cell, "nau7802", lc_over), [v.moving_mass] * v.n_rotors, rngs[3])
        self.imu = Imu(load_imu_params("imu", other["imu"]), rngs[4])
        self.mocap = Mocap(load_mocap_params("mocap", other["mocap"]), rngs[5])
        self.power = PowerMonitor(load_power_params("power", other["power"]), rngs[6])
        self.fc_gyro = FcGyro(load_fc_gyro_params("fc_gyro", other["fc_gyro"]), rngs[8])
        self.esc = EscTelemetry(load_esc_params("esc", other["esc"]), rngs[9], n_rotors=v.n_rotors)
        self.faults = Faults(self.loadcells.params, float(v.params[L.P_EMF]), rngs[7], other["battery_charge"])
        self._clock = np.zeros(1, dtype=np.int64)
        pl = self.plant
        self._reads = np.zeros(5, dtype=np.int64)
        self._fan_shape = np.zeros(2 * L.MAX_ROTORS + 1)  # mean per rotor, the valid flag, rms per rotor
        for slot, sensor in ((READ_IMU, self.imu), (READ_MOCAP, self.mocap), (READ_POWER, self.power),
                             (READ_GYRO, self.fc_gyro), (READ_ESC, self.esc)):
            sensor.delivery.use_cursor(self._reads, slot)
        sensors = {}
        for prefix, m in (("lc", self.loadcells), ("imu", self.imu), ("moc", self.mocap), ("pow", self.power),
                          ("gyr", self.fc_gyro), ("esc", self.esc)):
            sensors.update({f"{prefix}_s": m.state, f"{prefix}_p": m.params, f"{prefix}_n": m.noise.noise, f"{prefix}_r": m.ring})
        arrays = dict(
            x=pl.x, p=pl.p, g=pl.g, a=pl.a, b=pl.b, work=pl.work, vrs_noise=pl.vrs.noise, vrs_state=pl.vrs_state,
            thr=pl.throttle, clock=self._clock, wind_air=np.zeros(3), fan_air=np.zeros(3), fan_shape=self._fan_shape,
            fan_s=self.fan.state, fan_p=self.fan.params, fan_n=self.fan.noise.noise,
            plate_s=self.plate.state, plate_p=self.plate.params,
            wind_s=self.wind.state, wind_c=self.wind.coef, wind_n=self.wind.noise.noise,
            **sensors, flt=self.faults.f, flt_n=self.faults.noise, reads=self._reads,
        )  # fmt: skip
        self.kernel_arrays = {name: arrays[name] for name, _, _ in KERNEL_FIELDS}  # in the bundle's order
        self.kernel = make_kernel(**self.kernel_arrays)
        # (block, state whose [0] is the block's cursor), see sitl.environment.noise
        self._noise = [(pl.vrs, pl.vrs_state)] + [
            (m.noise, m.state) for m in (self.fan, self.wind, self.loadcells, self.imu, self.mocap, self.power, self.fc_gyro, self.esc)
        ]  # refill_noise's order
        self._pcg = np.zeros((len(self._noise), PCG_WORDS), dtype=np.uint64)  # the blocks' PCG64 states
        for i, (block, _) in enumerate(self._noise):  # every model has drawn its construction-time values
            block.use_stream(self._pcg, i)
        self._delivered = {"imu": self.imu, "mocap": self.mocap, "power": self.power, "fc_gyro": self.fc_gyro,
                           "esc": self.esc}
        self._pending: dict[str, list[np.ndarray]] = {name: [] for name in self._delivered}  # drained row blocks
        self._drain = np.zeros(len(self._delivered), dtype=np.int64)  # drain_counts' output, in READ_* order
        self._loadcell = np.zeros(v.n_rotors)
        if vehicle != "quad":
            self.plate.place(self._hub0_level(), v.state0[L.X_POS : L.X_POS + 3], (0.0, 1.0, 0.0))
            self.set_fan_placement("below-rotor0")
        else:
            self.set_fan_placement("below-quad")
        self._tare()

    @property
    def n_rotors(self) -> int:
        return self.plant.vehicle.n_rotors

    @property
    def t_us(self) -> int:
        return int(self._clock[0])

    def _hub0_level(self) -> np.ndarray:
        """Rotor 0's hub position (NED) with the vehicle level at its initial position."""
        v = self.plant.vehicle
        return v.state0[L.X_POS : L.X_POS + 3] + v.rotors[0, L.G_X : L.G_X + 3]

    def _tare(self) -> None:
        """Tare the load cells at rest, the beam held still (as on power-up): the world starts at TARE_US."""
        p = self.plant.p
        locked = p[L.P_LOCK]
        p[L.P_LOCK] = 1.0
        self.loadcells.settle(p[L.P_GRAV])  # at rest, upright: the specific force along every rotor axis is g
        self.loadcells.start_tare(TARE_SAMPLES)
        self.advance(TARE_US // TICK_US, np.zeros(self.n_rotors))
        p[L.P_LOCK] = locked
        if not self.loadcells.tared:
            raise RuntimeError("load cells did not finish taring")
        # the samples of the tare period are not for the flight stack
        for name, sensor in self._delivered.items():
            sensor.poll(self.t_us)
            self._pending[name].clear()
        self.loadcells.poll(self.t_us)

    # --- running -------------------------------------------------------------------------------

    def advance(self, n_ticks: int, throttle) -> None:
        """Run the plant alone for n_ticks base ticks at a constant throttle (one per rotor, 0..1)."""
        thr = np.asarray(throttle, dtype=np.float64)
        if thr.shape != (self.n_rotors,) or not np.all(np.isfinite(thr)):
            raise ValueError(f"throttle must be {self.n_rotors} finite values, got {throttle!r}")
        left = int(n_ticks)
        while left > 0:
            k = min(left, SYNC_TICKS)
            run_ticks(self.kernel, thr, self.t_us, k, self._loadcell)
            self.sync()
            left -= k

    def sync(self) -> None:
        """Refill the noise blocks that are half used and collect the samples that became visible.

        Call it after every compiled run of at most SYNC_TICKS ticks (the lockstep: every frame).
        Refilling only half-used blocks keeps the per-frame cost low; the rows a model sees do not
        depend on when its block is refilled.
        """
        bad = refill_noise(self.kernel, self._pcg)
        if bad >= 0:
            block, state = self._noise[bad]
            block.check(state)  # raises: the overrun
        # samples wait in their sensor's ring until polled; a ring half full is drained into the
        # pending list so that it never overruns when nobody polls (the plant alone); as raw rows
        # in one copy, made samples only if polled (the FC gyro and ESC rows the plant alone
        # drains, 1500 a second, cost ~3x its ticks as samples)
        drain_counts(self.kernel, self.t_us, self._drain)
        for (name, sensor), k in zip(self._delivered.items(), self._drain.tolist()):
            if k > 0:
                self._pending[name].append(sensor.delivery.take_rows(k))
            elif k < 0:
                sensor.delivery.take(self.t_us)  # raises: the overrun
        # load-cell rounds (320 Hz, the fast path reads them through loadcell_out) are converted
        # only when polled; rounds older than half the ring are dropped unseen
        d = self.loadcells.delivery
        d.read = max(d.read, d.read + _unread(self.loadcells) - self.loadcells.ring.shape[0] // 2)

    def _take(self, name: str) -> list:
        sensor = self._delivered[name]
        out = []
        for rows in self._pending[name]:  # (extend: no Python loop a sample)
            out += sensor.samples(rows)
        out += sensor.poll(self.t_us)
        self._pending[name] = []
        return out

    def poll_imu(self) -> list[ImuSample]:
        return self._take("imu")

    def poll_mocap(self) -> list[MocapSample]:
        return self._take("mocap")

    def poll_power(self) -> list[PowerSample]:
        return self._take("power")

    def poll_fc_gyro(self) -> list[GyroSample]:
        return self._take("fc_gyro")

    def poll_esc(self) -> list[EscSample]:
        return self._take("esc")

    def poll_loadcell(self) -> list[LoadCellSample]:
        return self.loadcells.poll(self.t_us)

    def delivered_sensors(self):
        """(imu, mocap, power, fc_gyro, esc) for a runner that reads their rings in compiled code (the lockstep:
        ring, state and delivery.read of each, in poll_*'s order and visibility rule), or None
        while samples wait in the pending lists, which only poll_* hands out."""
        if any(self._pending.values()):
            return None
        return self.imu, self.mocap, self.power, self.fc_gyro, self.esc

    def truth(self) -> Truth:
        x, a, b = self.plant.x, self.plant.a, self.plant.b
        roll, pitch, yaw = euler(x, L.X_Q)
        if self.vehicle != "quad":
            pitch = beam_pitch(x)
        n = self.n_rotors
        s = x.tolist()  # the state as Python floats in one call (a float() per element cost ~6x more)
        # by position (t_us, position, velocity, q, roll, pitch, yaw, rates, rotor speed and thrust, bus)
        return _make_truth(self.t_us, tuple(s[L.X_POS : L.X_POS + 3]), tuple(s[L.X_VEL : L.X_VEL + 3]),
                     tuple(s[L.X_Q : L.X_Q + 4]), float(roll), float(pitch), float(yaw),
                     tuple(s[L.X_RATE : L.X_RATE + 3]), tuple(s[L.X_OMEGA : L.X_OMEGA + n]),
                     tuple(a[:, L.A_THRUST].tolist()), float(b[L.B_VOLT]), float(b[L.B_CURR]))  # fmt: skip

    def place(self, position, rotor_speed: float | None = None, yaw: float = 0.0) -> None:
        """Put the quad at `position` (NED, m), level, heading `yaw` (rad), at rest, rotors at `rotor_speed` (rad/s) if given."""
        if self.vehicle != "quad":
            raise ValueError("only the free-flying quad can be placed; a rig turns about its pivot")
        pos = np.asarray(position, dtype=np.float64)
        p = pos.tolist()  # (the checks and writes on Python floats: numpy's per-call costs were most of a place)
        if pos.shape != (3,) or not all(map(math.isfinite, p)):
            raise ValueError(f"position must be a finite NED 3-vector, got {position!r}")
        x = self.plant.x
        # position, velocity, attitude (about NED z, down), rates: x[X_POS : X_RATE + 3] in one write
        x[L.X_POS : L.X_RATE + 3] = [*p, 0.0, 0.0, 0.0, float(np.cos(yaw / 2.0)), 0.0, 0.0, float(np.sin(yaw / 2.0)), 0.0, 0.0, 0.0]
        if rotor_speed is not None:
            x[L.X_OMEGA : L.X_OMEGA + self.n_rotors] = rotor_speed
        pl = self.plant
        plant_outputs(x, pl.throttle, pl.p, pl.g, pl.a, pl.b, pl.work, 0.0)  # no finite-difference kick
        self._fan_shape[L.MAX_ROTORS] = 0.0  # the held disc averages were of the old pose
        # samples measured before are not of this pose: every ring's rows dropped unread
        overran = discard_rows(self.kernel)
        for pending in self._pending.values():
            pending.clear()
        if overran >= 0:
            list(self._delivered.values())[overran].delivery.discard()  # raises: the overrun

    # --- environment knobs ---------------------------------------------------------------------

    def set_fan_throttle(self, pct: float) -> None:
        self.fan.set_throttle(float(pct))

    def start_fan_schedule(self) -> None:
        self.fan.start_schedule(self.t_us)

    @property
    def fan_schedule_duration_us(self) -> int:
        return self.fan.schedule_duration_us

    def set_fan_placement(self, name: str) -> None:
        """Aim the fan: up under rotor 0 (rigs) or the quad's hover point, or level at rotor 0
        at fan.jet.crosswind_azimuth from the beam (the paper's crosswind, 50 cm in front)."""
        if name not in FAN_PLACEMENTS:
            raise ValueError(f"fan placement {name!r}: expected one of {FAN_PLACEMENTS}")
        if name == "below-quad":
            self.fan.place_upward_below(np.array(QUAD_HOVER_POINT))
        elif name == "below-rotor0":
            self.fan.place_upward_below(self._hub0_level())
        else:
            if self.vehicle == "quad":
                raise ValueError("crosswind-rotor0 is a rig placement")
            self.fan.place_crosswind_on_beam(self._hub0_level())
            if self.n_rotors > 1:
                self.fan.bend_at(0)  # rotor 0's wake turns the jet before it reaches rotor 1
        self.fan_placement = name
        self._fan_shape[L.MAX_ROTORS] = 0.0  # the held disc averages were of the old jet

    def start_plate_cycle(self, repetitions: int | None = None) -> None:
        if self.vehicle == "quad":
            raise ValueError("the ground-effect plate belongs to the rig experiments")
        self.plate.start(self.t_us, repetitions)

    @property
    def plate_sequence_duration_us(self) -> int:
        return self.plate.sequence_duration_us

    def set_wind(self, speed: float, dir_deg: float, turbulence: float) -> None:
        self.wind.set(speed, dir_deg, turbulence)

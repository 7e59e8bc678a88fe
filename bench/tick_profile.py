"""Where the microseconds of a closed-loop frame go: each part of the world tick, the controller's
compiled work and the Python-level frame, each timed alone in a compiled loop on the live arrays of
the bench/closed_loop.py scene (the quad holding over the fan at 100 %).

Each part runs N times inside one compiled call on a copy of the world taken in flight; the copy is
restored between repetitions, and the best of R repetitions is kept (a shared machine only ever
adds time). Parts run alone lose the cross-function scheduling they get inlined into world_tick, so
their sum need not equal the whole tick; the table says what each costs, the whole tick what they
cost together. Figures in us (CPU time) per call and per 10 ms frame.

    python bench/tick_profile.py [--reps 7]
"""

from __future__ import annotations

import one_core  # noqa: F401  (first: numeric libraries single-threaded)

import argparse
import time

import numpy as np
from numba import njit

from flightstack import scheduler
from flightstack.controller import FlightController
from flightstack.frame import loadcell_round, outer_stage, thrust_tick
from flightstack.params.defs import make_param_table
from flightstack.types import PositionSetpoint
from sitl import world as W
from sitl.environment.fan import S_LEVEL, fan_compose, fan_disc_shape, fan_step
from sitl.environment.plate import plate_cover, plate_step
from sitl.environment.wind import wind_gusty, wind_step, wind_velocity
from sitl.lockstep import Lockstep
from sitl.fastmath import FASTMATH
from sitl.physics import layout as L
from sitl.physics.dynamics import derivative, ground_contact, hold_inputs, lane_force, midpoint_step, rotors_aero
from sitl.physics.motor import bus_voltage, motor_current, rotor_accel
from sitl.physics.plant import plant_outputs, plant_tick
from sitl.physics.quaternion import rotate_inverse
from sitl.physics.rotor import fluctuation_step
from sitl.sensors.clock import H_NEXT
from sitl.sensors.imu import imu_sample
from sitl.sensors.loadcell import loadcell_convert
from sitl.sensors.loadcell import loadcell_update as cell_update
from sitl.sensors.mocap import mocap_sample
from sitl.sensors.power import power_sample

N = 2000  # calls per timed run (2 s of ticks)


@njit(cache=True)
def p_tick(k, thr, t0, n, out):
    for j in range(n):
        W.world_tick(k, thr, t0 + j * 1000, out)


@njit(cache=True)
def p_environment(k, thr, t0, n, out):
    """fan_step, plate, wind, the held disc averages, cover: world_tick's first half."""
    x, p, a = k.x, k.p, k.a
    ex, ey = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    for j in range(n):
        t = t0 + j * 1000
        fan_step(k.fan_s, k.fan_p, k.fan_n, t, p[L.P_DT])
        plate_step(k.plate_s, k.plate_p, t)
        if wind_gusty(k.wind_c):
            wind_step(k.wind_s, k.wind_c, k.wind_n)
        wind_velocity(k.wind_s, k.wind_c, k.wind_air)
        if (t // 1000) % W.FAN_DISC_TICKS == 0:
            for i in range(a.shape[0]):
                hub = (a[i, L.A_HUB], a[i, L.A_HUB + 1], a[i, L.A_HUB + 2])
                u, s = fan_disc_shape(k.fan_s, k.fan_p, hub, ex, ey, p[L.P_RADIUS])
                k.fan_shape[i], k.fan_shape[L.MAX_ROTORS + 1 + i] = u, s
        for i in range(a.shape[0]):
            hub = (a[i, L.A_HUB], a[i, L.A_HUB + 1], a[i, L.A_HUB + 2])
            lv = k.fan_s[S_LEVEL]
            fan_compose(k.fan_s, lv * k.fan_shape[i], lv * k.fan_shape[L.MAX_ROTORS + 1 + i], k.fan_air)
            a[i, L.A_COVER] = plate_cover(k.plate_s, k.plate_p, hub, p[L.P_RADIUS])
        x[0] += 1e-9  # keep LLVM from hoisting the loop body


@njit(cache=True)
def p_disc(k, thr, t0, n, out):
    """The fan's 7-point disc average for every rotor (what every tick would cost unheld)."""
    p, a = k.p, k.a
    ex, ey = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    for j in range(n):
        for i in range(a.shape[0]):
            a[i, L.A_HUB] += 1e-9
            a[i, L.A_AIR], a[i, L.A_AIR + 1] = fan_disc_shape(k.fan_s, k.fan_p, (a[i, L.A_HUB], a[i, L.A_HUB + 1], a[i, L.A_HUB + 2]), ex, ey, p[L.P_RADIUS])


@njit(cache=True)
def p_plant(k, thr, t0, n, out):
    for j in range(n):
        plant_tick(k.x, thr, k.p, k.g, k.a, k.b, k.work, k.vrs_noise, j % 1000)


@njit(cache=True)
def p_midpoint(k, thr, t0, n, out):
    for j in range(n):
        midpoint_step(k.x, thr, k.p, k.g, k.a, k.work)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)  # (the world's flags: derivative is inlined here)
def p_derivative(k, thr, t0, n, out):
    x, dx = k.x, k.work[1]
    for j in range(n):
        x[L.X_VEL] += 1e-9
        derivative(x, thr, k.p, k.g, k.a, dx, k.work)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def p_aero(k, thr, t0, n, out):
    """rotors_aero (thrust with descent/VRS shape, translational lift, H-force, hub moment, torque), all rotors."""
    x, p, g, a, w = k.x, k.p, k.g, k.a, k.work
    s = 0.0
    for j in range(n):
        x[L.X_VEL] += 1e-9
        bvx, bvy, bvz = rotate_inverse(x, L.X_Q, x[L.X_VEL], x[L.X_VEL + 1], x[L.X_VEL + 2])
        rotors_aero(x, p, g, a, bvx, bvy, bvz, w)
        for i in range(g.shape[0]):
            r = lane_force(g, w, i)
            s += r[0] + r[3] + w[L.W_ROT, L.R_Q * L.MAX_ROTORS + i]
    out[0] = s


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def p_motor(k, thr, t0, n, out):
    """Motor electrics: bus voltage, current, rotor acceleration x n_rotors."""
    x, p, g, a = k.x, k.p, k.g, k.a
    s = 0.0
    for j in range(n):
        x[L.X_OMEGA] += 1e-9
        vbus = bus_voltage(p, thr, x, g.shape[0])
        for i in range(g.shape[0]):
            s += motor_current(p, thr[i] * vbus, x[L.X_OMEGA + i]) + rotor_accel(p, thr[i] * vbus, x[L.X_OMEGA + i], a[i, L.A_TORQUE])
    out[0] = s


@njit(cache=True)
def p_fluct(k, thr, t0, n, out):
    x, p, a, vn = k.x, k.p, k.a, k.vrs_noise
    for j in range(n):
        for i in range(a.shape[0]):
            fluctuation_step(p, x[L.X_OMEGA + i], a, i, vn[j % 1000, i], p[L.P_DT])


@njit(cache=True)
def p_hold(k, thr, t0, n, out):
    """hold_inputs: body-frame air and the covered ground-effect ratio per rotor."""
    x = k.x
    for j in range(n):
        x[L.X_POS + 2] += 1e-9
        hold_inputs(x, k.p, k.g, k.a)


@njit(cache=True)
def p_outputs(k, thr, t0, n, out):
    x = k.x
    for j in range(n):
        x[L.X_VEL] += 1e-9
        plant_outputs(x, thr, k.p, k.g, k.a, k.b, k.work, k.p[L.P_DT])
        ground_contact(x, k.p, k.a, 4)


@njit(cache=True)
def p_loadcells(k, thr, t0, n, out):
    x, a, lc_s, lc_p = k.x, k.a, k.lc_s, k.lc_p
    for j in range(n):
        for i in range(a.shape[0]):
            cell_update(lc_s, lc_p, i, a[i, L.A_THRUST], a[i, L.A_FAXIAL], x[L.X_OMEGA + i], 0.001)
        if t0 + j * 1000 >= lc_s[H_NEXT]:
            loadcell_convert(lc_s, lc_p, k.lc_n, k.lc_r, t0 + j * 1000, out)
        lc_s[0] = 0.0  # noise cursor: stay inside the block


@njit(cache=True)
def p_imu_mocap_power(k, thr, t0, n, out):
    """The samplers as world_tick calls them: only when due."""
    x, b = k.x, k.b
    for j in range(n):
        t = t0 + j * 1000
        q = (x[L.X_Q], x[L.X_Q + 1], x[L.X_Q + 2], x[L.X_Q + 3])
        if t >= k.imu_s[H_NEXT]:
            imu_sample(k.imu_s, k.imu_p, k.imu_n, k.imu_r, t, q, (x[L.X_RATE], x[L.X_RATE + 1], x[L.X_RATE + 2]),
                       (b[L.B_ACC], b[L.B_ACC + 1], b[L.B_ACC + 2]))  # fmt: skip
        if t >= k.moc_s[H_NEXT]:
            mocap_sample(k.moc_s, k.moc_p, k.moc_n, k.moc_r, t, (x[L.X_POS], x[L.X_POS + 1], x[L.X_POS + 2]), q)
        if t >= k.pow_s[H_NEXT]:
            power_sample(k.pow_s, k.pow_p, k.pow_n, k.pow_r, t, b[L.B_VOLT], b[L.B_CURR])
        k.imu_s[0] = 0.0
        k.moc_s[0] = 0.0
        k.pow_s[0] = 0.0


@njit(cache=True)
def p_controller(f, t0, n):
    """A frame's controller work without the world (flightstack/frame.py's stages, as run_frame
    calls them): the outer stage, 5 thrust ticks, 3.2 load-cell rounds, on the held round."""
    for j in range(n):
        t = t0 + j * 10_000
        outer_stage(f, t, 0.01)
        for k in range(10):
            if k % 2 == 0:
                thrust_tick(f, t + k * 1000, 0.002)
            if (k * 16) % 50 < 16:  # 320 of every 1000 ticks
                loadcell_round(f, t + k * 1000 + 1000, 320.0)


@njit(cache=True)
def nop_frame(k, f, t0_us, intake):
    f.counts[0] += 0


@njit(cache=True)
def nop_deliver(k, f, now_us):
    return True


def scene():
    params = make_param_table("quad")
    world = W.World("quad", seed=1)
    fc = FlightController("quad", params)
    r = Lockstep(world, fc)
    fc.set_position_setpoint(PositionSetpoint(0, (0.0, 0.0, -1.0)))
    fc.set_armed(True)
    r.run_until(1_000_000)
    world.set_fan_placement("below-quad")
    world.set_fan_throttle(100.0)
    r.run_until(4_000_000)
    return r


def best(fn, reps, restore):
    t = []
    for _ in range(reps):
        restore()
        c = time.process_time()
        fn()
        t.append(time.process_time() - c)
    return min(t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=7)
    a = ap.parse_args()
    r = scene()
    w, fc = r.world, r.fc
    k = w.kernel
    karrays = list(w.kernel_arrays.values())
    saved = [x.copy() for x in karrays]
    f = fc.fast
    fsaved = [x.copy() for x in f]

    def restore():
        for dst, src in zip(karrays, saved):
            np.copyto(dst, src)
        for dst, src in zip(f, fsaved):
            np.copyto(dst, src)

    thr = f.throttle.copy()
    out = np.zeros(4)
    t0 = w.t_us
    rows = []
    parts = [
        ("world tick (all of it)", p_tick, 10),
        ("  environment: fan, plate, wind, held disc avgs, cover", p_environment, 10),
        ("    (fan 7-point disc average x4, if every tick)", p_disc, 10),
        ("  plant tick (fluct, hold, midpoint, contact, outputs)", p_plant, 10),
        ("    midpoint step (2 derivatives)", p_midpoint, 10),
        ("      derivative (one)", p_derivative, 20),
        ("        rotor aero x4 (rotors_aero)", p_aero, 30),
        ("        motor electrics x4", p_motor, 30),
        ("    band-pass fluctuation x4", p_fluct, 10),
        ("    hold inputs (air body, ground effect) x4", p_hold, 20),
        ("    outputs + contact", p_outputs, 10),
        ("  load cells: analog x4 + ADC", p_loadcells, 10),
        ("  IMU + mocap + power (when due)", p_imu_mocap_power, 10),
    ]
    for name, fn, per_frame in parts:
        fn(k, thr, t0, 10, out)  # compile / load
        s = best(lambda: fn(k, thr, t0, N, out), a.reps, restore)
        rows.append((name, s / N * 1e6, s / N * 1e6 * per_frame))
    p_controller(fc.frame, t0, 2)
    s = best(lambda: p_controller(fc.frame, t0, N), a.reps, restore)
    rows.append(("controller: sum check, outer, thrust loops, filters, detector", s / N * 1e6, s / N * 1e6))

    restore()
    frame = fc.frame
    fargs = (k, frame, t0, True)
    dargs = (k, frame, t0)
    calls = 20000

    def repeat(fn, args):
        for _ in range(calls):
            fn(*args)

    for what, fn, args in (("run_frame(kernel, frame, t, intake)", nop_frame, fargs),
                           ("deliver(...) (only with a supervisor)", nop_deliver, dargs)):  # fmt: skip
        fn(*args)  # compile / load
        s = best(lambda: repeat(fn, args), a.reps, lambda: None) / calls
        rows.append((f"dispatch + unboxing: {what}", s * 1e6, s * 1e6))

    restore()
    frames = 3000
    s = best(lambda: [r.step_frame() for _ in range(frames)], a.reps, lambda: None) / frames
    rows.append(("Lockstep.step_frame (everything)", s * 1e6, s * 1e6))
    print(f"{'part':56s} {'us/call':>8s} {'us/frame':>9s}")
    for name, per_call, per_frame in rows:
        print(f"{name:56s} {per_call:8.3f} {per_frame:9.2f}")


if __name__ == "__main__":
    main()

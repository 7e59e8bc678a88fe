"""Equations of motion of the whole plant (body or beam + rotor speeds) and its midpoint (RK2) step.

Free body (6-DOF): m vdot = m g e_z + R F_b - c_d (v - v_air);  q' = q (x) (0, Omega) / 2;
I Omega' = M_b - Omega x (I Omega + sum h_i) - gamma r e_z, h_i the rotor's angular momentum (gyroscopic
term), gamma the airframe's rotational drag about body z (the torque that balances a spinning
vehicle's net rotor reaction; roll/pitch rotation is damped by the rotors' axial inflow already).
Each rotor reacts on the airframe with its motor torque lambda I about its axis (drag torque plus
the rotor's spin-up), counter-clockwise rotors (seen from above) yawing the body clockwise (+z FRD).

See-saw (1-DOF about body y, pivot fixed): Iyy theta'' = sum of rotor moments + gravity
(-g (Mx cos theta + Mz sin theta), Mx = sum m x, Mz = sum m z in body FRD from the pivot)
- viscous - Coulomb (smoothed sign, tanh) + deflection stops (stiff spring-dampers that only push).
Lock-level mode holds the beam at 0 (the paper's open-loop thrust measurements).

Ground contact (free body, a constraint applied after each step): the ground plane is z = 0 and the
landing gear holds the CoG P_CONTACT_H above it. Below that height the body is put back on the
ground with no downward velocity (no bounce, no sinking), held level (yaw kept) while its weight
exceeds the thrust, and its horizontal speed is reduced by Coulomb friction mu N / m.
"""

from __future__ import annotations

import math

from numba import njit

from sitl.borrowed import NO_NRT
from sitl.fastmath import FASTMATH
from sitl.physics.layout import (
    A_AIR,
    A_AIRB,
    A_COVER,
    A_FLUCT,
    A_GE,
    A_PLATE,
    A_SURF,
    A_THRUST,
    G_EFF,
    G_SPIN,
    G_X,
    MAX_ROTORS,
    NX,
    P_CONTACT_H,
    P_COULOMB,
    P_COULOMB_W,
    P_DRAG,
    P_DT,
    P_GRAV,
    P_IR,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_LAMBDA,
    P_LOCK,
    P_MASS,
    P_MU,
    P_RIG,
    P_STATIC_MX,
    P_STATIC_MZ,
    P_STOP,
    P_STOP_C,
    P_STOP_K,
    P_VISC,
    P_YAW_DRAG,
    R_CLIMB,
    R_DIR,
    R_DROP,
    R_EFF,
    R_FLUCT,
    R_GE,
    R_HUB,
    R_MEAN,
    R_OMEGA,
    R_Q,
    R_RMS,
    R_SPEED,
    R_T,
    R_TILT,
    R_UX,
    R_XD,
    W_DX,
    W_ROT,
    W_XM,
    X_OMEGA,
    X_POS,
    X_Q,
    X_RATE,
    X_VEL,
)
from sitl.physics.motor import bus_voltage, motor_current, rotor_accel
from sitl.physics.quaternion import normalise, rotate, rotate_inverse
from sitl.physics.rotor import covered_ground_effect, mean_ratio, rms_ratio, rotor_aero, rotor_inflow_state, rotor_loads


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def rotor_inflow(x, g, a, i, bvx, bvy, bvz):
    """Rotor i's speed (rad/s), the hub's axial climb speed and in-plane velocity through the air
    (m/s, body) at state x, (bvx, bvy, bvz) the body velocity in body axes, with the air velocity
    held in aux (hold_inputs): (omega, climb, ux, uy)."""
    rx, ry, rz = g[i, G_X], g[i, G_X + 1], g[i, G_X + 2]
    px, py, pz = x[X_RATE], x[X_RATE + 1], x[X_RATE + 2]
    vx = bvx + py * rz - pz * ry  # hub velocity, body: v + Omega x r
    vy = bvy + pz * rx - px * rz
    vz = bvz + px * ry - py * rx
    wx, wy, wz = a[i, A_AIRB], a[i, A_AIRB + 1], a[i, A_AIRB + 2]
    return x[X_OMEGA + i], wz - vz, vx - wx, vy - wy  # climb relative to the air along the rotor axis


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def rotor_force(g, i, t, tilt, ux, uy, hub):
    """Force (N) and moment (N m, about the body origin, without the motor reaction) in body FRD of
    rotor i with thrust t, tilt `tilt` away from the relative wind's in-plane direction (ux, uy)
    and hub moment `hub` (rotor.rotor_aero)."""
    rx, ry, rz = g[i, G_X], g[i, G_X + 1], g[i, G_X + 2]
    s, c = tilt, 1.0 - 0.5 * tilt * tilt  # small-angle tilt (tilt <= P_FLAP_MAX)
    fx, fy, fz = -t * s * ux, -t * s * uy, -t * c  # thrust tilted away from the relative wind: H-force
    mx = ry * fz - rz * fy - hub * uy  # hub moment about (u x up) = (-uy, ux, 0): nose-up into a headwind
    my = rz * fx - rx * fz + hub * ux
    mz = rx * fy - ry * fx
    return fx, fy, fz, mx, my, mz


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def rotor_wrench(x, p, g, a, i, bvx, bvy, bvz):
    """Rotor i's aerodynamics at state x alone (the tick takes all rotors at once: rotors_aero),
    (bvx, bvy, bvz) the body velocity in body axes, with the air velocity and ground effect held in
    aux (hold_inputs).

    Returns (thrust, fx, fy, fz, mx, my, mz, climb, x, q): force (N) and moment (N m, about the
    body origin, without the motor reaction) in body FRD, the hub's axial climb speed through the
    air (m/s), the descent ratio x = V_d / v_h (rotor.descent_ratio) and the aerodynamic drag
    torque about the rotor axis (N m, rotor.aero_torque; a chipped propeller's, G_EFF, kept the
    intact one's).
    """
    omega, climb, ux, uy = rotor_inflow(x, g, a, i, bvx, bvy, bvz)
    t, q, xd, tilt, dx, dy, hub = rotor_aero(p, omega, climb, ux, uy, a[i, A_FLUCT], a[i, A_GE], g[i, G_EFF])
    fx, fy, fz, mx, my, mz = rotor_force(g, i, t, tilt, dx, dy, hub)
    return t, fx, fy, fz, mx, my, mz, climb, xd, q


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, **NO_NRT)
def rotors_aero(x, p, g, a, bvx, bvy, bvz, w):
    """Every rotor's rotor.rotor_aero at state x into the lanes of w[W_ROT] (layout: quantity R of
    rotor i at R * MAX_ROTORS + i), as rotor_wrench for each rotor.

    Four loops over the rotors: the first gathers each rotor's inflow (strided reads of aux and
    geometry); the second (rotor_inflow_state) and the fourth (rotor_loads) read and write lanes
    only, and are branch-free, so LLVM's loop vectorizer issues their square roots and divisions
    as vector instructions (all four rotors in one vsqrtpd/vdivpd on AVX2) instead of one
    dependency chain of ~4 square roots and ~8 divisions per rotor after the other; the third is
    the descent curves' knot search (rotor.descent_curve), a load at a computed index that would
    keep a loop scalar. Compiled once and called, not inlined: three inlined copies a tick (each
    with its loops' scalar remainders) cost ~16 s more of the world's cold compile (46 against 30 s
    of CPU). Every callee of the two vector loops is inlined at numba's IR level and picks by
    selects with its operands loaded before (a call, numba's `max`/`min` among them, or a load
    only in a branch keeps a loop scalar: LLVM's remarks, -pass-remarks-missed=loop-vectorize)."""
    n = g.shape[0]
    m = MAX_ROTORS
    for i in range(n):
        omega, climb, ux, uy = rotor_inflow(x, g, a, i, bvx, bvy, bvz)
        w[W_ROT, R_OMEGA * m + i] = omega
        w[W_ROT, R_CLIMB * m + i] = climb
        w[W_ROT, R_UX * m + i] = ux
        w[W_ROT, (R_UX + 1) * m + i] = uy
        w[W_ROT, R_FLUCT * m + i] = a[i, A_FLUCT]
        w[W_ROT, R_GE * m + i] = a[i, A_GE]
        w[W_ROT, R_EFF * m + i] = g[i, G_EFF]
    for i in range(n):
        speed, xd, drop = rotor_inflow_state(
            p, w[W_ROT, R_OMEGA * m + i], w[W_ROT, R_CLIMB * m + i], w[W_ROT, R_UX * m + i], w[W_ROT, (R_UX + 1) * m + i]
        )
        w[W_ROT, R_SPEED * m + i] = speed
        w[W_ROT, R_XD * m + i] = xd
        w[W_ROT, R_DROP * m + i] = drop
    for i in range(n):
        xd = w[W_ROT, R_XD * m + i]
        w[W_ROT, R_MEAN * m + i] = mean_ratio(p, xd)
        w[W_ROT, R_RMS * m + i] = rms_ratio(p, xd)
    for i in range(n):
        t, q, tilt, dx, dy, hub = rotor_loads(
            p, w[W_ROT, R_OMEGA * m + i], w[W_ROT, R_CLIMB * m + i], w[W_ROT, R_UX * m + i],
            w[W_ROT, (R_UX + 1) * m + i], w[W_ROT, R_SPEED * m + i], w[W_ROT, R_DROP * m + i],
            w[W_ROT, R_MEAN * m + i], w[W_ROT, R_RMS * m + i], w[W_ROT, R_FLUCT * m + i],
            w[W_ROT, R_GE * m + i], w[W_ROT, R_EFF * m + i],
        )
        w[W_ROT, R_T * m + i] = t
        w[W_ROT, R_Q * m + i] = q
        w[W_ROT, R_TILT * m + i] = tilt
        w[W_ROT, R_DIR * m + i] = dx
        w[W_ROT, (R_DIR + 1) * m + i] = dy
        w[W_ROT, R_HUB * m + i] = hub


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def lane_force(g, w, i):
    """rotor_force of rotor i from its lanes in w[W_ROT] (rotors_aero)."""
    m = MAX_ROTORS
    return rotor_force(g, i, w[W_ROT, R_T * m + i], w[W_ROT, R_TILT * m + i], w[W_ROT, R_DIR * m + i],
                       w[W_ROT, (R_DIR + 1) * m + i], w[W_ROT, R_HUB * m + i])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, **NO_NRT)
def hold_inputs(x, p, g, a):
    """Per-rotor inputs held over a tick, from state x: disc air velocity in body axes, ground effect."""
    for i in range(g.shape[0]):
        a[i, A_AIRB], a[i, A_AIRB + 1], a[i, A_AIRB + 2] = rotate_inverse(
            x, X_Q, a[i, A_AIR], a[i, A_AIR + 1], a[i, A_AIR + 2]
        )
        hub_z = x[X_POS + 2] + rotate(x, X_Q, g[i, G_X], g[i, G_X + 1], g[i, G_X + 2])[2]
        a[i, A_GE] = covered_ground_effect(p, a[i, A_COVER], a[i, A_PLATE] - hub_z, a[i, A_SURF] - hub_z)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def beam_pitch(x):
    """Rig beam angle (rad, +x end up) from the pure-pitch quaternion."""
    return 2.0 * math.atan2(x[X_Q + 2], x[X_Q])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def beam_torque(p, theta, rate):
    """Gravity, pivot friction and deflection-stop moments on the beam (N m, about body y)."""
    tau = -p[P_GRAV] * (p[P_STATIC_MX] * math.cos(theta) + p[P_STATIC_MZ] * math.sin(theta))
    tau -= p[P_VISC] * rate + p[P_COULOMB] * math.tanh(rate / p[P_COULOMB_W])
    over = theta - p[P_STOP]
    if over > 0.0:
        tau += min(0.0, -p[P_STOP_K] * over - p[P_STOP_C] * rate)
    under = -p[P_STOP] - theta
    if under > 0.0:
        tau += max(0.0, p[P_STOP_K] * under - p[P_STOP_C] * rate)
    return tau


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def derivative(x, throttle, p, g, a, dx, w):
    """dx/dt of the plant at state x (in place into dx) for ESC throttles throttle[:n]; w the
    work array (its row W_ROT: the rotors' lanes, rotors_aero)."""
    n = g.shape[0]
    vbus = bus_voltage(p, throttle, x, n)
    fx = fy = fz = mx = my = mz = 0.0
    hz = 0.0  # rotors' angular momentum along body z
    bvx, bvy, bvz = rotate_inverse(x, X_Q, x[X_VEL], x[X_VEL + 1], x[X_VEL + 2])
    rotors_aero(x, p, g, a, bvx, bvy, bvz, w)
    for i in range(n):
        rfx, rfy, rfz, rmx, rmy, rmz = lane_force(g, w, i)
        drag = w[W_ROT, R_Q * MAX_ROTORS + i]
        fx += rfx
        fy += rfy
        fz += rfz
        mx += rmx
        my += rmy
        volts = throttle[i] * vbus
        omega = x[X_OMEGA + i]
        spin = g[i, G_SPIN]
        mz += rmz + spin * p[P_LAMBDA] * motor_current(p, volts, omega)
        hz -= spin * p[P_IR] * omega  # counter-clockwise from above spins about -z (FRD)
        dx[X_OMEGA + i] = rotor_accel(p, volts, omega, drag)
    for i in range(n, MAX_ROTORS):
        dx[X_OMEGA + i] = 0.0
    for k in range(6):
        dx[X_POS + k] = 0.0
    wp, wq, wr = x[X_RATE], x[X_RATE + 1], x[X_RATE + 2]
    if p[P_RIG] > 0.0:
        wp = wr = 0.0
        dx[X_RATE] = dx[X_RATE + 2] = 0.0
        if p[P_LOCK] > 0.0:
            wq = 0.0
            dx[X_RATE + 1] = 0.0
        else:
            dx[X_RATE + 1] = (my + beam_torque(p, beam_pitch(x), wq)) / p[P_IYY]
    else:
        m = p[P_MASS]
        ax, ay, az = rotate(x, X_Q, fx, fy, fz)
        air_x = air_y = air_z = 0.0  # the rotors' mean air: summed, then one division per axis
        for i in range(n):  # (not one per rotor; the same bits for n = 1, 2, 4, powers of 2)
            air_x += a[i, A_AIR]
            air_y += a[i, A_AIR + 1]
            air_z += a[i, A_AIR + 2]
        air_x /= n
        air_y /= n
        air_z /= n
        for k in range(3):
            dx[X_POS + k] = x[X_VEL + k]
        dx[X_VEL] = (ax - p[P_DRAG] * (x[X_VEL] - air_x)) / m
        dx[X_VEL + 1] = (ay - p[P_DRAG] * (x[X_VEL + 1] - air_y)) / m
        dx[X_VEL + 2] = p[P_GRAV] + (az - p[P_DRAG] * (x[X_VEL + 2] - air_z)) / m
        ixx, iyy, izz = p[P_IXX], p[P_IYY], p[P_IZZ]
        lx, ly, lz = ixx * wp, iyy * wq, izz * wr + hz  # total angular momentum, body
        dx[X_RATE] = (mx - (wq * lz - wr * ly)) / ixx
        dx[X_RATE + 1] = (my - (wr * lx - wp * lz)) / iyy
        dx[X_RATE + 2] = (mz - p[P_YAW_DRAG] * wr - (wp * ly - wq * lx)) / izz  # rotational drag opposes the spin
    qw, qx, qy, qz = x[X_Q], x[X_Q + 1], x[X_Q + 2], x[X_Q + 3]
    dx[X_Q] = 0.5 * (-qx * wp - qy * wq - qz * wr)
    dx[X_Q + 1] = 0.5 * (qw * wp + qy * wr - qz * wq)
    dx[X_Q + 2] = 0.5 * (qw * wq + qz * wp - qx * wr)
    dx[X_Q + 3] = 0.5 * (qw * wr + qx * wq - qy * wp)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def midpoint_step(x, throttle, p, g, a, work):
    """Advance x (in place) by one tick P_DT with the explicit midpoint rule (second-order
    Runge-Kutta, two derivative evaluations); work is float64[NW, NWC] scratch (layout).

    Why second order: the environment and fluctuation inputs are held over the tick (a first-order
    sample-and-hold), so a fourth-order step bought no accuracy the inputs carry: with them held, the
    midpoint rule's distance from the 0.05 ms solution is within 25 % of classic RK4's in the body
    state (tests/sitl/test_integrator.py, docs/architecture.md "Numerics").
    """
    h = p[P_DT]
    dx, xm = work[W_DX], work[W_XM]
    derivative(x, throttle, p, g, a, dx, work)
    for j in range(NX):
        xm[j] = x[j] + 0.5 * h * dx[j]
    derivative(xm, throttle, p, g, a, dx, work)
    for j in range(NX):
        x[j] += h * dx[j]
    normalise(x, X_Q)
    for i in range(g.shape[0]):
        x[X_OMEGA + i] = max(x[X_OMEGA + i], 0.0)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, **NO_NRT)
def at_the_ground(x, p):
    """True when the free body's CoG is at or below its landed height (ground_contact has work)."""
    return p[P_RIG] <= 0.0 and x[X_POS + 2] >= -p[P_CONTACT_H]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, **NO_NRT)
def ground_contact(x, p, a, n):
    """Constraint contact with the ground plane z = 0 (free body only); returns True when resting."""
    if not at_the_ground(x, p):
        return False
    floor = -p[P_CONTACT_H]
    x[X_POS + 2] = floor
    x[X_VEL + 2] = min(x[X_VEL + 2], 0.0)
    lift = 0.0
    for i in range(n):
        lift += a[i, A_THRUST]
    m = p[P_MASS]
    normal = m * p[P_GRAV] - lift
    if normal <= 0.0:
        return False
    # level on the gear, yaw kept
    qw, qx, qy, qz = x[X_Q], x[X_Q + 1], x[X_Q + 2], x[X_Q + 3]
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    x[X_Q], x[X_Q + 1], x[X_Q + 2], x[X_Q + 3] = math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)
    for k in range(3):
        x[X_RATE + k] = 0.0
    speed = math.hypot(x[X_VEL], x[X_VEL + 1])
    if speed > 0.0:
        keep = max(0.0, speed - p[P_MU] * normal / m * p[P_DT]) / speed
        x[X_VEL] *= keep
        x[X_VEL + 1] *= keep
    return True

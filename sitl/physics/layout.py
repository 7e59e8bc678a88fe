"""Index layout of the physics arrays (module constants: numba folds them into the compiled code).

state  x[NX]        one layout for every vehicle; a rig uses the same quaternion and rates, with the
                    pivot fixed and only the body-y rate (beam pitch) free.
params p[NP]        vehicle, motor, battery and rotor constants.
rotors g[n, NG]     per-rotor geometry: hub position in body FRD from the CoG (quad) or the pivot
                    (rig), and spin direction.
aux    a[n, NA]     per-rotor inputs from the environment (local air velocity, surface below) and
                    outputs of the last tick (thrust, current, hub position, ...).
bus    b[NB]        battery bus and vehicle-level outputs of the last tick.
work   w[NW, NWC]   scratch of a tick: the midpoint step's derivative and midpoint state, and the
                    rotors' aerodynamics rotor-major (one row, lane i of quantity R at R * MAX_ROTORS
                    + i) so that one loop over the rotors compiles to vector instructions.
"""

MAX_ROTORS = 4

# state
X_POS = 0  # position NED (3), m: CoG (quad) or pivot (rig)
X_VEL = 3  # velocity NED (3), m/s
X_Q = 6  # attitude quaternion w, x, y, z body FRD -> NED (4)
X_RATE = 10  # body rates p, q, r (3), rad/s
X_OMEGA = 13  # rotor speeds (MAX_ROTORS), rad/s, >= 0 (spin sense is in the geometry)
NX = X_OMEGA + MAX_ROTORS

# params
P_RIG = 0  # 0: free 6-DOF body, 1: 1-DOF see-saw about body y
P_LOCK = 1  # rig held level (1) or free (0)
P_MASS = 2  # kg (quad)
P_IXX = 3  # kg m^2; for a rig P_IYY is the beam inertia about the pivot
P_IYY = 4
P_IZZ = 5
P_DRAG = 6  # linear body drag, N/(m/s)
P_CONTACT_H = 7  # CoG height above the ground when landed, m
P_MU = 8  # ground friction coefficient
P_GRAV = 9  # m/s^2
P_STATIC_MX = 10  # rig: sum m_i x_i about the pivot, kg m
P_STATIC_MZ = 11  # rig: sum m_i z_i (z down, below the pivot positive), kg m
P_VISC = 12  # rig pivot viscous friction, N m s/rad
P_COULOMB = 13  # rig pivot Coulomb friction, N m
P_COULOMB_W = 14  # rate scale of the smoothed Coulomb sign, rad/s
P_STOP = 15  # deflection stop angle, rad
P_STOP_K = 16  # stop stiffness, N m/rad
P_STOP_C = 17  # stop damping, N m s/rad
P_LAMBDA = 18  # motor flux linkage, V s/rad
P_RES = 19  # motor resistance, ohm
P_IR = 20  # rotor + motor bell inertia, kg m^2
P_EMF = 21  # battery open-circuit voltage, V
P_RINT = 22  # battery internal resistance, ohm
P_KT = 23  # N/(rad/s)^2
P_KQ = 24  # N m/(rad/s)^2
P_KC = 25  # inflow damping, N/((rad/s)(m/s))
P_RADIUS = 26  # rotor radius, m
P_RHO = 27  # air density, kg/m^3
P_VRS = 28  # (4) the empirical descent induced-velocity curve's k1..k4 (rotor.induced_velocity)
P_INV_2RHOA = 38  # 1 / (2 rho A): v_h^2 per N of thrust (computed at load)
# (the descent curve's knots are in the block from P_DESC below)
P_GE_ZMIN = 32  # ground-effect clamp: smallest height / radius used
P_FLAP_A = 33  # thrust-vector tilt per advance ratio, rad
P_HUB_CM_LO = 34  # hub moment / (T R) measured at the low end of the advance-ratio range
P_FLAP_MAX = 35  # tilt limit, rad
P_DT = 36  # base tick, s
P_VH_GAIN = 37  # sqrt(kT / (2 rho pi R^2)): hover induced velocity per rad/s (computed at load)
P_FL_W0 = 39  # 2 pi St0 / R: fluctuation band centre (rad/s) per m/s of v_h (computed at load)
P_FL_ZETA = 40  # damping ratio of the band-pass whose half-power band is the measured one (computed)
P_HUB_MU_LO = 41  # advance ratio of the low end of the measured hub-moment range
P_HUB_MU_HI = 42  # advance ratio of its high end (the coefficient is held above it)
P_HUB_CM_HI = 43  # hub moment / (T R) measured at the high end
P_YAW_DRAG = 44  # quad: airframe rotational drag about body z, N m s/rad (torque -P_YAW_DRAG r)
# the measured axial-descent curves as knots of a monotone cubic (PCHIP; rotor.descent_curve): at
# P_DESC the mean T/T_h, at P_RMS its RMS, each as its N knot abscissae x = V_d / v_h, its N knot
# values and, per segment j, the cubic's coefficients c0..c3 in (x - x_j) (computed at load,
# sitl.physics.vehicle): curve_size(N) numbers
N_DESC = 10
N_RMS = 3


def curve_size(n):
    return 2 * n + 4 * (n - 1)


P_DESC = 45
P_RMS = P_DESC + curve_size(N_DESC)
NP = P_RMS + curve_size(N_RMS)

# rotor geometry
G_X = 0  # hub position body FRD (3), m
G_SPIN = 3  # +1 counter-clockwise seen from above, -1 clockwise
G_EFF = 4  # share of its thrust the propeller makes (1 intact; below 1 chipped: SIM_MOTOR_EFF)
NG = 5

# aux: environment inputs (written by the World before each tick)
A_AIR = 0  # air velocity averaged over the rotor disc, NED (3), m/s
A_SURF = 3  # z (NED) of the floor below the hub (ground 0), m
# aux: outputs of the last tick (at the end-of-tick state)
A_THRUST = 4  # N, along the rotor axis, positive up
A_TORQUE = 5  # aerodynamic drag torque, N m (induced + climb + profile power over the speed)
A_CURRENT = 6  # motor current, A
A_CLIMB = 7  # axial climb speed of the hub through the air, m/s
A_DESC = 8  # descent ratio x = V_d / v_h at the current climb speed (0 in climb; rotor.descent_ratio)
A_HUB = 9  # hub position NED (3), m
A_FAXIAL = 12  # specific force along the rotor axis at the hub (at rest: +g), m/s^2
A_FLUCT = 13  # unit-variance thrust fluctuation (band-pass output)
# aux: inputs held over a tick, from the tick's start state (the attitude moves < 1 mrad per tick)
A_AIRB = 14  # disc air velocity in body FRD (3), m/s
A_GE = 17  # ground-effect thrust ratio
# aux: environment inputs (continued)
A_PLATE = 18  # z (NED) of the plate top below the hub (+inf: none), m
A_COVER = 19  # share 0..1 of the disc over the plate
# aux: state carried between ticks
A_VHUB = 20  # hub velocity NED at the end of the last tick (3), for the specific force, m/s
A_FL_V = 23  # band-pass fluctuation state: x'
A_FL_X = 24  # band-pass fluctuation state: x
NA = 25

# bus
B_VOLT = 0  # bus voltage, V
B_CURR = 1  # battery current, A
B_ACC = 2  # CoG/pivot specific force in body FRD (3), m/s^2 (for the IMU)
B_VPREV = 5  # velocity NED at the start of the tick (3)
B_CONTACT = 8  # 1 while resting on the ground
NB = 9

# work (scratch; sitl.physics.dynamics.rotors_aero): rows
W_DX = 0  # the midpoint step's derivative (NX)
W_XM = 1  # its midpoint state (NX)
W_ROT = 2  # the rotors' lanes: quantity R of rotor i at R * MAX_ROTORS + i
NW = 3
# lanes in row W_ROT: inputs of the rotor aerodynamics (rotor.rotor_aero) ...
R_OMEGA = 0  # rotor speed, rad/s
R_CLIMB = 1  # axial climb speed of the hub through the air, m/s
R_UX = 2  # in-plane hub velocity through the air, body x and y (2), m/s
R_FLUCT = 4  # unit-variance thrust fluctuation
R_GE = 5  # ground-effect ratio
R_EFF = 6  # propeller's share of its thrust (G_EFF)
# ... its intermediates (rotor.rotor_inflow_state, the descent curves) ...
R_SPEED = 7  # edgewise airspeed, m/s
R_XD = 8  # descent ratio
R_DROP = 9  # Glauert's inflow drop, m/s
R_MEAN = 10  # mean T/T_h at the descent ratio
R_RMS = 11  # sigma(T) / mean T at the descent ratio
# ... and its outputs (rotor.rotor_loads)
R_T = 12  # thrust, N
R_Q = 13  # aerodynamic drag torque, N m
R_TILT = 14  # thrust-vector tilt (flapping angle), rad
R_DIR = 15  # unit in-plane direction of the relative wind (2) (the velocity itself below 1e-9 m/s)
R_HUB = 17  # nose-up hub moment, N m
NR = 18
NWC = max(NX, NR * MAX_ROTORS)

"""Rotor aerodynamics: thrust with inflow damping, vortex ring state, ground effect, blade flapping.

Thrust (paper, eq. 4-6, after Pounds et al. 2010):  T = kT w^2 - kc w dv, with dv the hub's axial
climb speed relative to the local air (its own climb, the lever arm of the body rates, minus the
air's upward speed). Climbing through the air takes thrust away (inflow damping); air rising
through the disc is a descent relative to the air and adds thrust, as blade-element theory has it
(the blades' angle of attack rises). The paper's eq. 6 writes the gust as "+ v_w" without its sign
convention; reading v_w as the air's downward speed makes the two agree. The thrust the paper
loses in the fan's strongest flow is the vortex ring state's, below.

Translational lift: edgewise airspeed V lowers the induced velocity to Glauert's momentum-theory
v_i = v_h^2 / sqrt(V^2 + v_i^2) (Leishman 2006, sec. 2.14), so less air is drawn through the disc.
kc is the slope against free-stream axial speed, which momentum theory halves at the disc
(u = v_h + V_c / 2 for small climb V_c), so a change du of the disc's inflow is worth 2 kc w du:
dv = V_c - 2 (v_h - v_i).

Vortex ring state: the climb ratio x = V_c / v_h, with V_c the hub's axial climb speed relative to the
air and v_h = sqrt(kT w^2 / (2 rho A)) the momentum-theory hover induced velocity. In the turbulent /
VRS region -2 < x < 0 momentum theory has no solution; Leishman's empirical fit (Principles of
Helicopter Aerodynamics, 2nd ed. 2006, sec. 2.14) gives the induced velocity there,
v_i/v_h = kappa + k1 x + k2 x^2 + k3 x^3 + k4 x^4. Its rise above the chord joining its end points
(x = 0 and x = -2, where momentum theory takes over again) is the VRS shape s(x) in 0..1 (normalised
to its peak), zero outside the region. Thrust is scaled by (1 - loss s) and modulated by
(1 + fluct s n(t)), n a unit-variance low-pass process from pre-drawn normals.

Ground effect: Cheeseman & Bennett (1955) T_IGE/T_OGE = 1 / (1 - (R / 4z)^2), z the hub height above
the surface below it, clamped at z >= zmin R where the formula stops being valid.

Flapping (Pounds, Mahony & Corke 2010, "Modelling and control of a large quadrotor robot"; Mahony,
Kumar & Corke 2012): an in-plane airspeed v_ip tilts the disc away from the relative wind by
a1s = A mu, mu = |v_ip| / (w R); the thrust vector tilts with it (the H-force) and the hub passes
the moment T e a1s (equivalent hinge offset e), nose-up into a headwind.
"""

from __future__ import annotations

import math

from numba import njit

from sitl.physics.layout import (
    P_FLAP_A,
    P_FLAP_MAX,
    P_GE_ZMIN,
    P_KC,
    P_KT,
    P_RADIUS,
    P_VH_GAIN,
    P_VRS_FLUCT,
    P_VRS_LOSS,
    P_VRS_NORM,
)

# Leishman's fit (sec. 2.14): kappa, k1..k4, valid for -2 <= x <= 0
VRS_K = (1.15, -1.125, -1.372, -1.718, -0.655)


@njit(cache=True)
def leishman_induced(x):
    """Empirical v_i / v_h at climb ratio x (only meaningful for -2 <= x <= 0)."""
    return VRS_K[0] + x * (VRS_K[1] + x * (VRS_K[2] + x * (VRS_K[3] + x * VRS_K[4])))


@njit(cache=True)
def vrs_excess(x):
    """Rise of the empirical induced velocity above its end-point chord; 0 outside -2 < x < 0."""
    if x <= -2.0 or x >= 0.0:
        return 0.0
    v0 = leishman_induced(0.0)
    v2 = leishman_induced(-2.0)
    return leishman_induced(x) - (v0 + (v2 - v0) * (-x / 2.0))


@njit(cache=True)
def hover_induced(p, omega):
    """Momentum-theory hover induced velocity v_h = w sqrt(kT / (2 rho A)) (m/s) at speed omega."""
    return omega * p[P_VH_GAIN]


@njit(cache=True)
def translational_inflow_drop(p, omega, v_inplane):
    """v_h - v_i (m/s): how far edgewise airspeed `v_inplane` lowers the induced velocity (Glauert)."""
    vh = hover_induced(p, omega)
    v2 = v_inplane * v_inplane
    vh4 = vh * vh * vh * vh
    vi2 = 2.0 * vh4 / (v2 + math.sqrt(v2 * v2 + 4.0 * vh4)) if vh4 > 0.0 else 0.0  # stable root of v_i^4 + V^2 v_i^2 = v_h^4
    return vh - math.sqrt(vi2)


@njit(cache=True)
def vrs_shape(p, omega, climb):
    """VRS shape s in 0..1 at axial climb speed `climb` (m/s, relative to the air)."""
    vh = hover_induced(p, omega)
    if vh <= 1e-6:
        return 0.0
    return min(1.0, vrs_excess(climb / vh) * p[P_VRS_NORM])


@njit(cache=True)
def ground_effect(p, height):
    """Cheeseman-Bennett thrust ratio at hub height `height` (m) above the surface (1 if none below)."""
    if height <= 0.0:
        return 1.0
    z = max(height, p[P_GE_ZMIN] * p[P_RADIUS])
    k = p[P_RADIUS] / (4.0 * z)
    return 1.0 / (1.0 - k * k)


@njit(cache=True)
def thrust(p, omega, dv, shape, fluct, ge):
    """Rotor thrust (N, positive up along the rotor axis)."""
    t = p[P_KT] * omega * omega - p[P_KC] * omega * dv
    t *= (1.0 - p[P_VRS_LOSS] * shape) * (1.0 + p[P_VRS_FLUCT] * shape * fluct) * ge
    return max(t, 0.0)


@njit(cache=True)
def flapping_angle(p, omega, v_inplane):
    """Disc tilt a1s (rad) away from the relative wind for in-plane airspeed `v_inplane` (m/s)."""
    tip = max(omega * p[P_RADIUS], 1.0)
    return min(p[P_FLAP_A] * v_inplane / tip, p[P_FLAP_MAX])

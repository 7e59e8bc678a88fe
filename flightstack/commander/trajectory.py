"""The moving set-point ("carrot") that walks toward a goal at bounded speeds, so a far goal never
becomes a step input to the position loop."""

from __future__ import annotations

import math

from flightstack.types import Vec3


def step_toward(carrot: Vec3, goal: Vec3, dt: float, v_xy: float, v_up: float, v_dn: float) -> tuple[Vec3, Vec3]:
    """Advance `carrot` toward `goal` by one step of `dt` s; returns (new carrot, its velocity).

    Horizontal motion is limited to v_xy along the straight line; vertical to v_up (z decreasing,
    NED) or v_dn (z increasing). Both axes finish together only if their limits allow it.
    """
    dx, dy, dz = goal[0] - carrot[0], goal[1] - carrot[1], goal[2] - carrot[2]
    dist_xy = math.hypot(dx, dy)
    step_xy = min(dist_xy, v_xy * dt)
    scale = step_xy / dist_xy if dist_xy > 0.0 else 0.0
    vz_limit = v_up if dz < 0.0 else v_dn
    step_z = math.copysign(min(abs(dz), vz_limit * dt), dz)
    new = (carrot[0] + dx * scale, carrot[1] + dy * scale, carrot[2] + step_z)
    if dt <= 0.0:
        return new, (0.0, 0.0, 0.0)
    return new, ((new[0] - carrot[0]) / dt, (new[1] - carrot[1]) / dt, step_z / dt)


def distance(a: Vec3, b: Vec3) -> float:
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)

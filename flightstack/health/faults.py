"""The fault manager: every verdict a detector reaches maps to one action, here.

Rotor level (compiled, inside the frame, the instant a verdict latches in the load-cell detector's
row; flightstack/health/loadcell.py, motor.py and thrust_sum.py only judge):

    verdict                              action
    RANGE STUCK NOISE IMPLAUSIBLE        the rotor alone to the bypass (drop_to_bypass)
    STALE SUM
    MOTOR                                the rotor to the bypass and, on a quad, the failed-rotor law
                                         from the next outer step (outer.OUTER failed), whichever check (the
                                         fast motor check or the slow residual check) found it

Vehicle level (Python, once a frame: flightstack/health/supervisor.py and commander/failsafe.py
ask `vehicle_mode` for the mode to enter, so the table below is the only place it is chosen):

    kind      mode
    cell      none (announced; the vehicle flies on)
    motor     LAND (quad), none (rig)
    mocap     LAND if FS_EKF_ACTION == 1, else none (the mocap age check's verdict)
    battery   BATT_FS_LOW_ACT: 0 none, 1 LAND, 2 RTL
    link      FS_GCS_ENABLE: 5 LAND, 1-4 RTL
    fence     FENCE_ACTION: 0 none, 1 and 3 RTL, 2 and 5 LAND, 4 BRAKE

Verdicts latch. Nothing brings a rotor or a motor back except FLT_CLEAR=1 written while disarmed
(`clear`): a PARAM_SET repeating TFB_ENABLE=1, or a saved parameter file sent again, changes no
verdict. Armed, the FLT_CLEAR write is refused (PARAM_ERROR, the value echoed as 0, a STATUSTEXT).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flightstack.bundle import FRAME_JIT

from flightstack.commander.modes import Mode
from flightstack.control import outer as ol
from flightstack.health import loadcell as lc

KINDS = ("cell", "motor", "mocap", "battery", "link", "fence")
_FENCE = {1: Mode.RTL, 2: Mode.LAND, 3: Mode.RTL, 4: Mode.BRAKE, 5: Mode.LAND}
_BATTERY = {1: Mode.LAND, 2: Mode.RTL}


def vehicle_mode(kind: str, params, vehicle: str) -> Mode | None:
    """The mode a new verdict of `kind` (KINDS) asks for, from the parameters that choose it."""
    if kind == "cell":
        return None
    if kind == "motor":
        return Mode.LAND if vehicle == "quad" else None
    if kind == "mocap":
        return Mode.LAND if int(params["FS_EKF_ACTION"]) == 1 else None
    if kind == "battery":
        return _BATTERY.get(int(params["BATT_FS_LOW_ACT"]))
    if kind == "link":
        action = int(params["FS_GCS_ENABLE"])
        return None if action == 0 else (Mode.LAND if action == 5 else Mode.RTL)
    if kind == "fence":
        return _FENCE.get(int(params["FENCE_ACTION"]))
    raise ValueError(f"fault kind {kind!r}: expected one of {', '.join(KINDS)}")


def verdict_kind(code: int) -> str:
    """The vehicle-level kind of a load-cell detector verdict."""
    return "motor" if code == lc.MOTOR else "cell"


@njit(**FRAME_JIT)
def drop_to_bypass(st, enabled, i):
    """Rotor i to the bypass: from the static map at once, not through the handover offset a
    TFB_ENABLE switch keeps, since the loop's last output was computed from bad readings (a cell
    stuck at zero winds it to full throttle within the detection time)."""
    if enabled[i] > 0.5:
        enabled[i] = 0.0
        s = st[i]
        s.mode = 0.0
        s.offs = 0.0
        s.integ = 0.0


@njit(**FRAME_JIT)
def rotor_action(det, st, enabled, o, q, i):
    """The action of rotor i's latched verdict (det[i].fault; nothing while OK)."""
    code = det[i].fault
    if code == lc.OK:
        return
    drop_to_bypass(st, enabled, i)
    if code == lc.MOTOR and q[ol.Q_QUAD] > 0.5 and o.failed < 0.5:
        o.failed = i + 1.0
        o.fr_law.tau[:] = 0.0
        o.fr_law.u[:] = 0.0


def clear(det: np.ndarray, o) -> None:
    """FLT_CLEAR (disarmed only; the caller checks): forget every verdict and the failed motor."""
    for i in range(det.shape[0]):
        lc.reset(det, i)
    o["failed"] = 0.0
    o["mot_n"][:] = 0.0

"""The frame's compiled path sets its numba flags itself (flightstack/bundle.py FRAME_JIT): numba hands
a caller's unset `_nrt`, `forceinline`, `fastmath` and `error_model` down to its callees and its cache
index does not key on them, so a function on the path without them would compile as whichever caller
compiled it first (with reference counts, or force-inlined, or not)."""

from __future__ import annotations

import importlib

import pytest
from numba import config
from numba.core.registry import CPUDispatcher

# the frame's stages and every module they call into (flightstack/frame.py)
MODULES = (
    "flightstack.frame", "flightstack.control.attitude", "flightstack.control.biquad", "flightstack.control.butterworth",
    "flightstack.control.failed_rotor", "flightstack.control.fc_cascade", "flightstack.control.indi",
    "flightstack.control.mixer", "flightstack.control.modes", "flightstack.control.outer", "flightstack.control.pid",
    "flightstack.control.position", "flightstack.control.power_thrust", "flightstack.control.rotor_speed",
    "flightstack.control.thrust_loop", "flightstack.control.thrust_map", "flightstack.estimation.kalman",
    "flightstack.health.faults", "flightstack.health.loadcell", "flightstack.health.motor",
    "flightstack.health.thrust_sum",
)  # fmt: skip
# called from Python only, with reference counts: the bundle's constructor and its entry points
ENTRIES = {"_new_frame", "frame_arrays", "outer_stage", "thrust_tick", "loadcell_round"}


def _unflagged() -> list[str]:
    out = []
    for name in MODULES:
        for attr, obj in vars(importlib.import_module(name)).items():
            if not isinstance(obj, CPUDispatcher) or obj.py_func.__module__ != name or attr in ENTRIES:
                continue
            opts = obj.targetoptions
            if opts.get("inline") == "always":  # inlined at numba's IR level: compiled with its caller's flags
                continue
            if opts.get("_nrt", True) is not False or "forceinline" not in opts:
                out.append(f"{name}.{attr}")
    return out


@pytest.mark.skipif(config.DISABLE_JIT, reason="plain Python functions: no numba flags")
def test_every_compiled_function_on_the_frames_path_sets_its_flags():
    assert _unflagged() == []

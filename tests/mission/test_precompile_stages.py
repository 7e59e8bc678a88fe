"""mission.precompile's controller half (`_controller`: `_stages`, then `_intake`) compiles the
frame's three stages (flightstack/frame.py) once each, for the types run_frame calls them with
(frame_arrays' FrameArrays tuple of the bundle's arrays, an int64 time, a float64), and neither the
typed API's entries on the bundle (outer_stage, thrust_tick, loadcell_round), which no trial
calls, nor the SITL mocap input's intake (the join's stage). On the way the steps inlined no more
compile once: modes._axis_step for its three axes, failed_rotor._predicted for its six components
(an int64 index each, not a literal). Run in a child with a cold cache of its own."""

from __future__ import annotations

_PROBE = """
from numba import types
from flightstack import frame as fm
from flightstack.control import failed_rotor, modes
from mission import precompile
from sitl import lockstep
from sitl.mocap_accept import accept

precompile._controller()
arrays = fm.frame_arrays.overloads[(fm.FRAME_TYPE,)].signature.return_type  # what run_frame's frame_arrays(f) gives
stages = (fm.outer_stage_on, fm.thrust_tick_on, fm.loadcell_round_on)
print(*[s.signatures == [(arrays, types.int64, types.float64)] for s in stages])
print(*[len(e.signatures) for e in (fm.outer_stage, fm.thrust_tick, fm.loadcell_round)])
print(len(modes._axis_step.signatures), len(failed_rotor._predicted.signatures))
print(len(lockstep.deliver_gated.signatures), len(accept.signatures))  # deliver's alone: the mocap input's beside the join
"""


def test_the_stages_compile_once_for_run_frames_types_and_the_typed_entries_not(run_cold):
    exact, typed, steps, gated = run_cold(_PROBE, timeout=900)
    assert exact.split() == ["True", "True", "True"]
    assert typed.split() == ["0", "0", "0"]
    assert steps.split() == ["1", "1"]
    assert gated.split() == ["1", "0"]

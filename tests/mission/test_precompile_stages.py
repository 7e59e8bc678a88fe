"""mission.precompile `_stages` compiles the frame's three stages (flightstack/frame.py) once each, for
the types run_frame calls them with (frame_arrays' FrameArrays tuple of the bundle's arrays, an int64
time, a float64), and not the typed API's entries on the bundle (outer_stage, thrust_tick,
loadcell_round), which no trial calls. On the way every inlined-no-more step of the controller's
path compiles once: modes._axis_step for its three axes, failed_rotor._predicted for its six
components (an int64 index each, not a literal). Run in a child with a cold cache of its own."""

from __future__ import annotations

_PROBE = """
from numba import types
from flightstack import frame as fm
from flightstack.control import failed_rotor, modes
from flightstack.controller import FlightController
from flightstack.params.defs import make_param_table
from mission import precompile

fc = FlightController("quad", make_param_table("quad"))
precompile._stages(fc.frame)
arrays = fm.frame_arrays.overloads[(fm.FRAME_TYPE,)].signature.return_type  # what run_frame's frame_arrays(f) gives
stages = (fm.outer_stage_on, fm.thrust_tick_on, fm.loadcell_round_on)
print(*[s.signatures == [(arrays, types.int64, types.float64)] for s in stages])
print(*[len(e.signatures) for e in (fm.outer_stage, fm.thrust_tick, fm.loadcell_round)])
print(len(modes._axis_step.signatures), len(failed_rotor._predicted.signatures))
"""


def test_the_stages_compile_once_for_run_frames_types_and_the_typed_entries_not(run_cold):
    exact, typed, steps = run_cold(_PROBE, timeout=900)
    assert exact.split() == ["True", "True", "True"]
    assert typed.split() == ["0", "0", "0"]
    assert steps.split() == ["1", "1"]

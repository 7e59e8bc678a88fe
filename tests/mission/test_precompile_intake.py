"""mission.precompile `_intake` (in the controller's half) and `_gated` (beside the join) compile the
lockstep's intake and the SITL mocap input's for the types the lockstep and the SITL pass: a
vehicle's calls (the world kernel, the controller's frame, an int time; the mocap input's state
array) then find every specialisation compiled, and none is compiled again. Run in a child with a
cold cache of its own (NUMBA_CACHE_DIR), on a kernel of empty rings."""

from __future__ import annotations

_PROBE = """
import numpy as np
from numba.core import event
from flightstack.controller import FlightController
from flightstack.params.defs import make_param_table
from mission import precompile
from sitl import lockstep
from sitl.sensors.clock import visible_end
from sitl.mocap_accept import DONE, G_LEN, accept
from sitl.world import KERNEL_FIELDS, make_kernel

precompile._intake()
entries = (lockstep.deliver, lockstep.deliver_fast, lockstep.deliver_gated, visible_end, accept)
print(*[len(e.signatures) for e in entries])  # the controller's half: deliver's deliver_gated alone, no accept
precompile._gated()
print(*[len(e.signatures) for e in entries])
# every ring empty; 16 a side: wider than every index the intake reads (reads has 5 rows, a ring state its count)
k = make_kernel(**{name: np.zeros((16,) * ndim, dtype) for name, dtype, ndim in KERNEL_FIELDS})
f = FlightController("quad", make_param_table("quad")).frame
compiled = []
class Listener(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Listener())
t_us = 20_000
got = (lockstep.deliver(k, f, t_us), lockstep.deliver_fast(k, f, t_us), lockstep.deliver_gated(k, f, t_us, np.zeros(G_LEN)) == DONE)
print(*got)
print(sorted(set(compiled) & {e.py_func.__qualname__ for e in entries}) or "none")
"""


def test_the_intake_is_compiled_for_the_locksteps_and_the_mocap_inputs_own_calls(run_cold):
    halves, joined, got, again = run_cold(_PROBE, timeout=600)
    assert halves.split() == ["1", "1", "1", "1", "0"]  # run_frame's intake: no mocap input
    assert joined.split() == ["1", "1", "2", "1", "1"]  # deliver_gated: without the mocap input's state and with it
    assert got.split() == ["True", "True", "True"]  # empty rings: nothing to read, no overrun
    assert again == "none"

"""After mission.precompile's stages for a trial over MAVLink (`ensure()`, no quiet frames), a
vehicle as `flightstack sitl` builds it compiles nothing as it starts and flies: every compiled
function its frames reach, from the frame or from its Python (the power intake's battery count,
which each vehicle of a cold first trial compiled itself before the precompile's `_battery` part),
is in the cache. Run in a child with a cold cache of its own."""

from __future__ import annotations

_PROBE = """
from numba.core import event
from mission import precompile
from sitl.process import build_sim

precompile.ensure(progress=False)
compiled = []
class Listener(event.Listener):
    def on_start(self, ev):
        f = ev.data["dispatcher"].py_func
        compiled.append(f"{f.__module__}.{f.__qualname__}")
    def on_end(self, ev):
        pass
event.register("numba:compile", Listener())
sim = build_sim("quad", 1, [], log_dir=None, ulog=False)
for _ in range(300):
    sim.step()
sim.close()
print(sim.commander.health.battery.last is not None)
print(sorted(set(compiled)) or "none")
"""


def test_a_vehicle_after_the_mavlink_precompile_compiles_nothing(run_cold):
    counted, again = run_cold(_PROBE, timeout=900)[-2:]
    assert counted == "True"  # its power intake counted a sample: the battery count ran
    assert again == "none"

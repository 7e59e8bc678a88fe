"""Seeded world traces pinned to the numbers of the reference implementation.

Speed work on the compiled world tick (sitl/physics, sitl/environment, sitl/sensors) must not change
results: these traces record every state, aux and bus array and every sensor sample at every 5th
10 ms frame and compare them with recorded ones (world_traces.npz beside this file). They were
hashed bit for bit until a new machine (another CPU, another numba/LLVM) changed the last bits of
every trace: what is pinned now is the numbers to rtol 1e-9, far below any change of a model or a
constant (a constant changed in its 6th digit moves them by more than 1e-6) and above the rounding a
compiler or CPU may change. If a physics or numerics change is intended, record the new traces with
`python tests/sitl/test_world_trace.py` and say why in the commit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sitl.world import QUAD_HOVER_POINT, World

RECORDED = Path(__file__).with_name("world_traces.npz")
EVERY = 5  # frames between records
RTOL, ATOL = 1e-9, 1e-12


def _numbers(sample) -> list[float]:
    out = []
    for v in sample:  # a sensor sample is a NamedTuple: its fields in order
        out.extend(float(x) for x in (v if isinstance(v, tuple) else (v,)))
    return out


def _trace(world: World, frames: int, throttle) -> np.ndarray:
    rows = []
    for k in range(frames):
        world.advance(10, throttle)
        samples = (*world.poll_imu(), *world.poll_mocap(), *world.poll_power(), *world.poll_loadcell())
        if k % EVERY:
            continue
        pl = world.plant
        arrays = [np.ravel(a) for a in (pl.x, pl.a, pl.b, world.fan.state, world.plate.state, world.wind.state)]
        rows.append(np.concatenate([*arrays, [float(len(samples))], *(_numbers(s) for s in samples)]))
    return np.concatenate(rows)


def quad_fan() -> str:
    """2 s of the quad at hover throttle in the fan at 100 %, with gusty wind, all sensors."""
    w = World("quad", seed=7)
    w.set_fan_throttle(100.0)
    w.set_wind(2.0, 45.0, 0.5)
    w.place(QUAD_HOVER_POINT, 1350.0)
    return _trace(w, 200, np.full(4, 0.535))


def seesaw_plate() -> str:
    """3 s of the free see-saw while the plate moves in under rotor 0, fan under rotor 0 at 60 %."""
    w = World("seesaw", seed=3)
    w.set_fan_throttle(60.0)
    w.start_plate_cycle(1)
    return _trace(w, 300, np.array([0.34, 0.33]))


def seesaw_crosswind() -> str:
    """1 s of the see-saw in the crosswind placement (rotor 0's wake bends the jet), fan schedule."""
    w = World("seesaw", seed=5)
    w.set_fan_placement("crosswind-rotor0")
    w.start_fan_schedule()
    return _trace(w, 100, np.array([0.35, 0.35]))


def _check(name: str, trace: np.ndarray) -> None:
    recorded = np.load(RECORDED)[name]
    assert trace.shape == recorded.shape  # same states, same number of sensor samples
    np.testing.assert_allclose(trace, recorded, rtol=RTOL, atol=ATOL)


def test_quad_in_the_fan_matches_the_recorded_trace():
    _check("quad_fan", quad_fan())


def test_seesaw_over_the_plate_matches_the_recorded_trace():
    _check("seesaw_plate", seesaw_plate())


def test_seesaw_in_the_crosswind_matches_the_recorded_trace():
    _check("seesaw_crosswind", seesaw_crosswind())


if __name__ == "__main__":
    np.savez_compressed(RECORDED, quad_fan=quad_fan(), seesaw_plate=seesaw_plate(), seesaw_crosswind=seesaw_crosswind())
    print(f"recorded {RECORDED}")

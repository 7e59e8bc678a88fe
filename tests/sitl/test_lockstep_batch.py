"""Lockstep.run_frames / run_until (sitl/lockstep.py): frames batched into one compiled call up to
each World.sync fly exactly as step_frame() one by one: the same world (state, sensor rings, noise
blocks and their generators), the same controller arrays, frame count and clock, bit for bit, at
the end of every batch; batches of every length, across the syncs, with the FC gyro and ESC laws
on and off; frame by frame where Python sits between the samples and the ticks."""

from __future__ import annotations

import numpy as np
import pytest

from flightstack.controller import FlightController
from flightstack.params.defs import make_param_table
from flightstack.scheduler import FRAME_US
from flightstack.types import PositionSetpoint
from sitl.lockstep import SYNC_FRAMES, Lockstep
from sitl.world import READ_IMU, World

# batch lengths: single frames, ones that end on and cross the syncs (every SYNC_FRAMES), long ones
CHUNKS = (1, 1, 7, 0, 13, 29, 50, 3, 47, 100, 1, 49, 2, 64)


def _hover(seed: int = 5, supervisor=None, fc_class=FlightController) -> Lockstep:
    fc = fc_class("quad", make_param_table("quad"))
    fc.set_position_setpoint(PositionSetpoint(0, (0.0, 0.0, -1.0)))
    fc.set_armed(True)
    w = World("quad", seed=seed)
    w.set_fan_throttle(100.0)  # the turbulent jet: every noise block is drawn from
    w.set_wind(2.0, 30.0, 0.5)  # and the gusts'
    return Lockstep(w, fc, supervisor)


def _state(r: Lockstep) -> bytes:
    """Everything a frame writes: the world's arrays (plant, environment, sensors' state and rings,
    noise blocks, read cursors), its generators, the controller's arrays, the count and the clock."""
    w = r.world
    rngs = repr([block.rng.bit_generator.state for block, _ in w._noise]).encode()
    pending = repr({k: [a.tobytes() for a in v] for k, v in w._pending.items()}).encode()
    arrays = [a.tobytes() for a in w.kernel_arrays.values()] + [a.tobytes() for a in r.fc.fast]
    return b"".join(arrays) + rngs + pending + repr((r.frames, r.t_us)).encode()


def _fly_both(chunks, between=lambda r, i: None):
    """The same flight twice: frame by frame, and in run_frames batches of `chunks`; the two states
    after each batch (and after `between`, the same change made to both)."""
    one, batched = _hover(), _hover()
    out = []
    for i, n in enumerate(chunks):
        for _ in range(n):
            one.step_frame()
        batched.run_frames(n)
        out.append((_state(one), _state(batched)))
        between(one, i)
        between(batched, i)
    return out, one, batched


def test_batches_of_every_length_fly_as_frames_one_by_one():
    states, one, batched = _fly_both(CHUNKS)
    assert batched.frames == one.frames == sum(CHUNKS) and one.t_us == 100_000 + sum(CHUNKS) * FRAME_US
    assert all(a == b for a, b in states)
    assert states[0][0] != states[-1][0]  # it flew (and the comparison sees the state)
    assert one.world.truth().position[2] < -0.5  # off the ground


def test_a_law_reading_the_fc_gyro_and_esc_switched_on_and_off_between_batches():
    """ATT_LAW 1 (the FC cascade) starts the FC gyro and ESC telemetry: deliver_fast runs inside the
    batch before every thrust tick; switched off, the hand-back frame and the stop as frame by frame."""

    def law(r, i):
        if i == 4:
            r.fc.params.set("ATT_LAW", 1)
        elif i == 9:
            r.fc.params.set("ATT_LAW", 0)

    states, one, _ = _fly_both(CHUNKS, law)
    assert all(a == b for a, b in states)
    assert one.fc.fast.law[0]["law_prev"] == 0.0 and one.world.fc_gyro.state[2] > 0  # it flew the cascade


def test_run_until_is_the_frames_up_to_and_past_a_time_off_the_frame_grid():
    one, batched = _hover(), _hover()
    # off the grid: up to the end of the frame it falls in; a time passed already: no frame
    for t, end in ((420_000, 420_000), (1_234_567, 1_240_000), (1_234_567, 1_240_000), (1_000_000, 1_240_000),
                   (1_300_000, 1_300_000)):  # fmt: skip
        while one.t_us < t:
            one.step_frame()
        batched.run_until(t)
        assert batched.t_us == end and _state(one) == _state(batched)


def test_a_supervisor_sees_every_frame_as_frame_by_frame():
    """With a supervisor between the samples and the outer step nothing is batched: it is called once
    a frame, with the frame's start, and the flight is step_frame's."""
    seen = []

    def supervisor(t_us, fc):
        seen.append(t_us)
        if t_us == 300_000:
            fc.set_position_setpoint(PositionSetpoint(t_us, (0.1, 0.0, -1.0)))

    one, batched = _hover(supervisor=supervisor), _hover(supervisor=supervisor)
    for _ in range(57):
        one.step_frame()
    first = list(seen)
    seen.clear()
    batched.run_frames(57)
    assert seen == first == [100_000 + j * FRAME_US for j in range(57)]
    assert _state(one) == _state(batched)


class _Recording(FlightController):
    """A controller that takes its IMU samples itself: the lockstep hands them over in Python."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.imu = []

    def on_imu(self, s) -> None:
        self.imu.append(s)
        super().on_imu(s)


def test_a_controller_with_its_own_sample_handler_gets_every_sample_frame_by_frame():
    one, batched = _hover(fc_class=_Recording), _hover(fc_class=_Recording)
    for _ in range(61):
        one.step_frame()
    batched.run_frames(61)
    assert len(batched.fc.imu) == 60 and batched.fc.imu == one.fc.imu  # 100 Hz, visible 10 ms later
    assert _state(one) == _state(batched)


def test_a_ring_overrun_stops_the_batch_where_step_frame_stops():
    """An overrun (here the IMU's read cursor set a ring's length back) raises in the frame it is met
    in, counted as step_frame counts it (not at all), the frames before it flown."""
    one, batched = _hover(), _hover()
    for r in (one, batched):
        r.run_frames(SYNC_FRAMES + 3)
        r.world.kernel_arrays["reads"][READ_IMU] -= r.world.imu.ring.shape[0] + 1
    with pytest.raises(RuntimeError, match="overrun"):
        one.step_frame()
    with pytest.raises(RuntimeError, match="overrun"):
        batched.run_frames(20)
    assert batched.frames == one.frames == SYNC_FRAMES + 3 and _state(one) == _state(batched)


def test_a_negative_count_is_refused_and_changes_nothing():
    r = _hover()
    before = _state(r)
    with pytest.raises(ValueError, match=">= 0"):
        r.run_frames(-1)
    assert _state(r) == before
    r.run_frames(0)
    r.run_until(r.t_us)  # already there: no frame
    assert _state(r) == before and r.frames == 0

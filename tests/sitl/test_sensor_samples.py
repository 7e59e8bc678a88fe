"""The sensor samples (flightstack.types, NamedTuples built by new_sample in one C call): new_sample
makes the very instance the type's constructor makes (type, fields, equality, hash, repr,
immutability, pickling); each sensor's `samples` maps its ring columns to the typed fields; and a
seeded world's polls hand out exactly its ring rows, drained or live, in order."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from flightstack.types import EscSample, GyroSample, ImuSample, LoadCellSample, MocapSample, PowerSample, new_sample
from sitl.sensors import fc_gyro, imu, mocap, power
from sitl.sensors.clock import VISIBLE, visible_end
from sitl.sensors.esc import CH, RING_COLS, RING_VALUES, EscTelemetry, load_esc_params
from sitl.world import QUAD_HOVER_POINT, World

VALUES = {
    ImuSample: (7, 0.1, -0.2, 3.0, (1.0, 2.0, 3.0), (-0.5, 0.25, -9.81)),
    MocapSample: (8, (1.0, -2.0, -1.5), (0.9, 0.1, -0.2, 0.3)),
    LoadCellSample: (9, (1.5, 2.5, 3.5, 4.5), (True, False, True, True)),
    PowerSample: (10, 11.1, 4.25),
    GyroSample: (11, (0.5, -0.5, 0.125)),
    EscSample: (12, (1300.0, 1310.0), (4.0, math.nan), (11.0, 11.1)),
}


@pytest.mark.parametrize("cls", list(VALUES), ids=lambda c: c.__name__)
def test_new_sample_makes_the_instance_the_constructor_makes(cls):
    values = VALUES[cls]
    fast, plain = new_sample(cls, values), cls(*values)
    assert type(fast) is cls
    # every field the very object passed, in order, by name (NaN included: identity, not equality)
    assert all(getattr(fast, n) is v for n, v in zip(cls._fields, values))
    assert repr(fast) == repr(plain)
    again = pickle.loads(pickle.dumps(fast))  # a sweep's worker hands samples back pickled
    assert type(again) is cls and repr(again) == repr(fast)
    if cls is not EscSample:  # NaN != NaN: the ESC sample's lost reply makes equality false for both
        assert fast == plain and hash(fast) == hash(plain) and again == fast


@pytest.mark.parametrize("cls", list(VALUES), ids=lambda c: c.__name__)
def test_a_sample_stays_frozen(cls):
    s = new_sample(cls, VALUES[cls])
    with pytest.raises(AttributeError):
        setattr(s, cls._fields[0], 0)
    with pytest.raises(AttributeError):
        s.extra = 1.0  # no instance dict
    assert getattr(s, cls._fields[0]) == VALUES[cls][0]
    with pytest.raises(TypeError):
        cls(*VALUES[cls][:-1])  # the typed constructor still checks the count


def test_esc_rounds_map_each_rotors_channels():
    """Ring rows are rotor-major (speed, current, voltage of rotor 0, then rotor 1, ...); a sample
    holds one tuple per channel over the rotors."""
    esc = EscTelemetry(load_esc_params("esc"), np.random.default_rng(0), n_rotors=4)
    rows = np.zeros((2, RING_COLS))
    for r in range(2):
        rows[r, 0] = 1000 * (r + 1)
        for i in range(4):
            for c in range(CH):
                rows[r, RING_VALUES + CH * i + c] = 100 * r + 10 * c + i  # channel c of rotor i
    out = esc.samples(rows)
    assert [s.t_us for s in out] == [1000, 2000]
    assert out[1] == EscSample(2000, speed=(100.0, 101.0, 102.0, 103.0), current=(110.0, 111.0, 112.0, 113.0),
                               voltage=(120.0, 121.0, 122.0, 123.0))
    assert all(type(v) is float for v in out[0].speed)


def _rows(cols):
    rows = np.arange(2 * cols, dtype=np.float64).reshape(2, cols) + 0.5
    rows[:, 0] = (1000.0, 2000.0)  # stamps (whole us), then visible and the values
    return rows


def test_the_other_sensors_rows_map_to_their_fields():
    """Each sampler's ring columns (its module's RING_* layout) land in the typed fields."""
    rng = np.random.default_rng(0)
    r = _rows(imu.RING_COLS)[1]
    v = imu.RING_VALUES
    got = imu.Imu(imu.load_imu_params("imu"), rng).samples(_rows(imu.RING_COLS))
    assert got[1] == ImuSample(t_us=2000, roll=r[v], pitch=r[v + 1], yaw=r[v + 2], rates=tuple(r[v + 3 : v + 6]),
                               accel=tuple(r[v + 6 : v + 9]))
    r = _rows(mocap.RING_COLS)[1]
    got = mocap.Mocap(mocap.load_mocap_params("mocap"), rng).samples(_rows(mocap.RING_COLS))
    assert got[1] == MocapSample(t_us=2000, position=tuple(r[mocap.RING_POS : mocap.RING_POS + 3]),
                                 q=tuple(r[mocap.RING_Q : mocap.RING_Q + 4]))
    r = _rows(power.RING_COLS)[1]
    got = power.PowerMonitor(power.load_power_params("power"), rng).samples(_rows(power.RING_COLS))
    assert got[1] == PowerSample(t_us=2000, voltage=r[power.RING_V], current=r[power.RING_I])
    r = _rows(fc_gyro.RING_COLS)[1]
    got = fc_gyro.FcGyro(fc_gyro.load_fc_gyro_params("fc_gyro"), rng).samples(_rows(fc_gyro.RING_COLS))
    assert got[1] == GyroSample(t_us=2000, rates=tuple(r[fc_gyro.RING_RATES : fc_gyro.RING_RATES + 3]))
    assert all(type(s.t_us) is int for s in got)


def _flat(sample) -> list:
    return [x for v in sample for x in (v if isinstance(v, tuple) else (v,))]


def test_a_seeded_worlds_polls_are_its_ring_rows_exactly():
    """Two worlds of one seed flown alike (the plant alone in the fan, long enough for the sync to
    drain every ring at least once): the polls of one are, value for value and in order, the rows
    the other's rings and drains hold (stamp as int, visible dropped; the ESC's rotor-major
    columns regrouped by channel)."""
    worlds = [World("quad", seed=11) for _ in range(2)]
    for w in worlds:
        w.set_fan_throttle(100.0)
        w.place(QUAD_HOVER_POINT, 1350.0)
        w.advance(1700, np.full(4, 0.535))
    polled, raw = worlds
    polls = {"imu": polled.poll_imu(), "mocap": polled.poll_mocap(), "power": polled.poll_power(),
             "fc_gyro": polled.poll_fc_gyro(), "esc": polled.poll_esc()}
    for name, samples in polls.items():
        sensor = raw._delivered[name]
        rows = np.concatenate([*raw._pending[name], sensor.delivery.take(raw.t_us)])
        assert len(raw._pending[name]) >= 1  # the drained path is exercised too
        assert len(samples) == len(rows) > 10
        for s, row in zip(samples, rows.tolist()):
            values = row[2:]
            if name == "esc":
                values = [row[RING_VALUES + CH * i + c] for c in range(CH) for i in range(4)]
            assert type(s.t_us) is int and s.t_us == row[0]
            np.testing.assert_array_equal(_flat(s)[1:], values, err_msg=name)  # exact, a lost reply's NaN too


def test_visible_end_counts_in_write_order_across_the_wrap():
    """Every ring reader's rule (sitl.sensors.clock.visible_end, here as the rows it makes
    visible): rows after the read ones, in write order, up to the first not visible yet (a frame
    whose latency was lowered waits for the one before); across the ring's end; -1 on an overrun."""
    ring = np.zeros((4, 3))
    state = np.zeros(4)
    count = 2  # the write count's index in state (H_COUNT)
    visible = {4: 100.0, 5: 300.0, 6: 200.0}  # rows 4..6 written (ring slots 0..2), read up to 3
    for k, v in visible.items():
        ring[k % 4, VISIBLE] = v
    ring[3, VISIBLE] = 50.0  # row 3 (slot 3), already read
    state[count] = 7.0
    assert visible_end(ring, state, count, 4, 99) - 4 == 0
    assert visible_end(ring, state, count, 4, 250) - 4 == 1  # row 6 is visible but waits for row 5
    assert visible_end(ring, state, count, 4, 300) - 4 == 3
    assert visible_end(ring, state, count, 3, 300) - 3 == 4  # from slot 3 on, over the ring's end
    assert visible_end(ring, state, count, 2, 300) == -1  # 5 unread in a ring of 4: an overrun

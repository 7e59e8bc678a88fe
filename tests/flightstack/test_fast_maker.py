"""flightstack.types.fast_maker: the sensors' positional constructor of the frozen samples makes the
very instance the dataclass's own __init__ makes (type, every field, equality, hash, repr), still
frozen and slotted, and refuses a class whose construction does more than set its fields; the
sensors' `samples` built with it map ring columns to fields as the typed API says."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flightstack.types import (EscSample, GyroSample, ImuSample, LoadCellSample, MocapSample, PositionSetpoint,
                               PowerSample, fast_maker)
from sitl.sensors import fc_gyro, imu, mocap, power
from sitl.sensors.esc import CH, RING_COLS, RING_VALUES, EscTelemetry, load_esc_params
from sitl.world import Truth

VALUES = {
    ImuSample: (7, 0.1, -0.2, 3.0, (1.0, 2.0, 3.0), (-0.5, 0.25, -9.81)),
    MocapSample: (8, (1.0, -2.0, -1.5), (0.9, 0.1, -0.2, 0.3)),
    LoadCellSample: (9, (1.5, 2.5, 3.5, 4.5), (True, False, True, True)),
    PowerSample: (10, 11.1, 4.25),
    GyroSample: (11, (0.5, -0.5, 0.125)),
    EscSample: (12, (1300.0, 1310.0), (4.0, float("nan")), (11.0, 11.1)),
    Truth: (13, (0.0, 1.0, 2.0), (3.0, 4.0, 5.0), (1.0, 0.0, 0.0, 0.0), 0.1, 0.2, 0.3, (6.0, 7.0, 8.0),
            (1350.0,) * 4, (2.5,) * 4, 11.1, 9.5),
}


@pytest.mark.parametrize("cls", list(VALUES), ids=lambda c: c.__name__)
def test_it_makes_the_instance_the_dataclass_makes(cls):
    values = VALUES[cls]
    fast, plain = fast_maker(cls)(*values), cls(*values)
    assert type(fast) is cls
    names = [f.name for f in dataclasses.fields(cls)]
    # every field the very object passed, in order (NaN included: identity, not equality)
    assert all(getattr(fast, n) is v for n, v in zip(names, values))
    assert repr(fast) == repr(plain)
    if cls is not EscSample:  # NaN != NaN: the ESC sample's lost reply makes equality false for both
        assert fast == plain and hash(fast) == hash(plain)


@pytest.mark.parametrize("cls", list(VALUES), ids=lambda c: c.__name__)
def test_what_it_makes_stays_frozen_and_slotted(cls):
    s = fast_maker(cls)(*VALUES[cls])
    first = dataclasses.fields(cls)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(s, first, 0)
    with pytest.raises(TypeError):
        vars(s)  # no instance dict: slots only
    assert getattr(s, first) == VALUES[cls][0]
    with pytest.raises(TypeError):
        fast_maker(cls)(*VALUES[cls][:-1])  # a field missing
    with pytest.raises(TypeError):
        fast_maker(cls)(*VALUES[cls], 0)  # one too many


def test_it_refuses_what_it_would_make_wrongly():
    @dataclasses.dataclass(frozen=True, slots=True)
    class Checked:
        v: float

        def __post_init__(self):
            if self.v < 0:
                raise ValueError("negative")

    @dataclasses.dataclass(slots=True)
    class Mutable:
        v: float

    @dataclasses.dataclass(frozen=True)
    class NoSlots:
        v: float

    for cls, why in ((Checked, "__post_init__"), (Mutable, "frozen"), (NoSlots, "slots"), (PositionSetpoint, "defaults")):
        with pytest.raises(TypeError, match=why):
            fast_maker(cls)
    with pytest.raises(TypeError):
        fast_maker(tuple)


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

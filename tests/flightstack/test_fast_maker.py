"""flightstack.types.fast_maker: the positional constructor of the world's frozen Truth makes the very
instance the dataclass's own __init__ makes (type, every field, equality, hash, repr), still frozen
and slotted, and refuses a class whose construction does more than set its fields. (The sensor
samples are NamedTuples: tests/sitl/test_sensor_samples.py.)"""

from __future__ import annotations

import dataclasses

import pytest

from flightstack.types import ImuSample, PositionSetpoint, fast_maker
from sitl.world import Truth


@dataclasses.dataclass(frozen=True, slots=True)
class WithNaN:
    t_us: int
    v: tuple[float, ...]


VALUES = {
    WithNaN: (12, (4.0, float("nan"))),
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
    if cls is not WithNaN:  # NaN != NaN: equality is false for both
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
    with pytest.raises(TypeError, match="frozen dataclass"):
        fast_maker(ImuSample)  # a NamedTuple: flightstack.types.new_sample

"""Typed, frozen messages passed between the loops, and between the world and the flight stack.

Conventions (one for the whole project; see docs/architecture.md):
- SI units everywhere: metres, seconds, radians, newtons, volts, amperes.
- World frame NED (x north, y east, z down), MAVLink's LOCAL_NED; body frame FRD
  (x forward, y right, z down). Quaternions are (w, x, y, z), rotating body vectors into NED.
- Time stamps are integer microseconds of simulated (or hardware) time since boot: `t_us`.
- Per-rotor values are tuples ordered by rotor index (ArduCopter quad-X numbering for the quad:
  0 front-right, 1 rear-left, 2 front-left, 3 rear-right; for a rig, 0 is the rotor on the +x
  end of the beam and 1 the rotor on the -x end).

The sensor samples (ImuSample ... EscSample) are typing.NamedTuples, the rest frozen, slotted
dataclasses: the world's polls build hundreds of samples a simulated second, and a NamedTuple is
made from its values in one C call (new_sample) where a frozen dataclass sets each field from
Python (~2x the cost even through fast_maker). Both are immutable and read by field name; a
NamedTuple is also a tuple (it compares equal to a plain tuple of the same values).
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, fields
from typing import NamedTuple

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class ImuSample(NamedTuple):
    """Fused attitude and rates (BNO055-style), at the IMU rate."""

    t_us: int
    roll: float  # rad
    pitch: float  # rad
    yaw: float  # rad
    rates: Vec3  # body rates p, q, r, rad/s, FRD
    accel: Vec3  # specific force, m/s^2, FRD (gravity not removed: at rest about (0, 0, -9.81))


class MocapSample(NamedTuple):
    """One motion-capture pose, stamped with the time the frame was exposed (not delivered)."""

    t_us: int
    position: Vec3  # m, NED
    q: Quat  # body FRD -> NED


class LoadCellSample(NamedTuple):
    """Tared thrust reading of every rotor's load cell from one ADC conversion round."""

    t_us: int
    thrust: tuple[float, ...]  # N, positive = rotor pulling the airframe up (against gravity)
    healthy: tuple[bool, ...]  # False when the cell reads saturated, stuck or absent


class PowerSample(NamedTuple):
    """INA226-style bus reading."""

    t_us: int
    voltage: float  # V
    current: float  # A


class GyroSample(NamedTuple):
    """The flight controller's MEMS gyro (ICM-42688-P class), at its output data rate (the FC
    cascade's and INDI's rate measurement)."""

    t_us: int
    rates: Vec3  # body rates p, q, r, rad/s, FRD


class EscSample(NamedTuple):
    """One round of bidirectional-DShot ESC telemetry replies, every rotor's; a lost reply is NaN in
    all three of its rotor's values."""

    t_us: int
    speed: tuple[float, ...]  # rad/s, mechanical, decoded from the packed electrical period
    current: tuple[float, ...]  # A, the ESC's DC (bus-side) current sense
    voltage: tuple[float, ...]  # V, the ESC's bus voltage


@dataclass(frozen=True, slots=True)
class VehicleState:
    """The flight stack's estimate of the vehicle, used by the position and attitude loops."""

    t_us: int
    position: Vec3  # m, NED
    velocity: Vec3  # m/s, NED
    roll: float  # rad
    pitch: float  # rad
    yaw: float  # rad
    rates: Vec3  # rad/s, FRD


@dataclass(frozen=True, slots=True)
class PositionSetpoint:
    t_us: int
    position: Vec3  # m, NED
    velocity: Vec3 = (0.0, 0.0, 0.0)  # m/s, NED feed-forward
    yaw: float = 0.0  # rad


@dataclass(frozen=True, slots=True)
class AttitudeSetpoint:
    t_us: int
    roll: float  # rad
    pitch: float  # rad
    yaw: float  # rad
    thrust: float  # N, collective (sum over rotors), positive up


@dataclass(frozen=True, slots=True)
class TorqueDemand:
    t_us: int
    torque: Vec3  # N m, body FRD (roll, pitch, yaw)
    thrust: float  # N, collective


@dataclass(frozen=True, slots=True)
class ThrustTargets:
    """Per-rotor thrust the attitude loop asks of the thrust loops."""

    t_us: int
    thrust: tuple[float, ...]  # N


@dataclass(frozen=True, slots=True)
class MotorCommands:
    """Normalised ESC throttle per rotor, 0 (stopped) .. 1 (full PWM)."""

    t_us: int
    throttle: tuple[float, ...]


# new_sample(SampleType, values): the sensor sample of the tuple `values` (every field, in order) in
# one C call, as the sensors' `samples` build them from ring rows; unlike SampleType(*values) or
# SampleType._make it does not check the count, which the sensors' row layouts fix (their tests pin it)
new_sample = tuple.__new__


def fast_maker(cls):
    """A positional constructor of the frozen, slotted dataclass `cls` (every field, in order) that
    makes the very instance `cls(...)` makes (its type, fields, equality, immutability) at ~40 % of
    the generated __init__'s cost: that __init__ sets each field through
    `object.__setattr__(self, name, value)`, a lookup of the name per field; this sets each slot
    through its own descriptor. For the world's Truth, made on every call (the sensor samples,
    built by the hundred, are NamedTuples: new_sample); only for classes with nothing to run at
    construction (no __post_init__, no defaults to fill in), which it checks."""
    params = getattr(cls, "__dataclass_params__", None)
    if params is None or not params.frozen or "__slots__" not in cls.__dict__:
        raise TypeError(f"{cls.__name__}: fast_maker needs a frozen dataclass with slots")
    if hasattr(cls, "__post_init__"):
        raise TypeError(f"{cls.__name__}: has __post_init__, which fast_maker would skip")
    names = [f.name for f in fields(cls)]
    if any(f.default is not MISSING or f.default_factory is not MISSING or not f.init for f in fields(cls)):
        raise TypeError(f"{cls.__name__}: fast_maker takes every field positionally (no defaults)")
    # generated, as dataclasses generates __init__: one direct descriptor call per field (a loop
    # over the setters costs back most of the gain)
    body = "".join(f"    set_{n}(o, {n})\n" for n in names)
    src = f"def make_{cls.__name__}({', '.join(names)}):\n    o = new(cls)\n{body}    return o\n"
    scope = {"new": object.__new__, "cls": cls, **{f"set_{n}": cls.__dict__[n].__set__ for n in names}}
    exec(src, scope)
    return scope[f"make_{cls.__name__}"]

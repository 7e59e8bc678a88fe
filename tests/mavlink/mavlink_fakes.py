"""A thin stand-in for World, FlightController and Lockstep, for protocol tests that need no physics.

The vehicle is a kinematic point: armed with a position set-point it moves toward it with a
first-order lag; disarmed it settles to the ground (z = 0). Mocap reports it every 10 ms frame.
"""

from __future__ import annotations

from dataclasses import dataclass

from flightstack.types import MocapSample, PowerSample, VehicleState

FRAME_US = 10_000
LAG_S = 0.2


@dataclass(frozen=True)
class Signals:
    thrust_meas: tuple
    thrust_target: tuple
    throttle: tuple
    tfb_on: tuple
    att_error: tuple = (0.0, 0.0, 0.0)
    torque: tuple = (0.0, 0.0, 0.0)
    collective: float = 0.0
    pos_error: tuple = (0.0, 0.0, 0.0)


class FakeFC:
    def __init__(self, params, n_rotors: int = 4) -> None:
        self.params = params
        self.n_rotors = n_rotors
        self.armed = False
        self.position_setpoint = None
        self.attitude_setpoint = None
        self.healthy = [True] * n_rotors
        self.mocap: list[MocapSample] = []
        self._pos = (0.0, 0.0, 0.0)
        self._vel = (0.0, 0.0, 0.0)

    def set_armed(self, on: bool) -> None:
        self.armed = bool(on)

    def set_position_setpoint(self, sp) -> None:
        self.position_setpoint = sp

    def set_attitude_setpoint(self, sp) -> None:
        self.attitude_setpoint = sp

    def set_loadcell_health(self, rotor: int, ok: bool) -> None:
        self.healthy[rotor] = ok

    def loadcell_verdicts(self) -> tuple:
        return ((0, 0),) * self.n_rotors  # no load-cell detector on a kinematic point

    def loadcell_codes(self) -> tuple:
        return (0,) * self.n_rotors

    def thrust_sum(self) -> float:
        s = self.signals
        return sum(m if on else t for m, t, on in zip(s.thrust_meas, s.thrust_target, s.tfb_on))

    failed_motor = None  # nor a dead-motor check
    specific_force = (0.0, 0.0, 0.0)  # nor an IMU (the commander learns no lift mass from it)

    def on_mocap(self, s: MocapSample) -> None:
        dt = (s.t_us - self.mocap[-1].t_us) * 1e-6 if self.mocap else 0.0
        if dt > 0.0:
            self._vel = tuple((a - b) / dt for a, b in zip(s.position, self._pos))
        self._pos = s.position
        self.mocap.append(s)

    def on_power(self, s) -> None:
        pass

    @property
    def state(self) -> VehicleState:
        return VehicleState(0, self._pos, self._vel, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0))

    @property
    def signals(self) -> Signals:
        tfb = float(self.params["TFB_ENABLE"])
        thrust = 1.5 if self.armed else 0.0
        # with thrust feedback the measured thrust tracks the target; in bypass it sags by 10 %
        meas = thrust * (1.0 if tfb else 0.9)
        n = self.n_rotors
        return Signals((meas,) * n, (thrust,) * n, (0.4 if self.armed else 0.0,) * n, (bool(tfb),) * n)


class FakeWorld:
    def __init__(self) -> None:
        self.t_us = 0
        self.position = (0.0, 0.0, 0.0)
        self.calls: list[tuple] = []

    def poll_loadcell(self) -> list:
        return []

    def poll_mocap(self) -> list[MocapSample]:
        # a micrometre of alternating jitter: no real tracker repeats a pose bit for bit, and the
        # vehicle's mocap gate takes a repeated pose in flight for a frozen tracker
        j = 1e-6 if (self.t_us // FRAME_US) % 2 else -1e-6
        return [MocapSample(self.t_us, (self.position[0] + j, self.position[1], self.position[2]), (1.0, 0.0, 0.0, 0.0))]

    def advance(self, fc) -> None:
        dt = FRAME_US * 1e-6
        sp = fc.position_setpoint
        if fc.armed and sp is not None:
            goal = sp.position
        else:
            goal = (self.position[0], self.position[1], 0.0)
        k = min(1.0, dt / LAG_S)
        p = tuple(a + (g - a) * k for a, g in zip(self.position, goal))
        self.position = (p[0], p[1], min(p[2], 0.0))
        self.t_us += FRAME_US

    def __getattr__(self, name):
        if name.startswith(("set_", "start_")):  # the environment knobs: record the call
            return lambda *a: self.calls.append((name, self.t_us, *a))
        raise AttributeError(name)


class FakeLockstep:
    """Samples -> supervisor -> kinematic step, as sitl.lockstep.Lockstep orders a frame."""

    def __init__(self, world: FakeWorld, fc, supervisor) -> None:
        self.world = world
        self.fc = fc
        self.supervisor = supervisor

    @property
    def t_us(self) -> int:
        return self.world.t_us

    def step_frame(self) -> None:
        t = self.world.t_us
        for s in self.world.poll_mocap():
            self.fc.on_mocap(s)
        self.fc.on_power(PowerSample(t, 7.4, 3.0))
        self.supervisor(t, self.fc)
        self.world.advance(self.fc)

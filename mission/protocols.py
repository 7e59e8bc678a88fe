"""The paper's five experiments as trial protocols (DESIGN.md "Experiments"; paper Secs. IV-VI).

One row per trial: the vehicle flown, where the disturbance sits, what drives it, how the runs are
sequenced and what is measured. Durations are not restated here: they come from the world's own
fan and plate parameter files (sitl/config/fan.toml, plate.toml: the paper's 3 s of settled air,
the plate's 1.6 s moves and 3 s waits) with the run's `--set` changes to them (`with_world`), so
the metric windows always match the disturbance the world actually runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache
from typing import Mapping

import numpy as np

from sitl.environment import fan_params  # numba-free: a fan trial's timeline imports no numba

HOVER_ALT_M = 1.0  # chosen: the paper gives no hover height over the fan; 1 m keeps the quad in the jet
OPEN_LOOP = "open-loop"  # the mode name of the fixed-command runs
LIMIT_TOLERANCE_DEG = 0.5  # chosen: "reached the stop" = within 0.5 deg of the deflection limit


@dataclass(frozen=True)
class Protocol:
    name: str
    vehicle: str  # `flightstack sitl --vehicle` / World vehicle
    disturbance: str  # "fan" (step schedule, SIM_FAN_SEQ) or "plate" (in/out cycles, SIM_PLATE_SEQ)
    fan_placement: str | None  # World.set_fan_placement name, for fan trials
    flight: bool  # True: take off and hold position (quad); False: level the rig in STABILIZE
    net_thrust: bool  # report the rise of total thrust (the dual rig's second rotor compensates)
    runs: int = 10  # paper: 10 runs per controller
    open_loop: bool = False  # the rig locked level, the rotor at a fixed command (no controller acts)
    world: tuple[tuple[str, object], ...] = ()  # the run's changes to the disturbance's file ("<key>", value), sorted

    def with_world(self, overrides: Mapping[str, object]) -> "Protocol":
        """This trial with the world's overrides ({"<file>.<dotted.key>": value}, as World takes them)
        of its disturbance's parameter file: its timeline follows a changed schedule or plate cycle."""
        prefix = f"{self.disturbance}."
        own = tuple(sorted((k[len(prefix):], v) for k, v in overrides.items() if k.startswith(prefix)))
        return self if own == self.world else replace(self, world=own)

    @property
    def lock_level(self) -> bool:
        return self.open_loop

    @property
    def modes(self) -> tuple[str, ...] | None:
        """The modes this trial flies regardless of --modes (None: the controllers asked for)."""
        return (OPEN_LOOP,) if self.open_loop else None

    @property
    def pitch_sign(self) -> float:
        """Internal pitch (about body y, +x end up) to the reported one: on the rigs the paper's
        convention, positive when rotor 0's side (the +x end, the exposed rotor) drops; the quad's
        stays nose-up positive."""
        return 1.0 if self.flight else -1.0

    # the world's compiled modules are imported where needed: building the CLI must not pay numba's import,
    # and a fan trial's timeline does without them (fan_params: its parent starts the vehicles sooner)

    @cached_property
    def _params(self) -> np.ndarray:
        """The disturbance's parameters: the fan's schedule fields, or the plate's whole array."""
        changes = dict(self.world)
        if self.disturbance == "fan":
            return fan_params.schedule_params("fan", changes)
        from sitl.environment import plate

        return plate.load_plate_params("plate", changes)

    @property
    def run_s(self) -> float:
        """One run, start to start: the fan schedule with its trailing settled air, or one plate cycle."""
        if self.disturbance == "fan":
            return int(fan_params.schedule_duration_us(self._params)) * 1e-6
        from sitl.environment import plate

        return int(plate.plate_cycle_duration_us(self._params)) * 1e-6

    @cached_property
    def limit_deg(self) -> float | None:
        """The rig's mechanical deflection stop (from its parameter file); None in free flight."""
        if self.flight:
            return None
        from sitl.physics import layout
        from sitl.physics.vehicle import load_vehicle

        return math.degrees(load_vehicle(self.vehicle).params[layout.P_STOP])

    @property
    def before(self) -> tuple[float, float]:
        """Window before each disturbance (the reference for the net-thrust rise), s from its start:
        the settled air that ends the previous run (the fan's settle time, the plate's wait out)."""
        if self.disturbance == "fan":
            settle_us = self._params[fan_params.P_SETTLE_US]
        else:
            from sitl.environment import plate

            settle_us = self._params[plate.P_WAIT_US]
        return (float(-settle_us * 1e-6), 0.0)

    @property
    def after(self) -> tuple[float, float]:
        """The settled air after the disturbance within its run (the fan's settle time, the plate's last wait)."""
        a, _ = self.before
        return (self.run_s + a, self.run_s)

    def peak_mask(self, tau: np.ndarray) -> np.ndarray:
        """Grid points of the disturbance at full strength: the fan's 100 % hold, the plate fully in."""
        mask = self.disturbance_level(tau) >= 1.0 - 1e-9
        if not mask.any():
            raise ValueError(f"{self.name}: the grid holds no instant of full disturbance")
        return mask

    @property
    def window(self) -> tuple[float, float]:
        """The metric window: the whole run including its settling tail, where withdrawal overshoots show."""
        return (0.0, self.run_s)

    def disturbance_level(self, tau: np.ndarray) -> np.ndarray:
        """The disturbance against time after its start, 0..1 (fan throttle, or plate coverage of the
        rotor: 0 with the plate out, 1 fully in), for the figures' overlay."""
        us = np.round(np.asarray(tau) * 1e6).astype(np.int64)
        return _levels(self.disturbance, self._params.tobytes(), us.tobytes()).copy()


@lru_cache(maxsize=8)
def _levels(disturbance: str, params: bytes, us: bytes) -> np.ndarray:
    """Protocol.disturbance_level of the disturbance's parameters at the instants `us` (int64), kept
    per parameters and instants: each flight of a sweep's point checks and analyses the same grid
    (the plate's ~1.6 ms of compiled calls one by one, twice a task). The fan's schedule as Python
    (fan_params: the compiled schedule's values)."""
    p, instants = np.frombuffer(params).copy(), np.frombuffer(us, dtype=np.int64)  # writeable, as the compiled calls take it
    if disturbance == "fan":
        return np.array([fan_params.schedule_throttle(p, u) for u in instants])
    from sitl.environment import plate

    lead = np.array([plate.plate_lead_offset(p, u) for u in instants])
    return (lead - p[plate.P_S0]) / (p[plate.P_S1] - p[plate.P_S0])


PROTOCOLS: dict[str, Protocol] = {
    p.name: p
    for p in (
        Protocol("rotor-in-fan", "single-rotor", "fan", "below-rotor0", flight=False, net_thrust=False, open_loop=True),
        Protocol("single-rotor-inflow", "single-rotor", "fan", "below-rotor0", flight=False, net_thrust=False),
        Protocol("seesaw-inflow", "seesaw", "fan", "below-rotor0", flight=False, net_thrust=True),
        Protocol("seesaw-crosswind", "seesaw", "fan", "crosswind-rotor0", flight=False, net_thrust=True),
        Protocol("seesaw-ground-effect", "seesaw", "plate", None, flight=False, net_thrust=True),
        Protocol("hover-over-fan", "quad", "fan", "below-quad", flight=True, net_thrust=False),
    )
}


def get(name: str) -> Protocol:
    try:
        return PROTOCOLS[name]
    except KeyError:
        raise ValueError(f"{name!r}: no such trial ({', '.join(PROTOCOLS)}, all)") from None

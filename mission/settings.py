"""`trial --set KEY=VALUE`: one run's changes to the world's constants and the flight stack's parameters.

A key with a dot is a world constant by its parameter-file key ("<file>.<dotted.key>", as
World(overrides=...) takes it: "rotor.vrs.loss", "fan.jet.test_speed", "single_rotor.pivot.viscous");
an UPPER_SNAKE name is a flight-stack parameter (ParamTable: ATT_P_P, TFB_FILT_HZ, SIM_WIND_TURB...).
Everything is checked against every vehicle the run flies before anything flies, by the same
checks the world and the parameter table apply, so a typo or an out-of-range value is refused
with its key and nothing runs. The fan schedule (`fan.schedule.*`) and the plate cycle
(`plate.motion.*`) may be changed too: the trial's timeline follows them (Protocol.with_world), and
a change the timeline cannot follow (a run that does not end on the 100 ms start slot, no settled
air before the disturbance to measure against) is refused the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

# parameters the trial script itself drives: a --set of them would be overwritten or break the timeline
SCRIPT_PARAMS = ("TFB_ENABLE", "SIM_HOLD_AT", "SIM_ACK_LEAD", "SIM_FAN_SEQ", "SIM_PLATE_SEQ", "SIM_FAN_POS", "SIM_FAN_THR")
# the open-loop trial pins the thrust loop's output to its fixed command with these
OPEN_LOOP_PARAMS = ("TFB_OUT_MIN", "TFB_OUT_MAX")


class SettingsError(ValueError):
    """A --set key that no parameter file or table knows, or a value it refuses."""


@dataclass(frozen=True)
class Settings:
    world: dict = field(default_factory=dict)  # World(overrides=...): {"<file>.<dotted.key>": value}
    params: dict = field(default_factory=dict)  # flight-stack parameters: {NAME: value}

    def cli(self) -> list[str]:
        """The world overrides as `flightstack sitl --set` arguments (the parameters go over MAVLink)."""
        out: list[str] = []
        for k, v in self.world.items():
            out += ["--set", f"{k}={v!r}"]
        return out


def parse(assignments: list[str]) -> Settings:
    """KEY=VALUE strings (values as TOML numbers or arrays) into world overrides and parameters."""
    from sitl.config.loader import parse_assignment

    world: dict = {}
    params: dict = {}
    for text in assignments:
        try:
            key, value = parse_assignment(text)
        except ValueError as e:
            raise SettingsError(f"--set {e}") from None
        if "." in key:
            world[key] = value
        elif key.isupper():
            if not isinstance(value, (int, float)):
                raise SettingsError(f"--set {text!r}: a flight-stack parameter takes one number")
            params[key] = value
        else:
            raise SettingsError(f"--set {text!r}: expected <file>.<key> (a world constant) or an UPPER_SNAKE parameter name")
    return Settings(world, params)


# what passed check(): a sweep's worker checks every task's point before it flies it (mission.trial
# run_trials), the same few points over and over, each a World built (~2.5 % of a run's CPU). The
# key holds the shipped parameter files' texts, so a file changed on disk is checked anew.
_passed: set = set()


def _key(settings: Settings, trials: list[str]) -> tuple:
    import sitl.config

    files = tuple((f.name, f.read_text()) for f in sorted(Path(sitl.config.__file__).parent.glob("*.toml")))
    return tuple(trials), repr(sorted(settings.world.items())), repr(sorted(settings.params.items())), files


def check(settings: Settings, trials: list[str]) -> None:
    """Refuse what any of the named trials' runs would refuse: a parameter the script drives, a value
    the parameter table or the world's files refuse, or a fan schedule / plate cycle the trial's
    timeline cannot follow (mission.script, mission.analysis). What passed once passes at once."""
    key = _key(settings, trials)
    if key in _passed:
        return
    _check(settings, trials)
    _passed.add(key)


def _check(settings: Settings, trials: list[str]) -> None:
    from mission import analysis, protocols, script
    from sitl.config import ConfigError

    for trial in trials:
        p = protocols.get(trial)
        driven = SCRIPT_PARAMS + (OPEN_LOOP_PARAMS if p.open_loop else ())
        for name in settings.params:
            if name in driven:
                raise SettingsError(f"--set {name}: the trial script sets it itself")
        # the vehicle's table and the World only for a change to check: importing them (sitl.process,
        # sitl.world: ~1.5 s) held up a trial with no --set before its vehicles started
        if settings.params:
            from flightstack.params import ParamError
            from sitl.process import make_params

            try:
                make_params(p.vehicle).update(settings.params)
            except ParamError as e:
                raise SettingsError(f"--set for {trial} ({p.vehicle}): {e}") from None
        try:
            if settings.world:  # the world's own files are checked in its tests: only changes need a build
                from sitl.world import World

                World(p.vehicle, seed=0, lock_level=p.lock_level, overrides=settings.world)
            timeline = p.with_world(settings.world)
            script.check_timeline(timeline)
            analysis.check_windows(timeline)
        except (ConfigError, ValueError) as e:
            raise SettingsError(f"--set for {trial} ({p.vehicle}): {e}") from None

"""One sweep point: mission.trial.run_trial (a --direct trial of one seed, every controller sharing
it) with the point's settings, keyed as `flightstack trial --set` keys them (mission.settings).
A point may change the fan schedule or the plate cycle: the trial's timeline follows it.
"""

from __future__ import annotations


def _settings(settings: dict[str, float]):
    from mission.settings import Settings

    return Settings({k: v for k, v in settings.items() if "." in k}, {k: v for k, v in settings.items() if "." not in k})


def check(trial: str, settings: dict[str, float]) -> None:
    """ValueError naming the problem if the trial cannot fly with these settings; flies nothing."""
    from mission.settings import SettingsError, check as check_settings

    for key in settings:
        if "." not in key and not key.isupper():
            raise SettingsError(f"{key}: expected <file>.<key> (a world constant) or an UPPER_SNAKE parameter name")
    check_settings(_settings(settings), [trial])


def problems(trial: str, items: list[tuple[str, float]]) -> list[str | None]:
    """check()'s verdict on each setting alone, in order: None where the trial can fly with it, else
    the problem (a sweep's spec checks every distinct value of every key in one call, on a worker)."""
    out: list[str | None] = []
    for key, value in items:
        try:
            check(trial, {key: value})
            out.append(None)
        except ValueError as e:
            out.append(str(e))
    return out


def fly(trial: str, controllers: tuple[str, ...], seed: int, runs: int, settings: dict[str, float]) -> dict:
    """The trial's summary (summary.json's content) at this point and seed."""
    from mission.trial import run_trial

    s = _settings(settings)
    return run_trial(trial, controllers, runs, seed, overrides=s.world, params=s.params, direct=True)

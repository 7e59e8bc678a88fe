"""A sweep's worker checks each task's point before flying it (mission.trial.run_trials): a point
that passed is not checked again (no World built), unless a parameter file changed; a refused one
is refused every time."""

import pathlib

import pytest

import sitl.world
from mission import settings

TRIALS = ["hover-over-fan"]


@pytest.fixture
def worlds(monkeypatch):
    """The Worlds the checks build, counted; the memo emptied before and after."""
    built = []
    world = sitl.world.World

    def counted(*a, **k):
        built.append(k.get("overrides"))
        return world(*a, **k)

    monkeypatch.setattr(sitl.world, "World", counted)
    monkeypatch.setattr(settings, "_passed", set())
    return built


def test_a_point_that_passed_is_not_checked_again(worlds):
    s = settings.Settings({"fan.jet.test_speed": 6.25})
    settings.check(s, TRIALS)
    settings.check(settings.Settings({"fan.jet.test_speed": 6.25}), TRIALS)
    assert worlds == [{"fan.jet.test_speed": 6.25}]
    settings.check(settings.Settings({"fan.jet.test_speed": 7.0}), TRIALS)  # another point: its own check
    assert len(worlds) == 2


def test_a_changed_parameter_file_is_checked_anew(worlds, monkeypatch):
    s = settings.Settings({"fan.jet.test_speed": 6.25})
    settings.check(s, TRIALS)
    read = pathlib.Path.read_text

    def edited(self, *a, **k):  # fan.toml as if edited on disk (a comment: the same values)
        return read(self, *a, **k) + ("\n# edited\n" if self.name == "fan.toml" else "")

    monkeypatch.setattr(pathlib.Path, "read_text", edited)
    settings.check(s, TRIALS)
    assert len(worlds) == 2


def test_a_refused_point_is_refused_every_time(worlds):
    bad = settings.Settings({"fan.jet.test_speed": -1.0})
    for _ in range(2):
        with pytest.raises(settings.SettingsError, match="test_speed"):
            settings.check(bad, TRIALS)
    assert len(worlds) == 2

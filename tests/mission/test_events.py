"""Disturbance starts parsed from the SITL's STATUSTEXT announcements."""

from mission.events import disturbance_starts


def test_fan_and_plate_announcements_in_order_without_repeats():
    texts = [
        (0, "Arming motors"),
        (1, "fan schedule started at t_us=18000000"),
        (2, "fan schedule started at t_us=18000000"),  # a repeat of the same instant
        (3, "plate cycle x10 started at t_us=51000000"),
        (4, "fan schedule stopped"),
    ]
    assert disturbance_starts(texts) == [18_000_000, 51_000_000]


def test_other_texts_are_not_starts():
    assert disturbance_starts([(0, "Mode GUIDED"), (1, "PreArm: mocap not fresh t_us=5")]) == []

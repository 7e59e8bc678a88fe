"""flightstack.mavlink.streams: which messages are due at each 10 ms frame, in which order."""

from __future__ import annotations

from flightstack.mavlink.streams import DEFAULT_INTERVAL_US, Streams

FRAME_US = 10_000


def _trial_streams(t_us: int = 0) -> Streams:
    """The streams a trial leaves on: every default one off but these (mission/trial_vehicle.py)."""
    s = Streams()
    for name in DEFAULT_INTERVAL_US:
        s.set_interval(name, -1, t_us)
    for name, interval in (("ATTITUDE", 10_000), ("LOCAL_POSITION_NED", 10_000), ("NAMED_VALUE_FLOAT", 40_000),
                           ("POSITION_TARGET_LOCAL_NED", 100_000), ("HEARTBEAT", 1_000_000)):
        s.set_interval(name, interval, t_us)
    return s


def test_rates_and_order_over_two_seconds():
    s = _trial_streams()
    due = {t: s.due(t) for t in range(0, 2_000_000, FRAME_US)}
    counts = {name: sum(name in d for d in due.values()) for name in DEFAULT_INTERVAL_US}
    assert counts == {**dict.fromkeys(DEFAULT_INTERVAL_US, 0), "ATTITUDE": 200, "LOCAL_POSITION_NED": 200,
                      "NAMED_VALUE_FLOAT": 50, "POSITION_TARGET_LOCAL_NED": 20, "HEARTBEAT": 2}
    # on their own grids of simulated time, in the defaults' order within a frame
    assert due[0] == ["HEARTBEAT", "ATTITUDE", "LOCAL_POSITION_NED", "POSITION_TARGET_LOCAL_NED", "NAMED_VALUE_FLOAT"]
    assert due[40_000] == ["ATTITUDE", "LOCAL_POSITION_NED", "NAMED_VALUE_FLOAT"]
    assert due[50_000] == ["ATTITUDE", "LOCAL_POSITION_NED"]
    assert due[1_000_000][0] == "HEARTBEAT"


def test_a_stream_turned_on_later_starts_on_its_grid_and_off_stops():
    s = _trial_streams()
    for t in range(0, 250_000, FRAME_US):
        s.due(t)
    s.set_interval("SYS_STATUS", 100_000, 255_000)  # asked between frames: first due at 300 ms
    s.set_interval("ATTITUDE", -1, 255_000)
    due = {t: s.due(t) for t in range(260_000, 520_000, FRAME_US)}
    assert [t for t, d in due.items() if "SYS_STATUS" in d] == [300_000, 400_000, 500_000]
    assert not any("ATTITUDE" in d for d in due.values())
    assert sum("LOCAL_POSITION_NED" in d for d in due.values()) == 26


def test_after_a_gap_a_stream_is_due_once_then_keeps_its_interval():
    s = _trial_streams()
    assert "NAMED_VALUE_FLOAT" in s.due(0)
    assert s.due(1_005_000).count("NAMED_VALUE_FLOAT") == 1  # a second without frames: one message, no burst
    due = [t for t in range(1_015_000, 1_200_000, FRAME_US) if "NAMED_VALUE_FLOAT" in s.due(t)]
    assert due == [1_045_000, 1_085_000, 1_125_000, 1_165_000]

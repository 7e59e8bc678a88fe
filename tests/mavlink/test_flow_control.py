"""SIM_ACK_LEAD, the SITL's flow control for a ground station that must read everything (a trial's):
off by default, so every client sees the ArduCopter it always saw; on, the clock waits SIM_ACK_LEAD
past the newest of its time stamps a station echoed in a TIMESYNC response, its links still served.
The vehicle's clock is read from its answers to TIMESYNC requests. The Sitl loop over the fakes."""

from __future__ import annotations

from mavlink_harness import until


def vehicle_time(gcs, token: int) -> int:
    gcs.mav.timesync_send(0, token)
    return gcs.wait("TIMESYNC", lambda m: m.ts1 == token and m.tc1 != 0).tc1 // 1000


def test_off_by_default_a_client_that_never_echoes_sees_the_clock_run(fake_vehicle, gcs):
    assert gcs.param("SIM_ACK_LEAD").param_value == 0.0
    tokens = iter(range(1, 10**6))
    until(lambda: vehicle_time(gcs, next(tokens)) > 3_000_000, "3 s of simulated time without an echo")


def test_on_the_clock_waits_for_the_echo_and_goes_on_one_lead_past_it(fake_vehicle, gcs):
    until(lambda: vehicle_time(gcs, 1) > 1_500_000, "1.5 s")
    assert gcs.set_param("SIM_ACK_LEAD", 0.5).param_value == 0.5
    held = vehicle_time(gcs, 2)  # nothing echoed yet (0), so it waits at once, where it is
    assert vehicle_time(gcs, 3) == held and vehicle_time(gcs, 4) == held
    gcs.mav.timesync_send(7, (held + 10_000) * 1000)  # an echo of a stamp it never sent: ignored
    assert vehicle_time(gcs, 5) == held
    gcs.mav.timesync_send(7, held * 1000)
    tokens = iter(range(6, 10**6))
    until(lambda: vehicle_time(gcs, next(tokens)) >= held + 500_000, "one lead past the echo")
    assert vehicle_time(gcs, 10**6) == held + 500_000
    gcs.set_param("SIM_ACK_LEAD", 0.0)  # off again: it runs on without echoes
    until(lambda: vehicle_time(gcs, next(tokens)) > held + 1_500_000, "1 s past the lead")

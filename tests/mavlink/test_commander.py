"""The commander as a pure state machine on the kinematic fake: set-point trajectory, pre-arm
checks, take-off / landing / RTL, failsafes, rigs. Simulated time only."""

from __future__ import annotations

import math

import pytest

from flightstack.commander.commander import CommandRefused, Commander
from flightstack.commander.geo import GeoOrigin
from flightstack.commander.modes import Mode
from flightstack.commander.sticks import sticks_from_pwm
from flightstack.commander.trajectory import Carrot, Lead, Limits, lead, same_bits, shape
from mavlink_fakes import FRAME_US, FakeFC, FakeWorld
from mavlink_harness import HOME, fake_params


class Rig:
    """Commander + fake controller + kinematic world, stepped frame by frame."""

    def __init__(self, vehicle: str = "quad") -> None:
        self.params = fake_params()
        self.fc = FakeFC(self.params, 4 if vehicle == "quad" else 2)
        self.world = FakeWorld()
        self.cmd = Commander(self.fc, self.params, vehicle, HOME)
        self.mocap = True
        self.run(0.1)

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds * 1e6 / FRAME_US))):
            t = self.world.t_us
            if self.mocap:
                for s in self.world.poll_mocap():
                    self.fc.on_mocap(s)
                    self.cmd.on_mocap(t)
            self.cmd.step(t)
            self.world.advance(self.fc)

    def airborne(self, alt: float = 1.0) -> None:
        self.cmd.set_mode(Mode.GUIDED)
        self.cmd.arm()
        self.cmd.takeoff(alt)
        self.run(4.0)
        assert self.world.position[2] == pytest.approx(-alt, abs=0.02)

    def texts(self) -> str:
        return "\n".join(t for _, t in self.cmd.texts)


LIM = Limits(speed_xy=1.0, speed_up=0.5, speed_dn=0.2, accel_xy=2.0, accel_z=1.0)


def test_carrot_accelerates_cruises_at_the_limits_and_stops_on_the_goal_without_passing():
    c = shape(Carrot((0.0, 0.0, 0.0)), 0.01, LIM, goal=(3.0, 4.0, -1.0))
    assert c.accel[0] == pytest.approx(2.0 * 0.6) and c.accel[2] == pytest.approx(-1.0)  # the accel limits
    path = [c]
    for _ in range(1000):
        path.append(shape(path[-1], 0.01, LIM, goal=(3.0, 4.0, -1.0)))
    speeds = [math.hypot(p.velocity[0], p.velocity[1]) for p in path]
    assert max(speeds) == pytest.approx(1.0) and min(p.velocity[2] for p in path) == pytest.approx(-0.5)
    assert path[-1].position == pytest.approx((3.0, 4.0, -1.0), abs=1e-9)
    assert path[-1].velocity == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert all(0.0 <= p.position[0] <= 3.0 and -1.0 <= p.position[2] <= 0.0 for p in path)  # never past the goal
    assert max(abs(b.velocity[0] - a.velocity[0]) / 0.01 for a, b in zip(path, path[1:])) <= 2.0 * 0.6 + 1e-9
    assert max(abs(b.velocity[2] - a.velocity[2]) / 0.01 for a, b in zip(path, path[1:])) <= 1.0 + 1e-9


def test_a_held_carrot_ends_in_a_short_cycle_of_shape_that_the_commander_recognises():
    """Toward a goal the carrot halves the last distance each frame until the steps no longer resolve:
    it then cycles through two carrots (bit for bit), off the goal by less than a step resolves. The
    commander recognises the cycle and keeps its carrots without calling shape (Commander._shaped);
    every frame of a take-off and hold its carrot is what shape gives on the last one, to the bit."""
    path = [Carrot((0.0, 0.0, 0.0))]
    for _ in range(3000):
        path.append(shape(path[-1], 0.01, LIM, goal=(3.0, 4.0, -1.0)))
    a, b = path[-2], path[-1]
    assert same_bits(shape(b, 0.01, LIM, goal=(3.0, 4.0, -1.0)), a) and not same_bits(a, b)
    assert b.position != (3.0, 4.0, -1.0) and b.position == pytest.approx((3.0, 4.0, -1.0), abs=1e-12)
    assert not same_bits(Carrot((0.0, 0.0, 0.0)), Carrot((-0.0, 0.0, 0.0)))  # == alone would say equal
    r = Rig()
    r.cmd.set_mode(Mode.GUIDED)
    r.cmd.arm()
    r.cmd.takeoff(1.0)
    calls = 0
    for _ in range(1000):  # 10 s: the climb, then the hold
        before, lim = r.cmd._carrot, r.cmd._limits()
        memo = list(r.cmd._memo)
        r.run(0.01)
        if before is not None:
            assert same_bits(r.cmd._carrot, shape(before, 0.01, lim, r.cmd.goal, None))
            calls += r.cmd._memo != memo  # shape was called (its result remembered)
    assert calls < 450, calls  # the hold's frames called none (387 here)


def test_lead_gives_the_pid_loop_the_paths_acceleration():
    """A double integrator under the position loop's PID law follows the shaped path with the
    lead (no overshoot), and overshoots without it: the reason the lead exists."""
    kp, ki, kd = 6.75, 3.375, 4.5  # the quad's z gains: (s + 1.5)^3

    def fly(with_lead: bool) -> float:
        c, ld, p, v, integ, top = Carrot((0.0, 0.0, 0.0)), Lead(), 0.0, 0.0, 0.0, 0.0
        for _ in range(1200):
            c = shape(c, 0.01, LIM, goal=(0.0, 0.0, -1.0))
            ld = lead(ld, c.accel, 0.01, (kp,) * 3, (ki,) * 3)
            r = c.position[2] + (ld.delta[2] if with_lead else 0.0)
            integ += ki * (r - p) * 0.01
            a = kp * (r - p) + integ - kd * (v - c.velocity[2])
            v += a * 0.01
            p += v * 0.01
            top = min(top, p)
        assert p == pytest.approx(-1.0, abs=2e-3)
        return -1.0 - top  # overshoot above the goal, m

    assert fly(True) < 0.005
    assert fly(False) > 0.03


def test_geo_origin_round_trip_and_the_one_rule_for_missing_values():
    lat, lon, alt = HOME.to_global((10.0, -5.0, -2.0))
    assert HOME.to_ned(lat, lon, alt, None, (0.0, 0.0, 0.0)) == pytest.approx((10.0, -5.0, -2.0), abs=1e-6)
    assert HOME.to_ned(lat, lon, 3.0, -0.5, (0.0, 0.0, 0.0))[2] == pytest.approx(-3.5)  # relative to home z
    here = (1.0, 2.0, -3.0)
    assert HOME.to_ned(0.0, 0.0, 2.0, -0.5, here) == pytest.approx((1.0, 2.0, -2.5))  # a mission item's "here"
    assert HOME.point(0.0, 0.0, 2.0, None)[0] < -5e6  # commands and set-points: 0 N 0 E, no "here"
    for bad in ((math.nan, math.nan, 1.0), (math.nan, lon, 1.0), (lat, lon, math.nan), (91.0, lon, 1.0),
                (lat, math.inf, 1.0)):
        with pytest.raises(ValueError):
            HOME.point(*bad, None)
    with pytest.raises(ValueError):
        HOME.to_ned(0.0, 0.0, math.nan, None, here)
    with pytest.raises(ValueError):
        GeoOrigin(91.0, 0.0, 0.0)


def test_prearm_checks_refuse_with_reasons():
    r = Rig()
    r.mocap = False
    r.run(1.0)
    with pytest.raises(CommandRefused, match="no mocap") as e:
        r.cmd.arm()
    assert e.value.temporary
    r.mocap = True
    r.run(0.1)
    r.cmd.set_loadcell_health(2, False)
    with pytest.raises(CommandRefused, match="load cell 2"):
        r.cmd.arm()
    assert r.fc.healthy[2] is False
    r.cmd.set_loadcell_health(2, True)
    r.cmd.set_mode(Mode.AUTO)
    with pytest.raises(CommandRefused, match="AUTO does not allow arming"):
        r.cmd.arm()
    assert not r.fc.armed
    r.cmd.arm(force=True)  # ArduPilot's force-arm skips the checks
    assert r.fc.armed


def test_takeoff_hold_and_land_with_auto_disarm():
    r = Rig()
    with pytest.raises(CommandRefused, match="GUIDED"):
        r.cmd.takeoff(1.0)
    r.cmd.set_mode(Mode.GUIDED)
    with pytest.raises(CommandRefused, match="not armed"):
        r.cmd.takeoff(1.0)
    r.cmd.arm()
    for bad in (math.nan, -1.0, 1e6):
        with pytest.raises(CommandRefused):
            r.cmd.takeoff(bad)
    r.cmd.takeoff(1.0)
    r.run(1.0)
    assert r.cmd.setpoint.velocity[2] == pytest.approx(-r.params["CMD_SPEED_UP"])  # climbing at the limit
    r.run(3.5)
    assert not r.cmd.on_ground() and not r.cmd.taking_off
    with pytest.raises(CommandRefused, match="already flying"):
        r.cmd.takeoff(2.0)
    with pytest.raises(CommandRefused, match="in flight"):
        r.cmd.disarm()
    r.cmd.set_mode(Mode.LAND)
    r.run(6.0)
    assert not r.fc.armed and r.cmd.on_ground()
    assert "Landed: disarming" in r.texts()


def test_rtl_climbs_returns_and_lands_at_home():
    r = Rig()
    r.airborne(0.5)
    r.cmd.goto((2.0, 1.0, -0.5))
    r.run(8.0)
    r.cmd.set_mode(Mode.RTL)
    lowest = 0.0
    for _ in range(200):
        r.run(0.1)
        lowest = min(lowest, r.world.position[2])
        if not r.fc.armed:
            break
    assert lowest == pytest.approx(-r.params["CMD_RTL_ALT"], abs=0.03)  # climbed to RTL altitude first
    assert math.hypot(*r.world.position[:2]) < 0.05 and not r.fc.armed


@pytest.mark.parametrize("action, mode", [(1, Mode.RTL), (5, Mode.LAND), (0, Mode.GUIDED)])
def test_gcs_failsafe(action, mode):
    r = Rig()
    r.params.set("FS_GCS_ENABLE", action)
    r.cmd.on_gcs_heartbeat(r.world.t_us)
    r.airborne()
    r.run(r.params["FS_GCS_TIMEOUT"] + 0.5)  # no more heartbeats
    assert r.cmd.mode is mode
    assert ("GCS failsafe" in r.texts()) == bool(action)


def test_mocap_loss_in_flight_lands():
    r = Rig()
    r.airborne()
    r.mocap = False
    r.run(r.params["FS_EKF_TIMEOUT"] + 0.1)
    assert r.cmd.mode is Mode.LAND
    assert "EKF failsafe" in r.texts()


def test_rigs_fly_stabilize_only():
    r = Rig("seesaw")
    with pytest.raises(CommandRefused, match="not available"):
        r.cmd.set_mode(Mode.GUIDED)
    r.cmd.arm()  # no mocap or level check on a rig
    r.run(0.1)
    sp = r.fc.attitude_setpoint
    assert (sp.roll, sp.pitch, sp.thrust) == (0.0, 0.0, r.params["ATT_THR_DEF"])
    assert r.fc.position_setpoint is None


@pytest.mark.parametrize("mode", [Mode.LOITER, Mode.POSHOLD, Mode.BRAKE, Mode.ALT_HOLD])
def test_hold_modes_stop_where_they_are_entered(mode):
    r = Rig()
    r.airborne()
    r.cmd.goto((3.0, 0.0, -1.0))
    r.run(2.0)  # half-way, moving at CMD_SPEED_XY
    x = r.world.position[0]
    assert 0.5 < x < 2.5
    r.cmd.set_mode(mode)
    r.run(3.0)
    assert r.world.position[0] == pytest.approx(x, abs=0.15)  # stopped near the entry point, not at 3 m
    with pytest.raises(CommandRefused, match="GUIDED"):
        r.cmd.goto((0.0, 0.0, -1.0))


def test_guided_velocity_set_point_lapses_after_3_s():
    r = Rig()
    r.airborne()
    r.cmd.fly_velocity((0.4, 0.0, 0.0))
    r.run(2.0)
    assert r.cmd.setpoint.velocity[0] == pytest.approx(0.4)
    r.run(2.0)  # no new set-point: after 3 s the vehicle holds
    x = r.world.position[0]
    r.run(2.0)
    assert r.cmd.setpoint.velocity[0] == pytest.approx(0.0, abs=1e-6)
    assert r.world.position[0] == pytest.approx(x, abs=0.05)
    with pytest.raises(CommandRefused):
        r.cmd.fly_velocity((math.nan, 0.0, 0.0))


def test_euler_to_quaternion_matches_the_zyx_convention():
    from flightstack.mavlink.telemetry import euler_to_quat

    h = math.sqrt(0.5)
    assert euler_to_quat(0.0, 0.0, math.pi / 2) == pytest.approx((h, 0.0, 0.0, h))
    assert euler_to_quat(math.pi / 2, 0.0, 0.0) == pytest.approx((h, h, 0.0, 0.0))
    assert euler_to_quat(0.0, math.pi / 2, 0.0) == pytest.approx((h, 0.0, h, 0.0))
    # yaw 90 deg, then pitch 30 deg nose-up: the body x axis points east and up (NED z < 0)
    w, x, y, z = euler_to_quat(0.0, math.radians(30), math.pi / 2)
    nose = (1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y))
    assert nose == pytest.approx((0.0, math.cos(math.radians(30)), -0.5), abs=1e-12)


def test_sticks_in_stabilize_lean_yaw_and_set_the_collective():
    r = Rig()
    r.cmd.arm()
    hover = r.params["POS_MASS"] * r.params["EST_GRAVITY"]
    full = 4 * r.params["MIX_T_MAX"]
    r.cmd.set_sticks(sticks_from_pwm(2000, 1500, 1500, 1500), r.world.t_us)
    r.run(0.1)
    sp = r.fc.attitude_setpoint
    assert (sp.roll, sp.pitch, sp.thrust) == pytest.approx((r.params["POS_TILT_MAX"], 0.0, hover))  # mid: hover
    r.cmd.set_sticks(sticks_from_pwm(1510, 1500, 2000, 2000), r.world.t_us)  # 10 us: inside the dead zone
    yaw0 = r.cmd._yaw
    r.run(0.5)
    sp = r.fc.attitude_setpoint
    assert (sp.roll, sp.thrust) == pytest.approx((0.0, full))
    assert sp.yaw - yaw0 == pytest.approx(math.radians(r.params["CMD_PILOT_YRATE"]) * 0.5, rel=0.05)
    r.cmd.set_sticks(sticks_from_pwm(None, None, 1250, None), r.world.t_us)
    r.run(0.1)
    assert r.fc.attitude_setpoint.thrust == pytest.approx(hover / 2)


def test_rc_override_lapses_after_its_timeout_and_a_quad_in_flight_lands():
    r = Rig()
    r.cmd.arm()
    r.cmd.set_sticks(sticks_from_pwm(1500, 1500, 1500, 1500), r.world.t_us)
    r.world.position = (0.0, 0.0, -1.0)  # the kinematic fake does not fly STABILIZE: put it in the air
    r.run(r.params["CMD_RC_TIMEOUT"] - 0.1)
    assert r.cmd.mode is Mode.STABILIZE and r.cmd.sticks is not None
    r.run(0.2)
    assert r.cmd.sticks is None and r.cmd.mode is Mode.LAND
    assert "RC override lost in flight: LAND" in r.texts()


def test_velocity_set_points_over_the_limits_are_announced_once_per_run():
    r = Rig()
    r.airborne()
    for _ in range(5):
        r.cmd.fly_velocity((2.0, 0.0, 0.0))
        r.run(0.1)
    assert r.cmd.setpoint.velocity[0] == pytest.approx(r.params["CMD_SPEED_XY"])  # capped
    r.cmd.fly_velocity((0.1, 0.0, 0.0))
    r.cmd.fly_velocity((0.0, 0.0, -3.0))  # over CMD_SPEED_UP: a new run of capped set-points
    assert r.texts().count("velocity set-point capped") == 2


def test_a_mission_items_here_is_the_last_target_reached_not_the_estimate():
    """ArduCopter's do_nav_wp default location: lat = lon = 0 after a reached waypoint is that
    waypoint's target, wherever within the radius the vehicle was when it arrived (#21)."""
    from flightstack.commander.executor import MissionExecutor
    from flightstack.commander.mission import Frame, HomeItem, Nav, NavItem, Target

    home = (0.0, 0.0, 0.0)
    items = [HomeItem(), NavItem(Nav.WAYPOINT, Target(Frame.LOCAL, 1.0, 0.0, -1.0)),
             NavItem(Nav.WAYPOINT, Target(Frame.RELATIVE, 0.0, 0.0, 2.0))]
    ex = MissionExecutor(items, HOME, home)
    ex.start(1, (0.0, 0.0, -1.0))
    arrived = (1.08, 0.05, -1.02)  # within CMD_WP_RADIUS of (1, 0, -1)
    leg = ex.update(1_000_000, arrived, False, 0.1)
    assert ex.current == 2
    assert leg.target == pytest.approx((1.0, 0.0, -2.0))  # north, east of the last target; 2 m above home
    fresh = MissionExecutor(items[:1] + items[2:], HOME, home)
    fresh.start(1, arrived)  # no target yet: where the leg starts
    assert fresh.leg.target == pytest.approx((1.08, 0.05, -2.0))

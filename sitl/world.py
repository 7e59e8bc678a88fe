"""World: one vehicle (quad, dual see-saw, single-rotor rig), its environment and its sensors.

Contract (for sitl/lockstep.py and the flight stack; see docs/architecture.md "The fast path"):

    w = World(vehicle, seed, lock_level=False, loadcell="column", overrides=None)
        vehicle   "quad" | "seesaw" | "single-rotor"
        seed      int; every generator is spawned from numpy SeedSequence(seed): same seed ->
                  bit-identical trace, different seed -> different trace
        lock_level  rigs only: hold the beam at 0 rad (the paper's open-loop thrust measurements)
        loadcell  "beam" (CE08685) | "column" (DYZ-100) parameter set
        overrides {"<file>.<dotted.key>": value} applied on top of the shipped parameter files
    w.n_rotors                       4 for the quad, 2 for the see-saw, 1 for the single-rotor rig
    w.kernel                         tuple of numpy arrays (state, parameters, environment, sensors,
                                     pre-drawn noise); same structure for every vehicle (one compile)
    world_tick(kernel, throttle, t_us, loadcell_out) -> bool    (compiled, module-level)
        throttle      float64[n_rotors], ESC command 0..1 (clipped)
        t_us          int, the world's time on entry (== w.t_us); the tick integrates
                      [t_us, t_us + 1000) and leaves the world at t_us + 1000
        loadcell_out  float64[n_rotors]; when a load-cell conversion round k with stamp
                      (k * 1_000_000) // 320 <= t_us + 1000 became due, it is written here
                      (N, tared, positive = rotor pulling up) and the call returns True
    w.sync()                         after running world_tick from compiled code, call once per
                                     frame (at most every 1000 ticks): refills noise blocks and
                                     collects the sensor samples the compiled ticks produced
    w.advance(n_ticks, throttle)     the plant alone: n ticks of world_tick at constant throttle
    w.t_us                           current world time, integer us
    w.poll_imu() -> list[ImuSample]          samples whose stamp + latency <= w.t_us, not yet polled
    w.poll_mocap() -> list[MocapSample]      (dropped frames never appear)
    w.poll_power() -> list[PowerSample]
    w.poll_loadcell() -> list[LoadCellSample]   same rule, for logging; the fast path uses
                                                loadcell_out
    w.truth() -> Truth                 frozen: t_us, position, velocity (NED), q, roll, pitch, yaw,
                                       rates (FRD), rotor_speed, rotor_thrust, bus_voltage,
                                       bus_current
    Environment knobs (the SITL maps SIM_ parameters onto them):
    w.set_fan_throttle(pct)            0..100 %, constant
    w.start_fan_schedule()             the paper's ascending-then-descending step schedule, from now
    w.set_fan_placement(name)          "below-rotor0" | "below-quad" | "crosswind-rotor0"
    w.start_plate_cycle(repetitions)   the paper's moving ground-effect plate, from now
    w.set_wind(speed, dir_deg, turbulence)   steady wind from dir_deg (compass, from) + Dryden

Frames and units: NED world (ground plane z = 0), FRD body, quaternion (w, x, y, z) body -> NED,
SI units, integer-us time. Rig pitch is the beam angle about body y, positive when the +x end rises.
"""

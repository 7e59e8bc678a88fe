"""Wall time of the README's main job: `flightstack trial hover-over-fan` with its defaults
(10 runs per controller, both controllers, over MAVLink). Target (issue 19): under 20 s warm on 2 cores.

    python bench/trial.py            the main job; last line `wall_s=<seconds>`
    python bench/trial.py --all N    also `trial all --runs N` with --workers 1 and 2; last line
                                     `speedup=<workers-1 time / workers-2 time>`
    python bench/trial.py --direct N instead: N runs of hover-over-fan (thrust feedback) in this
                                     process (mission.direct_vehicle), the way a sweep flies them;
                                     splits its CPU time into the lockstep frames (the closed loop
                                     of bench/closed_loop.py, the sensor intake and the supervisor:
                                     commander, MAVLink input) and the runner around them (the vehicle's load-cell
                                     health and telemetry events, the trial's recorder);
                                     last line `runner_share=<the runner's fraction>` without
                                     the bench's own clocks (~1 us a call, 8 a frame, ~3 of them
                                     in the runner's time: taken off both)
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time


def timed(args: list[str]) -> float:
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "flightstack", "trial", *args, "--out", out, "--quiet"], check=True)
        return time.perf_counter() - t0


def direct(runs: int) -> None:
    from flightstack.scheduler import FRAME_US
    from mission.trial import Job, fly_job
    from sitl import lockstep
    from sitl.lockstep import Lockstep
    from sitl.process import Sitl

    inside = [0, 0.0, 0.0, 0.0]  # frames, wall and CPU seconds inside Lockstep.step_frame, CPU inside Sitl.step
    parts = {"run_frame": 0.0, "intake": 0.0}  # CPU inside the frame: the compiled closed loop, the sensor intake
    step_frame, sitl_step, run_frame, deliver = Lockstep.step_frame, Sitl.step, lockstep.run_frame, Lockstep._deliver

    def timed_part(key, f):
        def timed(*args):
            c0 = time.process_time()
            ok = f(*args)
            parts[key] += time.process_time() - c0
            return ok

        return timed

    def timed_frame(self) -> None:
        t0, c0 = time.perf_counter(), time.process_time()
        step_frame(self)
        inside[0] += 1
        inside[1] += time.perf_counter() - t0
        inside[2] += time.process_time() - c0

    def timed_step(self) -> None:
        c0 = time.process_time()
        sitl_step(self)
        inside[3] += time.process_time() - c0

    with tempfile.TemporaryDirectory() as out:
        fly_job(Job("hover-over-fan", "thrust", 1, 1, True, out), lambda k: None)  # warm-up: numba cache, imports
        Lockstep.step_frame, Sitl.step = timed_frame, timed_step
        lockstep.run_frame, Lockstep._deliver = timed_part("run_frame", run_frame), timed_part("intake", deliver)
        t0, c0 = time.perf_counter(), time.process_time()
        fly_job(Job("hover-over-fan", "thrust", runs, 1, True, out), lambda k: None)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    frames, loop, loop_cpu, vehicle_cpu = inside
    sim_s = frames * FRAME_US * 1e-6
    print(f"hover-over-fan --direct, {runs} run(s): {sim_s:.1f} s simulated in {wall:.2f} s wall, {cpu:.2f} s CPU "
          f"({sim_s / wall:.1f}x real time)")
    print(f"per frame, CPU: {loop_cpu / frames * 1e6:.1f} us in the lockstep frame (with the commander and "
          f"MAVLink input as its supervisor), {(cpu - loop_cpu) / frames * 1e6:.1f} us in the runner around it "
          f"(load-cell health, telemetry events, the recorder)")
    rf, intake = parts["run_frame"] / frames * 1e6, parts["intake"] / frames * 1e6
    print(f"  in the frame: {rf:.1f} us the compiled closed loop (run_frame), {intake:.1f} us the sensor intake, "
          f"{loop_cpu / frames * 1e6 - rf - intake:.1f} us the supervisor (commander, MAVLink input, SIM_ knobs)")
    print(f"  the closed loop's share of the run: {parts['run_frame'] / cpu:.2f}")
    print(f"  around it: {(vehicle_cpu - loop_cpu) / frames * 1e6:.1f} us in the vehicle's own frame work around the loop "
          f"(sitl.process.Sitl.step: load-cell health, telemetry events), {(cpu - vehicle_cpu) / frames * 1e6:.1f} us in "
          f"the trial (mission.direct_vehicle: its recorder, the script)")
    clock_us = _process_time_cost() * 1e6
    print(f"  (these figures include the bench's own clock: process_time costs {clock_us:.1f} us a call here, "
          f"8 calls a frame: ~3 counted as the supervisor's, ~3 as the runner's, ~1 each in the closed loop and the intake)")
    runner_us = (cpu - loop_cpu) / frames * 1e6 - 3 * clock_us
    frame_us = cpu / frames * 1e6 - 8 * clock_us
    print(f"without the clocks: {frame_us:.1f} us a frame, {runner_us:.1f} of them the runner's (the figures above "
          f"less their calls)")
    print(f"runner_share (clocks included) {(cpu - loop_cpu) / cpu:.2f}")
    print(f"runner_share={runner_us / frame_us:.2f}")


def _process_time_cost(calls: int = 20_000) -> float:
    """s per time.process_time() call (a system call: ~1-2 us on a virtual machine)."""
    c0 = time.process_time()
    for _ in range(calls):
        time.process_time()
    return (time.process_time() - c0) / calls


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--all", type=int, metavar="RUNS", help="also time `trial all --runs RUNS` with 1 and 2 workers")
    ap.add_argument("--direct", type=int, metavar="RUNS", help="time RUNS in-process runs, frames against the runner")
    args = ap.parse_args()
    if args.direct is not None:
        direct(args.direct)
        return
    wall = timed(["hover-over-fan"])
    print(f"hover-over-fan, defaults, MAVLink: {wall:.1f} s (target < 20 s warm)")
    if args.all is None:
        print(f"wall_s={wall:.1f}")
        return
    one = timed(["all", "--runs", str(args.all), "--workers", "1"])
    two = timed(["all", "--runs", str(args.all), "--workers", "2"])
    print(f"all --runs {args.all}: {one:.1f} s with 1 worker, {two:.1f} s with 2")
    print(f"speedup={one / two:.2f}")


if __name__ == "__main__":
    main()

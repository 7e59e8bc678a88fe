"""Wall time of the README's main job: `flightstack trial hover-over-fan` with its defaults
(10 runs per controller, both controllers, over MAVLink). Target (issue 19): under 20 s warm on 2 cores.

    python bench/trial.py            the main job; last line `wall_s=<seconds>`
    python bench/trial.py --all N    also `trial all --runs N` with --workers 1 and 2; last line
                                     `speedup=<workers-1 time / workers-2 time>`
    python bench/trial.py --direct N instead: N runs of hover-over-fan (thrust feedback) in this
                                     process (mission.direct_vehicle), the way a sweep flies them;
                                     splits its CPU time into the frames flown one by one
                                     (Lockstep.step_frame: the closed loop of bench/closed_loop.py,
                                     the sensor intake and the supervisor: commander, SIM_ knobs),
                                     the quiet runs (sitl/quiet.py: those frames in one compiled
                                     call) and the runner around them (the vehicle's load-cell
                                     health and telemetry events, the trial's recorder and script);
                                     last line `runner_share=<the runner's fraction>` without
                                     the bench's own clocks (~1 us a call: 6 a frame one by one,
                                     ~1 of them in the runner's time, ~6 a quiet run, ~2 the runner's)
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
    from mission.trial import Job, fly_job
    from sitl import lockstep, quiet
    from sitl.lockstep import Lockstep

    # CPU seconds: inside Lockstep.step_frame (frames one by one), inside QuietFrames.run (quiet runs)
    # and its compiled run_quiet; frames one by one and quiet
    inside = {"frame": 0.0, "quiet": 0.0, "run_quiet": 0.0, "frames": 0, "quiet_frames": 0, "quiet_calls": 0}
    parts = {"run_frame": 0.0, "intake": 0.0}  # CPU inside a frame one by one: the compiled closed loop, the intake
    step_frame, run_frame, deliver = Lockstep.step_frame, lockstep.run_frame, Lockstep._deliver
    quiet_run, run_quiet, after_frame = quiet.QuietFrames.run, quiet.run_quiet, Lockstep.after_frame
    in_step = [False]

    def timed_after_frame(self) -> None:  # a quiet run's last frame: its tail (World.sync) is the frame's
        if in_step[0]:
            after_frame(self)
            return
        c0 = time.process_time()
        after_frame(self)
        inside["quiet"] += time.process_time() - c0

    def timed_step_frame(self) -> None:
        in_step[0] = True
        try:
            step_frame(self)
        finally:
            in_step[0] = False

    def timed(key, f, count=None):
        def timed(*args):
            c0 = time.process_time()
            out = f(*args)
            inside[key] += time.process_time() - c0
            if count == "frames":
                inside[count] += 1
            elif count is not None:  # QuietFrames.run: (frames flown whole, stop); a stop after the loop is its frame too
                inside[count] += out[0] + (out[1] == quiet.STOP_AFTER_LOOP)
                inside["quiet_calls"] += 1
            return out

        return timed

    def timed_part(key, f):
        def timed(*args):
            c0 = time.process_time()
            ok = f(*args)
            parts[key] += time.process_time() - c0
            return ok

        return timed

    with tempfile.TemporaryDirectory() as out:
        fly_job(Job("hover-over-fan", "thrust", 1, 1, True, out), lambda k: None)  # warm-up: numba cache, imports
        Lockstep.step_frame = timed("frame", timed_step_frame, "frames")
        Lockstep.after_frame = timed_after_frame
        quiet.QuietFrames.run, quiet.run_quiet = timed("quiet", quiet_run, "quiet_frames"), timed("run_quiet", run_quiet)
        lockstep.run_frame, Lockstep._deliver = timed_part("run_frame", run_frame), timed_part("intake", deliver)
        t0, c0 = time.perf_counter(), time.process_time()
        fly_job(Job("hover-over-fan", "thrust", runs, 1, True, out), lambda k: None)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    # a frame a quiet run stops in (STOP_IN_FRAME) is flown again one by one: counted there
    one, q, calls = inside["frames"], inside["quiet_frames"], inside["quiet_calls"]
    in_frames = inside["frame"] + inside["quiet"]
    clock_us = _process_time_cost() * 1e6
    print(f"hover-over-fan --direct, {runs} run(s): {cpu:.2f} s CPU, {wall:.2f} s wall; {one} frames one by one "
          f"(Sitl.step), {q} in {calls} quiet runs (sitl/quiet.py)")
    print(f"frames one by one, CPU a frame: {inside['frame'] / max(one, 1) * 1e6:.1f} us in Lockstep.step_frame: "
          f"{parts['run_frame'] / max(one, 1) * 1e6:.1f} the compiled closed loop (run_frame), "
          f"{parts['intake'] / max(one, 1) * 1e6:.1f} the sensor intake, the rest the supervisor (commander, SIM_ knobs)")
    print(f"quiet frames, CPU a frame: {inside['quiet'] / max(q, 1) * 1e6:.1f} us in QuietFrames.run and its last "
          f"frame's lockstep tail (Lockstep.after_frame: World.sync), "
          f"{inside['run_quiet'] / max(q, 1) * 1e6:.1f} of them compiled (run_quiet: intake, commander's hold, closed loop, recorder)")
    print(f"around them: {(cpu - in_frames) / (one + q) * 1e6:.1f} us a frame, {cpu - in_frames:.3f} s in all "
          f"(Sitl.step's load-cell health and telemetry events, the trial's recorder and script)")
    print(f"  (the bench's clock: process_time costs {clock_us:.1f} us a call here; taken off below, "
          f"~1 call a frame one by one and 2 a quiet run in the runner's time)")
    # a timer's two calls: one inside what it times, one outside; nested timers wholly inside
    runner_s = (cpu - in_frames) - (one + 2 * calls) * clock_us * 1e-6
    total_s = cpu - (6 * one + 6 * calls) * clock_us * 1e-6
    print(f"runner_share (clocks included) {(cpu - in_frames) / cpu:.2f}")
    print(f"runner_share={runner_s / total_s:.2f}")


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

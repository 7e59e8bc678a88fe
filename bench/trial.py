"""Wall time of the README's main job: `flightstack trial hover-over-fan` with its defaults
(10 runs per controller, both controllers, over MAVLink). Target: under 120 s on a 2-core machine.

    python bench/trial.py            the main job; last line `wall_s=<seconds>`
    python bench/trial.py --all N    also `trial all --runs N` with --workers 1 and 2; last line
                                     `speedup=<workers-1 time / workers-2 time>`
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--all", type=int, metavar="RUNS", help="also time `trial all --runs RUNS` with 1 and 2 workers")
    args = ap.parse_args()
    wall = timed(["hover-over-fan"])
    print(f"hover-over-fan, defaults, MAVLink: {wall:.1f} s (target < 120 s)")
    if args.all is None:
        print(f"wall_s={wall:.1f}")
        return
    one = timed(["all", "--runs", str(args.all), "--workers", "1"])
    two = timed(["all", "--runs", str(args.all), "--workers", "2"])
    print(f"all --runs {args.all}: {one:.1f} s with 1 worker, {two:.1f} s with 2")
    print(f"speedup={one / two:.2f}")


if __name__ == "__main__":
    main()

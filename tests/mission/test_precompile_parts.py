"""mission.precompile's parts call the compiled entries they name with arguments those accept: run as
Python (NUMBA_DISABLE_JIT=1, set before numba's import, so in a child process), each part goes
through without an error, and the stages hold every part once, the join after both halves."""

from __future__ import annotations

import os
import subprocess
import sys

from mission import precompile


def test_the_join_runs_after_both_halves_and_every_part_once():
    halves, join = precompile.STAGES
    assert {p.__name__ for p in halves} == {"_world", "_controller"}
    # run_frame beside the mocap input's intake, and then the battery count the vehicle's Python calls
    assert [p.__name__ for p in join] == ["_frame", "_gated", "_battery"]
    assert [p.__name__ for p in precompile.QUIET_STAGE] == ["_quiet"]  # a stage of its own, after the join
    assert precompile.PARTS[-1] is precompile._quiet
    assert len(set(precompile.PARTS)) == len(precompile.PARTS) == 6


def test_each_part_runs_its_entries_as_python():
    code = ("import sitl.quiet as q\n"
            "from mission import precompile\n"
            "calls, flies = [0], q.run_quiet\n"
            "def counted(*a):\n"
            "    calls[0] += 1\n"
            "    return flies(*a)\n"
            "q.run_quiet = counted\n"
            "for part in precompile.PARTS:\n"
            "    print(precompile._timed(part)[0])\n"
            "print(calls[0])\n")
    done = subprocess.run([sys.executable, "-c", code], env={**os.environ, "NUMBA_DISABLE_JIT": "1"},
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    *names, quiet_runs = done.stdout.split()
    assert names == ["world", "controller", "frame", "gated", "battery", "quiet"]
    assert int(quiet_runs) >= 1  # the quiet part flies quiet frames: run_quiet compiles

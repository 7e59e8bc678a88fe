"""mission.trial flies MAVLink jobs in threads of the trial's own process (each is a ground
station; its vehicle is a process of its own) and jobs flown in process (`direct`) in worker
processes; either way every run is counted and the records come back in job order."""

from __future__ import annotations

import subprocess
import sys

_PROBE = """
import os
from mission import trial
from mission.trial import Job

def worker(job, done):  # a job that flies nothing (fork: the workers see this module as patched)
    done.put(1)
    return (job.mode, os.getpid() == PARENT)

PARENT = os.getpid()
trial._worker = worker
jobs = [Job("hover-over-fan", m, 1, 1, DIRECT, None) for m in ("thrust", "classic")]
print(trial.fly_jobs(jobs, 2, progress=False))
"""


def _run(direct: bool) -> str:
    code = _PROBE.replace("DIRECT", str(direct))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()


def test_mavlink_jobs_fly_in_the_trials_process_and_direct_ones_in_workers():
    assert _run(False) == "[('thrust', True), ('classic', True)]"
    assert _run(True) == "[('thrust', False), ('classic', False)]"

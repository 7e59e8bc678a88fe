"""mission.trial: while the workers fly, the parent imports what its report needs (scipy.stats,
matplotlib), and the thread that does it has finished when the jobs return."""

from __future__ import annotations

import subprocess
import sys

_PROBE = """
import sys, threading
from mission import trial
from mission.trial import Job

def worker(job, done):  # a job that flies nothing (fork: the workers see this module as patched)
    done.put(1)
    return job.mode

trial._worker = worker
jobs = [Job("hover-over-fan", m, 1, 1, False, None) for m in ("thrust", "classic")]
before = {m for m in ("scipy.stats", "matplotlib.pyplot") if m in sys.modules}
modes = trial.fly_jobs(jobs, 2, progress=False, prefetch=PREFETCH)
after = {m for m in ("scipy.stats", "matplotlib.pyplot") if m in sys.modules}
alive = [t.name for t in threading.enumerate() if t.name == "prefetch-report"]
print(modes, sorted(before), sorted(after), alive)
"""


def _run(prefetch: bool) -> str:
    code = _PROBE.replace("PREFETCH", str(prefetch))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()


def test_the_report_modules_are_imported_while_the_jobs_fly():
    assert _run(True) == "['thrust', 'classic'] [] ['matplotlib.pyplot', 'scipy.stats'] []"
    assert _run(False) == "['thrust', 'classic'] [] [] []"

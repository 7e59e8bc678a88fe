"""Child processes (a `flightstack sitl` behind a trial or a test), stopped the way they expect."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import mission

# the folder this flightstack is imported from (a clone's root or site-packages)
ROOT = str(Path(mission.__file__).resolve().parents[1])


def flightstack(*args: str) -> tuple[list[str], dict[str, str]]:
    """The command line and environment of `python -m flightstack ARGS` that runs this very
    flightstack. `-m` alone puts the working directory first on sys.path: run inside a clone, as the
    README's quick start does, a child would import the clone's sources instead of the installed
    package, whose numba cache mission.precompile filled, and compile all of it again itself. `-P`
    keeps the working directory off, and ROOT leads PYTHONPATH."""
    path = os.pathsep.join(p for p in (ROOT, os.environ.get("PYTHONPATH", "")) if p)
    return [sys.executable, "-P", "-m", "flightstack", *args], {**os.environ, "PYTHONPATH": path}


def stop(proc: subprocess.Popen, timeout: float = 10.0) -> int:
    """SIGTERM (the SITL flushes its logs and exits), SIGKILL if it is still there after `timeout` s."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode

"""Child processes (a `flightstack sitl` behind a trial or a test), stopped the way they expect."""

from __future__ import annotations

import subprocess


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

"""`flightstack sitl` imports pymavlink's ardupilotmega dialect only: its links speak it, and
mavutil's default `all` dialect was ~70 ms of every vehicle's start (a trial starts two)."""

from __future__ import annotations

import os
import subprocess
import sys


def test_the_vehicle_imports_ardupilotmega_not_mavutils_all_dialect(tmp_path, gcs):
    env = {k: v for k, v in os.environ.items() if k != "MAVLINK_DIALECT"}
    out = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "flightstack", "sitl", "--duration", "0.05", "--speed", "1e9",
         "--mavlink", gcs.url, "--log-dir", str(tmp_path)],
        capture_output=True, text=True, timeout=300, env=env,  # guard: a cold start compiles numba code
    )
    assert out.returncode == 0, out.stderr
    imported = {line.rsplit("|", 1)[-1].strip() for line in out.stderr.splitlines() if line.startswith("import time:")}
    assert "pymavlink.dialects.v20.ardupilotmega" in imported and "pymavlink.mavutil" in imported
    assert "pymavlink.dialects.v20.all" not in imported

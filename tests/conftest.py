"""Fixtures every test folder may use."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest


@pytest.fixture
def run_cold(tmp_path):
    """Run a Python probe in a child compiling into a fresh numba cache of its own (the compiled
    path on, whatever this process runs with); its stdout's lines."""

    def run(probe: str, timeout: float = 600) -> list[str]:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
        env.pop("NUMBA_DISABLE_JIT", None)
        done = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=timeout)
        assert done.returncode == 0, done.stderr[-2000:]
        return done.stdout.splitlines()

    return run

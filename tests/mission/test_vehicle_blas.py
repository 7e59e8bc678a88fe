"""A trial's vehicles run on one OpenBLAS thread (mission/trial_vehicle.py CHILD_ENV): their
controller, whose failed-rotor LQR tables are designed at start with scipy, is the same to the bit
as with OpenBLAS's default thread pool."""

from __future__ import annotations

import os
import subprocess
import sys

from mission.trial_vehicle import CHILD_ENV

_PROBE = """
import hashlib, numpy as np
from flightstack.controller import FlightController
from sitl.process import make_params
fast = FlightController("quad", make_params("quad")).fast
h = hashlib.sha256()
for name in sorted(n for n in dir(fast) if not n.startswith("_")):
    v = getattr(fast, name)
    if isinstance(v, np.ndarray):
        h.update(name.encode() + np.ascontiguousarray(v).tobytes())
print(h.hexdigest())
"""


def _controller_digest(threads: str | None) -> str:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if threads is not None:
        env["OPENBLAS_NUM_THREADS"] = threads
    return subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, check=True).stdout


def test_one_blas_thread_designs_the_same_controller():
    assert CHILD_ENV == {"OPENBLAS_NUM_THREADS": "1"}
    one, default = _controller_digest("1"), _controller_digest(None)
    assert len(one) == 65 and one == default

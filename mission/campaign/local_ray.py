"""A Ray cluster of one on this machine (`ray start --head --block`), for the tests and the bench.

It has its own temp folder, a free port and a fresh auth token (RAY_AUTH_TOKEN_PATH, which this
process's driver reads too), and stopping it leaves none of its processes behind.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Iterator

START_TIMEOUT_S = 120.0  # guard: a cold start on a busy 2-core machine
STOP_TIMEOUT_S = 60.0
# Ray starts its workers at nice 15 (the raylet's worker_niceness): on a machine shared with other
# work they then yield to it (bench/sweep.py --ray at load ~2: a task's wall time 1.4-1.8x its CPU
# time at nice 15, 1.03-1.06x at nice 0, as the local workers'). This cluster's run at the sweep's
# own priority, as local workers do, unless RAY_worker_niceness says otherwise.
NICENESS = "RAY_worker_niceness"
# A lean head: a real cluster (GCS, raylet, object store, the API server, workers) without what no
# sweep uses, whose processes took ~2.5 s of CPU during a sweep (bench/sweep.py --ray --by-process):
# the dashboard's modules, the log monitor (a sweep's driver reads no worker logs: log_to_driver off),
# the autoscaler's monitor (a fixed cluster of one),
# usage stats, and the metrics every worker and the raylet record and export every few seconds.
LEAN = ("--include-dashboard=false", "--include-log-monitor=false", "--no-monitor",
        "--disable-usage-stats")
LEAN_ENV = {"RAY_enable_metrics_collection": "0"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def pids_under(folder: str) -> list[int]:
    """Processes whose command line names the cluster's temp folder (its GCS, raylet...) or whose
    environment does (its workers, which rename themselves `ray::<task>`, and any driver started
    from this process), this one not included."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and int(d.name) != os.getpid():
            try:
                if any(folder in (d / f).read_bytes().decode(errors="replace") for f in ("cmdline", "environ")):
                    pids.append(int(d.name))
            except OSError:
                pass
    return pids


@contextlib.contextmanager
def head(num_cpus: int) -> Iterator[str]:
    """The cluster's address while the block runs; the workers see this process's environment
    (PYTHONPATH included, so they import the same code)."""
    folder = tempfile.mkdtemp(prefix="fsray", dir="/tmp")  # short: Ray's unix sockets live under it
    token = Path(folder) / "token"
    token.write_text(secrets.token_hex(32))
    previous = os.environ.get("RAY_AUTH_TOKEN_PATH")
    os.environ["RAY_AUTH_TOKEN_PATH"] = str(token)
    log_path = Path(folder) / "head.log"
    port = _free_port()
    with open(log_path, "w") as log:
        proc = subprocess.Popen(
            ["ray", "start", "--head", "--block", f"--port={port}", "--node-ip-address=127.0.0.1", f"--num-cpus={num_cpus}",
             f"--temp-dir={folder}", "--object-store-memory=100000000", *LEAN],
            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env={NICENESS: "0", **LEAN_ENV, **os.environ},
        )
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while "Ray runtime started" not in log_path.read_text():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"ray start failed: {log_path.read_text()[-2000:]}")
            time.sleep(0.2)
        yield f"127.0.0.1:{port}"
    finally:
        proc.send_signal(signal.SIGTERM)  # `ray start --block` stops its processes on SIGTERM
        try:
            proc.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        deadline = time.monotonic() + STOP_TIMEOUT_S
        while pids_under(folder) and time.monotonic() < deadline:
            time.sleep(0.2)
        for pid in pids_under(folder):  # ours by their folder
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        shutil.rmtree(folder, ignore_errors=True)
        if previous is None:
            os.environ.pop("RAY_AUTH_TOKEN_PATH", None)
        else:
            os.environ["RAY_AUTH_TOKEN_PATH"] = previous

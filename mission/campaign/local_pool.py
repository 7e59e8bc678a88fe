"""A local sweep's worker processes: forked from one fork server that warms up first, reused for
every task, stopped with the fork server. Light to import (no numpy, no simulation), so that the
sweep starts it before anything else and its warm-up overlaps the parent's own start.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import forkserver


def _worker_signals() -> None:
    # Ctrl-C reaches the whole process group: the parent alone handles it and stops the workers
    # (SIGTERM, whose default action they keep: forked from the fork server, they have none of the
    # parent's handlers; one raising KeyboardInterrupt would let the pool's worker loop catch it and carry on)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


# One thread per worker for the numeric libraries, as Ray gives its 1-CPU tasks: with one worker per
# core, OpenBLAS's own thread pool per worker oversubscribes the cores (bench/sweep.py, 2 workers
# on the shared 2-core machine: 6.3 runs/min without, 7.9 with). The libraries read it when they
# load, so the workers are forked from a fork server spawned fresh with it in its environment, not
# from this process.
ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
FORK_BASE = "mission.campaign.fork_base"  # the fork server's preload: runner._warm, once for all workers


def start(workers: int) -> ProcessPoolExecutor:
    """The local worker processes: forked, as they are needed, from a fork server started now that
    warms up (runner._warm, mission/campaign/fork_base.py) while the parent goes on (the spec, the
    report's imports), so that the ~2.5 s of CPU a worker's start-up costs (the imports, numba's
    cache, a first flight; bench/sweep.py) is paid once, not once a worker, and a forked worker
    leaves without the interpreter's teardown (~0.5 s of CPU with numba loaded). A call that needs
    a worker (the spec's checks, `problems`) waits for the fork server's warm-up."""
    for name in ONE_THREAD:
        os.environ.setdefault(name, "1")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([FORK_BASE])
    forkserver.ensure_running()  # returns at once; the first worker waits for its preload
    return ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_worker_signals)


def shutdown(pool: ProcessPoolExecutor) -> None:
    """The pool's workers, then the fork server that forked them (it holds the warm process's
    memory, and a sweep leaves no process behind)."""
    pool.shutdown(wait=True, cancel_futures=True)
    _stop_fork_server()


def _stop_fork_server() -> None:
    """The stop multiprocessing's own tests use (closes the fork server's "alive" pipe, which ends it,
    then reaps it), safe to repeat after one that a Ctrl-C or SIGTERM cut short: its handler, run
    inside that stop, leaves the pipe closed and the server not yet marked reaped, and the stop in
    the sweep's `finally` would close the pipe again (a TypeError, exit 1 instead of 130)."""
    server = forkserver._forkserver
    if server._forkserver_pid is not None and server._forkserver_alive_fd is None:
        server._forkserver_alive_fd = os.open(os.devnull, os.O_RDONLY)  # closed in the pipe's place
    try:
        server._stop()
    except ChildProcessError:  # the cut-short stop had reaped it already
        server._forkserver_pid = server._forkserver_address = None


def stop(pool: ProcessPoolExecutor) -> None:
    """Stop the workers now, flying or not (a sweep that flies nothing: a bad spec, an --out in use)."""
    for p in multiprocessing.active_children():
        p.terminate()
    shutdown(pool)


def problems(pool: ProcessPoolExecutor):
    """spec.parse's `check`: the spec's settings checked on a worker (point.problems), whose imports
    are the ones the flights need anyway; this process then imports none of the simulation."""
    from mission.campaign import point

    return lambda trial, items: pool.submit(point.problems, trial, items).result()

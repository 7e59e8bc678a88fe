"""A local sweep's workers are forked from one warm fork server (local_pool.start,
mission/campaign/fork_base.py) and reused for every task: what a worker flies equals what a fresh
process flies, bit for bit, whatever it flew before; stopping the workers stops the fork server too.
The spec's checks run on a worker, so the sweep's own process imports none of the simulation."""

import json
import os
import subprocess
import sys
import textwrap

import pytest

from mission.campaign import local_pool, runner
from mission.campaign.table import Task

TASKS = [Task("seesaw-ground-effect", ("thrust",), seed, 1, (("plate.geometry.gap_below_rotor", gap),))
         for seed, gap in ((1, 0.11), (2, 0.22))]


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


def test_a_forked_worker_reused_for_several_tasks_flies_what_a_fresh_process_flies():
    first, second = TASKS
    pool = local_pool.start(1)  # one worker: the calls run in it, in order
    try:
        worker, server = pool.submit(os.getpid).result(), pool.submit(os.getppid).result()
        assert server != os.getpid() and server in _children(os.getpid())  # forked by this process's fork server
        assert _children(server) == [worker]
        flown = [pool.submit(runner.fly_task, t).result() for t in (first, second, first)]
    finally:
        local_pool.stop(pool)
    assert server not in _children(os.getpid()) and not os.path.exists(f"/proc/{server}")  # stopped and reaped
    fresh = [runner.fly_task(t) for t in (first, second)]
    assert json.dumps(flown) == json.dumps([fresh[0], fresh[1], fresh[0]])  # every float to the bit
    assert flown[0] != flown[1]


CHECKED = """
import sys
from flightstack.cli import main
code = main(["sweep", sys.argv[1], "--out", sys.argv[2], "--workers", "1", "--quiet"])
print(code, "sitl.world" in sys.modules, "numba" in sys.modules)
"""


def test_the_spec_is_checked_on_a_worker_and_the_sweep_imports_no_simulation(tmp_path):
    spec = textwrap.dedent("""
        trial = "seesaw-ground-effect"
        controllers = ["thrust"]
        seeds = 1
        [axes]
        "plate.geometry.gap_below_rotor" = {gaps}
    """)
    bad, good = tmp_path / "bad.toml", tmp_path / "good.toml"
    bad.write_text(spec.format(gaps="[0.11, -0.2]"))
    good.write_text(spec.format(gaps="[0.11]"))

    def sweep(path):
        return subprocess.run([sys.executable, "-c", CHECKED, str(path), str(tmp_path / path.stem)], capture_output=True,
                              text=True, timeout=600)

    refused = sweep(bad)
    assert refused.stdout.split() == ["2", "False", "False"], refused.stderr
    assert f"{bad}:6: axes.\"plate.geometry.gap_below_rotor\": " in refused.stderr and "-0.2" in refused.stderr
    assert not (tmp_path / "bad").exists()
    flown = sweep(good)
    assert flown.stdout.split()[-3:] == ["0", "False", "False"], flown.stderr
    assert (tmp_path / "good" / "table.parquet").is_file()


@pytest.mark.parametrize("reaped", [False, True], ids=["before-its-wait", "after-its-wait"])
def test_a_stop_cut_short_by_a_signal_is_finished_by_the_next_one(reaped):
    # what a Ctrl-C or SIGTERM handled inside the stop leaves (the sweep's interrupt handler raising in
    # multiprocessing's _stop_unlocked): the "alive" pipe closed, the server not marked reaped, and
    # either not reaped yet or reaped by that stop's wait just before the handler ran
    pool = local_pool.start(1)
    server = pool.submit(os.getppid).result()
    pool.shutdown(wait=True)
    fs = local_pool.forkserver._forkserver
    os.close(fs._forkserver_alive_fd)
    fs._forkserver_alive_fd = None
    if reaped:
        os.waitpid(fs._forkserver_pid, 0)
    local_pool.stop(pool)  # the sweep's `finally`
    assert fs._forkserver_pid is None and not os.path.exists(f"/proc/{server}")  # ended and reaped
    local_pool.stop(pool)  # and again: nothing left to stop

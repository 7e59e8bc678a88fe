"""A tiny real sweep: the see-saw over the moving plate (the shortest disturbance cycle, 9.2 s)
at two plate heights; a Ray cluster of one for the tests that fly through Ray."""

import os
import subprocess
import sys
import textwrap
import time

import pytest

TINY = textwrap.dedent("""
    trial = "seesaw-ground-effect"
    controllers = {controllers}
    seeds = {seeds}
    [axes]
    "plate.geometry.gap_below_rotor" = [0.11, 0.22]
""").lstrip()


@pytest.fixture
def tiny_spec(tmp_path):
    def make(seeds: int, controllers=("thrust", "classic")):
        p = tmp_path / f"tiny{seeds}-{len(controllers)}.toml"
        p.write_text(TINY.format(seeds=seeds, controllers=str(list(controllers)).replace("'", '"')))
        return p

    return make


@pytest.fixture
def interrupted_sweep():
    """Run `flightstack sweep ARGS...` until its store has a run, then send it `signum`; its exit
    code, its stderr and its workers' pids as `workers_of(its pid)` found them just before."""

    def run(args: list[str], store, signum: int, workers_of) -> tuple[int, str, list[int]]:
        proc = subprocess.Popen([sys.executable, "-m", "flightstack", "sweep", *args], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 300  # guard only (a cold numba cache compiles first)
            while not store.done() and proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.005)  # soon after the first record: a task takes ~10-100 ms
            workers = workers_of(proc.pid)
            proc.send_signal(signum)
            _, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        return proc.returncode, err, workers

    return run


@pytest.fixture(scope="session")
def ray_cluster():
    """One head for the session: a driver in this process reads the cluster's auth token once
    (local_ray.head makes a fresh one per head), so every in-process ray.init must join the same."""
    pytest.importorskip("ray")
    from mission.campaign import local_ray

    with local_ray.head(num_cpus=2) as address:
        folder = os.environ["RAY_AUTH_TOKEN_PATH"].rsplit("/", 1)[0]
        yield address
    assert not local_ray.pids_under(folder)  # stopped by its id, nothing left behind

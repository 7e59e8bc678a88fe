"""A sweep's worker flies its first task warm, locally and on Ray: the numba code a flight runs is
loaded (or compiled) by the worker's warm-up (runner._warm), in the process that then flies, so the
first task adds no compiled function to it; the local cluster's workers run at this process's priority. On Ray, a task that raises is reported and its worker
carries on; a worker that dies fails the task it flew, flies again what it had queued, and is
replaced; an interrupted sweep stops its workers and says how to resume."""

import importlib
import os
import signal
import time
from pathlib import Path

import pytest

from mission.campaign import local_pool, local_ray, runner, spec
from mission.campaign.table import Store, Task

SPEC = 'trial = "hover-over-fan"\ncontrollers = ["thrust"]\nseeds = {seeds}\n[axes]\n"fan.jet.test_speed" = [4.5]\n'


def _tasks(seeds: int) -> list[Task]:
    return runner.tasks_of(spec.parse(SPEC.format(seeds=seeds)))


@pytest.fixture
def probe(monkeypatch):
    """warm_probe, importable here and in the local workers spawned from now on."""
    here = str(Path(__file__).parent)
    monkeypatch.syspath_prepend(here)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, (here, os.environ.get("PYTHONPATH")))))
    return importlib.import_module("warm_probe")


def test_a_local_worker_flies_its_first_task_warm(probe):
    pool = local_pool.start(1)  # one worker: the calls below run in it, after its warm-up, in order
    try:
        rows, added = pool.submit(probe._fly_counted, _tasks(1)[0]).result()
    finally:
        local_pool.stop(pool)
    assert len(rows) == 1 and added == []


@pytest.fixture
def ray_workers(ray_cluster, probe):
    """The module Ray's workers fly with; they receive the probes by value (they cannot import tests/)."""
    ray = pytest.importorskip("ray")
    from mission.campaign import ray_workers

    ray.cloudpickle.register_pickle_by_value(probe)
    return ray_workers


def test_a_ray_worker_flies_its_first_task_warm(ray_cluster, ray_workers, probe):
    cluster = runner.start_ray(2, ray_cluster)
    ray = cluster.joined()
    for actor in cluster.actors:  # queued behind each one's warm-up
        actor.__ray_call__.remote(probe._count_code_loads)
    ray.get(list(cluster.warming))  # both warm: the two tasks go one to each, at once
    flights = ray_workers.fly(_tasks(2), cluster)
    try:
        results = [next(flights) for _ in range(2)]
        counts = ray.get([a.__ray_call__.remote(probe._counts) for a in cluster.actors])
        niceness = ray.get([a.__ray_call__.remote(probe._niceness) for a in cluster.actors])
    finally:
        flights.close()  # stops the cluster
    assert [len(rows) for _, rows in results] == [1, 1]
    assert [flown for _, flown in counts] == [1, 1]
    assert [added for added, _ in counts] == [[], []]
    assert niceness == [os.nice(0)] * 2  # as a local worker's (local_ray.head: Ray's default is 15)


def test_ray_workers_report_a_failed_task_and_replace_a_dead_worker(ray_cluster, ray_workers):
    bad = Task("no-such-trial", ("thrust",), 1, 1, ())
    good = _tasks(9)  # enough that each worker holds two calls when one is killed
    cluster = runner.start_ray(2, ray_cluster)
    ray = cluster.joined()
    ray.get(list(cluster.warming))  # both warm: the one killed below has its calls (a failed warm-up stops the sweep)
    flights = ray_workers.fly([bad, *good], cluster)
    results = {}
    try:
        for task, result in flights:
            results[task.key] = result
            if not isinstance(result, BaseException) and len(cluster.actors) == 2:
                ray.kill(cluster.actors[0])  # as if it crashed (no restart): a task flying, one queued
    finally:
        flights.close()
    assert set(results) == {t.key for t in [bad, *good]}  # each task once: none lost, none twice
    assert "no-such-trial" in str(results.pop(bad.key))
    died = [r for r in results.values() if isinstance(r, ray.exceptions.RayActorError)]
    assert len(died) == 1  # the one it flew; what it had queued was flown again by another
    assert all(len(r) == 1 for r in results.values() if r not in died)
    assert len(cluster.actors) == 3  # a new worker in its place


def test_an_interrupted_ray_sweep_stops_its_workers_and_says_how_to_resume(tmp_path, ray_cluster, interrupted_sweep):
    spec_path = tmp_path / "s.toml"
    spec_path.write_text(SPEC.format(seeds=6))
    out = tmp_path / "out"
    store = Store(out)
    folder = os.environ["RAY_AUTH_TOKEN_PATH"].rsplit("/", 1)[0]  # the head's (local_ray.head)

    def ray_workers_now(_pid: int) -> list[int]:
        return [p for p in local_ray.pids_under(folder) if open(f"/proc/{p}/cmdline").read().startswith("ray::_Worker")]

    code, err, workers = interrupted_sweep([str(spec_path), "--out", str(out), "--workers", "2", "--ray", ray_cluster, "--quiet"],
                                           store, signal.SIGTERM, ray_workers_now)  # SIGTERM: a batch system's stop
    assert code == 130, err
    assert "interrupted" in err and "--resume" in err
    assert 1 <= len(store.done()) < 6
    deadline = time.monotonic() + 30  # guard: the raylet reaps its workers
    while set(workers) & set(local_ray.pids_under(folder)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert len(workers) == 2 and not set(workers) & set(local_ray.pids_under(folder))

"""Fly a sweep's tasks on local worker processes or a Ray cluster, recording each as it finishes.

Both ways run the same task function (`fly_task`) and only this process writes the records, so a
Ray cluster needs no shared disk. Ctrl-C stops the workers (local processes are terminated, Ray
tasks cancelled); what finished is already recorded and `--resume` carries on from there.
"""

from __future__ import annotations

import contextlib
import functools
import multiprocessing
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Callable, Iterator

from tqdm import tqdm

from mission.campaign import local_pool, point, version
from mission.campaign.table import Store, Task, rows
from mission.campaign.spec import Sweep


def tasks_of(sweep: Sweep) -> list[Task]:
    """Every (point, seed), points outermost: a partial table then covers whole points first."""
    return [Task(sweep.trial, sweep.controllers, seed, sweep.runs, settings) for settings in sweep.points for seed in sweep.seeds]


def fly_task(task: Task) -> list[dict]:
    """The task's table rows: the trial flown at its point and seed, every controller sharing the seed."""
    return rows(task, point.fly(task.trial, task.controllers, task.seed, task.runs, dict(task.settings)))


class RunFailed(RuntimeError):
    """The sweep cannot run at all (no Ray, no cluster): nothing was flown."""


@functools.cache
def _warm() -> None:
    """A worker's start-up before its first task, once per process: the task function's imports
    (this module's), the compiled code loaded from numba's cache and a vehicle's set-up, as the
    first task would pay them: a run of hover-over-fan flown as a task flies it (the timeline's
    checks, arming, quiet frames, the analysis; mission.direct_vehicle.warm_up, a disarmed moment,
    leaves three functions to the first task). Another trial's first task still loads its own few
    (seesaw-ground-effect: its plate cycle's two)."""
    point.fly("hover-over-fan", ("thrust",), 1, 1, {})


def _local(todo: list[Task], workers: int, pool: ProcessPoolExecutor | None = None
           ) -> Iterator[tuple[Task, list[dict] | BaseException]]:
    pool = pool or local_pool.start(workers)
    pending: dict = {}
    try:
        pending = {pool.submit(fly_task, t): t for t in todo}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                t = pending.pop(f)
                yield t, (f.exception() or f.result())
    finally:
        if pending:  # interrupted: stop the runs in flight now rather than let them finish unseen
            for p in multiprocessing.active_children():
                p.terminate()
        local_pool.shutdown(pool)


def start_ray(workers: int, address: str):
    """The Ray cluster joined and its `workers` actors started and warming up (`_warm`), in a thread,
    while the parent goes on (the spec's checks, the store), as local_pool.start's workers do."""
    from mission.campaign.ray_workers import Cluster

    return Cluster(workers, address)


def run(tasks: list[Task], store: Store, workers: int, ray_address: str | None = None, progress: bool = True,
        on_error: Callable[[Task, BaseException], None] = lambda t, e: None,
        pool: ProcessPoolExecutor | None = None, cluster=None) -> int:
    """Fly every task not yet recorded; the number that failed (each reported through on_error).
    `pool`: local workers already started (local_pool.start), used and shut down here; `cluster`: Ray's
    (start_ray), used and stopped (its stop() waits for that; started here without one)."""
    store.clean()
    done = store.done()
    todo = [t for t in tasks if t.key not in done]
    per_task = len(tasks[0].controllers) if tasks else 0
    own = None  # a cluster started here
    if ray_address:
        from mission.campaign import ray_workers

        own = None if cluster else start_ray(workers, ray_address)
        results = ray_workers.fly(todo, cluster or own)
    else:
        results = _local(todo, workers, pool)
    failed = 0
    code = version.sources_hash()
    t0 = time.monotonic()
    with tqdm(total=len(tasks) * per_task, initial=(len(tasks) - len(todo)) * per_task, unit="run", desc="sweep",
              disable=not progress, smoothing=0) as bar, contextlib.closing(results):
        session = 0
        for task, result in results:
            if isinstance(result, BaseException):
                failed += 1
                on_error(task, result)
                continue
            ran = {r["code"] for r in result}
            if ran != {code}:  # a cluster worker with other code installed: every run of it would be mixed
                raise RunFailed(f"a worker flew code {', '.join(sorted(ran))}, this sweep runs {code}: install the same "
                                f"flightstack on every node (or set the same PYTHONPATH for `ray start`)")
            store.write(task, result)
            session += per_task
            bar.update(per_task)
            bar.set_postfix_str(f"{session / max(time.monotonic() - t0, 1e-9) * 60:.1f} runs/min")
    if own is not None:
        own.stop()
    return failed

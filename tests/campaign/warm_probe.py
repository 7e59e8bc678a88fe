"""Probes run inside a sweep's workers (tests/campaign/test_warm_workers.py): a plain module in this
folder, which the test puts on a spawned local worker's path (PYTHONPATH) and Ray's workers receive
by value, since neither can import the tests package of an installed project."""

import os
import sys

from mission.campaign import runner
from mission.campaign.table import Task


def _count_code_loads(holder=None) -> None:
    """From now on, count the compiled functions this process adds (numba's add_overload: a cache
    load or a compile) and the tasks it flies, in `holder` (an actor) or this module."""
    from numba.core.dispatcher import Dispatcher

    from mission.campaign import ray_workers

    into = holder if holder is not None else sys.modules[__name__]
    into.added, into.flown = [], 0
    add_overload, fly_task = Dispatcher.add_overload, ray_workers.fly_task

    def counting(self, cres):
        into.added.append(self.py_func.__qualname__)
        return add_overload(self, cres)

    def flying(task):
        into.flown += 1
        return fly_task(task)

    Dispatcher.add_overload = counting
    ray_workers.fly_task = flying


def _counts(holder=None) -> tuple[list[str], int]:
    into = holder if holder is not None else sys.modules[__name__]
    return into.added, into.flown


def _niceness(_actor) -> int:
    return os.nice(0)


def _fly_counted(task: Task) -> tuple[list, list[str]]:
    _count_code_loads()
    rows = runner.fly_task(task)
    return rows, _counts()[0]

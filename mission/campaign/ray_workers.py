"""A sweep's Ray workers: the cluster joined in a thread started before the spec's checks, and one
actor per worker that warms up (runner._warm: the task function's imports, the numba cache, a first
flight) as its first call, so that the warm process is the one that flies: a task is a method call on
an actor. The local workers warm up so too (local_pool.start); plain Ray tasks could not, as Ray
picks the worker process of each task.
"""

from __future__ import annotations

import logging
import socket
import threading
from typing import Iterator

from mission.campaign import point
from mission.campaign.runner import RunFailed, _warm, fly_task
from mission.campaign.table import Task

REACH_TIMEOUT_S = 5.0


class _Worker:
    """One worker process of the sweep. Its constructor does nothing: Ray reports an actor created
    through the cluster's control store (~1 s here under load), a call's result straight back, so the
    warm-up is a call, queued behind the construction."""

    def warm(self) -> None:
        _warm()

    def fly(self, task: Task) -> list[dict]:
        return fly_task(task)

    def problems(self, trial: str, items: list[tuple[str, float]]) -> list[str | None]:
        return point.problems(trial, items)


def _reachable(address: str) -> None:
    """A HOST:PORT that accepts no connection is refused at once (ray.init would wait minutes for it)."""
    host, sep, port = address.rpartition(":")
    if address == "auto" or not sep or not port.isdigit():
        return  # "auto", or a ray:// or other form Ray resolves itself
    try:
        socket.create_connection((host, int(port)), timeout=REACH_TIMEOUT_S).close()
    except OSError as e:
        raise RunFailed(f"no Ray cluster at {address}: {e.strerror or e}") from None


class _NoSigtermNote(logging.Filter):
    """ray.init sets its own SIGTERM handler (sys.exit) only from the main thread, and warns from any
    other: here that is wanted, the sweep's own handler (an interrupt, recorded runs kept) stays."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "SIGTERM handler is not set" not in record.getMessage()


class Cluster:
    """The connection to the cluster at `address` and `workers` actors warming up, made in a thread
    started here, so that joining (import ray 0.3-1.3 s, ray.init 0.4-1.6 s on this 2-core machine) and the
    actors' start-up and warm-up overlap the caller's own work; `joined` waits for the connection."""

    def __init__(self, workers: int, address: str) -> None:
        self.workers, self.address = workers, address
        self.actors: list = []
        self.warming: dict = {}  # the warm-up call of each actor not yet warm -> the actor
        self._error: BaseException | None = None
        self._ray = None
        self._actor_class = None
        self._lock = threading.Lock()
        self._stopping: threading.Thread | None = None
        self._thread = threading.Thread(target=self._connect, name="ray-join", daemon=True)
        self._thread.start()

    def _connect(self) -> None:
        try:
            try:
                import ray
            except ImportError:
                raise RunFailed("--ray needs Ray: pip install 'flightstack[cluster]'") from None
            _reachable(self.address)
            quiet = _NoSigtermNote()
            logging.getLogger("ray._private.worker").addFilter(quiet)
            try:
                ray.init(address=self.address, log_to_driver=False)
            except Exception as e:  # noqa: BLE001 - Ray raises ConnectionError, AuthenticationError, RuntimeError...
                raise RunFailed(f"cannot join the Ray cluster at {self.address}: {type(e).__name__}: {e}") from None
            finally:
                logging.getLogger("ray._private.worker").removeFilter(quiet)
            self._ray = ray
            self._actor_class = ray.remote(num_cpus=1)(_Worker)  # no restarts: a dead one is replaced (fly)
            for _ in range(self.workers):
                self.add_worker()
        except BaseException as e:  # noqa: BLE001 - handed to the caller's thread (joined)
            self._error = e

    def add_worker(self) -> None:
        actor = self._actor_class.remote()
        self.actors.append(actor)
        self.warming[actor.warm.remote()] = actor

    def joined(self):
        """The ray module once connected, the actors on their way; RunFailed if that failed."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._ray

    def problems(self, trial: str, items: list[tuple[str, float]]) -> list[str | None]:
        """spec.parse's `check` on the first actor, behind its warm-up (local_pool.problems does the same
        on a local worker): this process then imports none of the simulation."""
        ray = self.joined()
        try:
            return ray.get(self.actors[0].problems.remote(trial, items))
        except ray.exceptions.RayError as e:
            raise RunFailed(f"a Ray worker could not check the spec: {e}") from None

    def stop(self, wait: bool = True) -> None:
        """Stop the actors (with any run in flight) and leave the cluster, in a thread; `wait`: until
        done (a stop without, after the last task, overlaps the caller's table and report: ~0.3 s)."""
        with self._lock:
            if self._stopping is None:
                self._stopping = threading.Thread(target=self._stop, name="ray-stop", daemon=True)
                self._stopping.start()
        if wait:
            self._stopping.join()

    def _stop(self) -> None:
        self._thread.join()
        if self._ray is not None:
            for actor in self.actors:  # now (leaving the job would, later)
                self._ray.kill(actor)
            self._ray.shutdown()


def fly(todo: list[Task], cluster: Cluster) -> Iterator[tuple[Task, list[dict] | BaseException]]:
    """Each task as it finishes, with its rows or its error, flown on the cluster's warm actors; then
    the cluster is stopped (at once when the caller stops early; else its stop waits for it). An actor holds up to two calls, the one
    it flies and the next, so that it never waits for this process between two tasks (~15 ms a task
    here: the result's way back, the record written and synced, the next call's way out), but only
    while more tasks are left than actors: the last ones go to whichever actor is free first."""
    try:
        ray = cluster.joined()
        queue = list(todo)
        calls: dict = {}  # an actor's call -> (task, the actor)
        queued: dict = {}  # a warm actor (by its index in cluster.actors) -> its calls, oldest first

        def start() -> None:
            for depth in (1, 2):
                for i, mine in queued.items():
                    if queue and len(mine) < depth and (depth == 1 or len(queue) > len(queued)):
                        t = queue.pop(0)
                        ref = cluster.actors[i].fly.remote(t)
                        calls[ref] = (t, i)
                        mine.append(ref)

        while queue or calls:
            done = ray.wait([*calls, *cluster.warming], num_returns=1)[0][0]
            if done in cluster.warming:
                actor = cluster.warming.pop(done)
                try:
                    ray.get(done)
                except ray.exceptions.RayError as e:
                    raise RunFailed(f"a Ray worker failed to warm up: {e}") from None
                queued[cluster.actors.index(actor)] = []
                start()
                continue
            t, i = calls.pop(done)
            try:
                result = ray.get(done)
                queued[i].remove(done)
            except ray.exceptions.RayTaskError as e:  # the task raised: its worker carries on
                result = e.as_instanceof_cause()
                queued[i].remove(done)
            except ray.exceptions.RayActorError as e:  # the worker process died: a new one takes its place
                mine = queued.pop(i)  # its calls, `done` among them: the oldest was flying and failed,
                task_of = {ref: t if ref == done else calls.pop(ref)[0] for ref in mine}
                t, result = task_of[mine[0]], e
                queue[:0] = [task_of[ref] for ref in mine[1:]]  # the ones after it never started: flown again
                cluster.add_worker()
            start()  # the next task before this one is recorded (the store syncs each record)
            yield t, result
    except BaseException:  # stopped early (an interrupt, an error): the workers stop now
        cluster.stop()
        raise
    cluster.stop(wait=False)

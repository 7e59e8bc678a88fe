"""Runs per minute of a `flightstack sweep` of hover-over-fan on 2 workers, on local processes or
through a Ray cluster of one on this machine (started and stopped here).

    python bench/sweep.py [--seeds N]          local processes; last line `runs_per_min=<x>`
    python bench/sweep.py --ray [--seeds N]    the same sweep through Ray
    python bench/sweep.py --by-process ...     also the CPU of each process (sampled: approximate)
    python bench/sweep.py --in-process [--seeds N]   the sweep's tasks flown in this process after a
                                               worker's warm-up: the CPU a run, start-up left out

A run is one controller's flight at one point and seed (a row of the table). The time is the whole
command's wall time, start-up, table and report included, so it is what a user waits (with --ray
the head's own start, `ray start`, is printed apart: a user with a cluster running does not wait it). On a shared
machine the wall time says more about the neighbours than about the sweep: the CPU time of the sweep
and its workers is printed as well, per run and as the runs a minute two free cores would make. With
Ray that is the sweep's own (the driver) and the cluster's processes' (raylet, GCS, workers...) while
the sweep runs, read from /proc five times a second (its workers are no children of this process
and leave with the sweep's job).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

SPEC = """
trial = "hover-over-fan"
controllers = ["thrust", "classic"]
seeds = {seeds}
[axes]
"fan.jet.test_speed" = [4.5, 9.0]
"""
WORKERS = 2


def sweep(seeds: int, ray_address: str | None, cluster: ClusterCpu | None = None) -> tuple[int, float]:
    """(runs, wall seconds)."""
    with tempfile.TemporaryDirectory() as d:
        spec = Path(d) / "bench.toml"
        spec.write_text(SPEC.format(seeds=seeds))
        cmd = [sys.executable, "-m", "flightstack", "sweep", str(spec), "--out", str(Path(d) / "out"), "--workers", str(WORKERS), "--quiet"]
        if ray_address:
            cmd += ["--ray", ray_address]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd)
        if cluster is not None:
            cluster.skip = proc.pid
        if proc.wait():
            raise subprocess.CalledProcessError(proc.returncode, cmd)
        wall = time.perf_counter() - t0
        import pandas as pd

        return len(pd.read_parquet(Path(d) / "out" / "table.parquet")), wall


def in_process(seeds: int) -> tuple[int, float]:
    """(runs, CPU seconds) of the sweep's tasks flown here one after the other, after the warm-up a
    worker does first (mission.campaign.runner._warm): the runs' own cost, less noisy than a sweep's
    wall time on a shared machine."""
    from mission.campaign import runner
    from mission.campaign.spec import parse

    tasks = runner.tasks_of(parse(SPEC.format(seeds=seeds), "bench.toml"))
    runner._warm()
    cpu0 = time.process_time()
    runs = sum(len(runner.fly_task(t)) for t in tasks)
    return runs, time.process_time() - cpu0


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


class ClusterCpu(threading.Thread):
    """CPU seconds the processes this one started, but not the sweep's command, use from now to stop():
    the Ray cluster's (raylet, GCS, workers; its workers rename themselves, `ray::_Worker.fly`),
    each one's last reading less its first (0 for one started meanwhile), sampled every PERIOD_S."""

    PERIOD_S = 0.2

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.first: dict[int, float] = {}
        self.last: dict[int, float] = {}
        self.parent: dict[int, int] = {}
        self.cmd: dict[int, str] = {}
        self.skip: int | None = None  # the sweep's command: its CPU is counted as a child's
        self._done = threading.Event()
        self._sample(self.first)
        self.start()

    def _sample(self, into: dict) -> None:
        tick = os.sysconf("SC_CLK_TCK")
        stats = {}
        for d in Path("/proc").iterdir():
            if d.name.isdigit():
                try:
                    stats[int(d.name)] = (d / "stat").read_text().rsplit(")", 1)[1].split()
                except OSError:
                    pass  # gone meanwhile
        self.parent.update({pid: int(f[1]) for pid, f in stats.items()})
        for pid, f in stats.items():
            if self._under(pid, os.getpid()):
                into[pid] = (int(f[11]) + int(f[12])) / tick  # utime + stime
                if pid not in self.cmd:
                    self.cmd[pid] = _name(pid)

    def _under(self, pid: int, root: int) -> bool:
        while pid > 1:
            pid = self.parent.get(pid, 0)
            if pid == root:
                return True
        return False

    def run(self) -> None:
        while not self._done.wait(self.PERIOD_S):
            self._sample(self.last)

    def stop(self) -> float:
        self._done.set()
        self.join()
        self._sample(self.last)
        mine = [pid for pid in self.last if pid != self.skip and not (self.skip and self._under(pid, self.skip))]
        return sum(self.last[pid] - self.first.get(pid, 0.0) for pid in mine)

    def by_process(self) -> list[tuple[str, float]]:
        """Every process's CPU seen (the sweep's own and its children's too), largest first."""
        return sorted(((f"{self.cmd[pid]} [{pid}]", self.last[pid] - self.first.get(pid, 0.0)) for pid in self.last),
                      key=lambda x: -x[1])


def _name(pid: int) -> str:
    """A process's command line, shortened to what tells it apart (a Ray worker renames itself)."""
    try:
        words = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")
    except OSError:
        return "?"
    words = [w.rsplit("/", 1)[-1] if w.startswith("/") else w for w in words if w]
    return " ".join(words)[:90]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=3, help="seeds per point (default 3: 2 points x 2 controllers x 3 = 12 runs)")
    ap.add_argument("--ray", action="store_true", help="through a Ray cluster of one started here")
    ap.add_argument("--by-process", action="store_true", help="also the CPU of each process, sampled every 0.2 s")
    ap.add_argument("--in-process", action="store_true", help="the tasks in this process, one after the other: CPU a run")
    args = ap.parse_args()
    if args.in_process:
        for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # as a worker's (local_pool)
            os.environ.setdefault(name, "1")
        runs, cpu = in_process(args.seeds)
        print(f"hover-over-fan sweep's tasks in this process: {runs} runs, CPU {cpu:.2f} s, {cpu / runs * 1000:.1f} ms a run")
        return
    head_s = None
    if args.ray:
        from mission.campaign import local_ray

        t0 = time.perf_counter()
        with local_ray.head(num_cpus=WORKERS) as address:
            head_s = time.perf_counter() - t0
            cluster = ClusterCpu()
            cpu0 = _children_cpu()
            runs, wall = sweep(args.seeds, address, cluster)
            cpu = _children_cpu() - cpu0 + cluster.stop()
    else:
        cluster = ClusterCpu() if args.by_process else None
        cpu0 = _children_cpu()
        runs, wall = sweep(args.seeds, None, cluster)
        cpu = _children_cpu() - cpu0
        if cluster is not None:
            cluster.stop()
    where = "Ray (cluster of one)" if args.ray else "local processes"
    print(f"hover-over-fan sweep, {WORKERS} workers, {where}: {runs} runs in {wall:.1f} s")
    if head_s is not None:  # a cluster already running skips this; its workers (reused for every task) start with the sweep
        print(f"the Ray head's start: {head_s:.1f} s; with it {runs / (wall + head_s) * 60:.2f} runs/min")
    print(f"CPU {cpu:.1f} s, {cpu / runs:.2f} s per run: {runs / cpu * 60 * WORKERS:.0f} runs/min on {WORKERS} free cores")
    if args.by_process:
        for name, seconds in cluster.by_process():
            if seconds >= 0.05:
                print(f"  {seconds:6.2f} s  {name}")
    print(f"runs_per_min={runs / wall * 60:.2f}")


if __name__ == "__main__":
    main()

"""Run trials: one job per (trial, controller), spread over local worker processes, then the
analysis, files and figures of each trial.

A job flies every run of one controller continuously, as the paper did, in a vehicle of its own:
a `flightstack sitl` process over MAVLink by default, or the in-process lockstep with `direct`
(mission.direct_vehicle: the typed commander API, no telemetry encoded, the same numbers).
Both controllers of a trial fly the same seed, so they meet the same turbulence and sensor noise.
The open-loop trial (rotor-in-fan) flies one job at the fixed command mission.balance measures.

`--set` changes (mission.settings) reach every job: the world's overrides as the World's
`overrides` (in process) or the child SITL's `--set` options, the flight-stack parameters over
the parameter protocol before arming, either way. Changes to the fan schedule or the plate cycle
move the trial's timeline and metric windows with them (Protocol.with_world).
"""

from __future__ import annotations

import multiprocessing
import queue as queues
import tempfile
import threading
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from tqdm import tqdm

from mission import balance, direct_vehicle, protocols, script, trial_vehicle
from mission.analysis import Analysis, analyse
from mission.record import Record
from mission.settings import Settings, check as check_settings

# `flightstack sitl --speed`: a cap, not a target (the SITL reaches ~30x on a free core). The ground
# station must read the telemetry as fast as it comes, ~600 messages a simulated second at
# mission.fastmav's few microseconds each (pymavlink's parser took ~30 us and held this at 10x), and
# the vehicle sends its frames' packets as few full datagrams, so the socket buffer holds tens of seconds
SITL_SPEED = 50
# through the mocap chain (--mocap natnet) every simulated second carries 120 NatNet frames and as
# many MAVLink poses through two more processes, in wall time: at 10x a shared 2-core machine
# left poses older than the vehicle's 0.5 s mocap timeout, and at 2x a stall of the bridge of a
# quarter second did once (docs/mocap.md); real time leaves it the whole 0.5 s
CHAIN_SPEED = 1


@dataclass(frozen=True)
class Job:
    trial: str
    mode: str
    runs: int
    seed: int
    direct: bool
    out: str | None  # the trial's output folder (the MAVLink job's SITL writes its logs there; None: a temporary one)
    settings: Settings = Settings()  # --set: world overrides and flight-stack parameters
    fixed: dict | None = None  # parameters of the open-loop command (TFB_OUT_MIN = TFB_OUT_MAX)
    mocap: str = "internal"  # "natnet": the MAVLink job's position comes through NatNet and a mocap-bridge
    ulog: bool = False  # the MAVLink job's vehicle also writes its .ulg of every loop signal (~45 % of its frame)

    @property
    def protocol(self) -> protocols.Protocol:
        """The trial with its timeline as the --set changes make it."""
        return protocols.get(self.trial).with_world(self.settings.world)


def fly_job(job: Job, on_run: Callable[[int], None]) -> Record:
    protocol = job.protocol
    params = {**job.settings.params, **(job.fixed or {})}
    if job.direct:
        with direct_vehicle.DirectVehicle(protocol, job.seed, job.settings) as v:
            return script.fly(v, protocol, job.mode, job.runs, on_run, params)
    speed = SITL_SPEED if job.mocap == "internal" else CHAIN_SPEED
    with tempfile.TemporaryDirectory() as tmp:
        logs = str(Path(job.out or tmp) / f"logs-{job.mode}")
        # the mode's parameters from the vehicle's first frame, as in process (trial_vehicle.over_mavlink)
        with trial_vehicle.over_mavlink(protocol, job.seed, speed, logs, job.settings, job.mocap, job.ulog,
                                        script.mode_params(job.mode)) as v:
            return script.fly(v, protocol, job.mode, job.runs, on_run, params)


def _worker(job: Job, done) -> Record:
    return fly_job(job, lambda k: done.put(1))


def import_report() -> None:
    """Import what the report after the jobs needs (scipy.stats, matplotlib: ~2 s of CPU); a cold
    first trial does it while the precompile's last stage keeps one core busy (mission.precompile
    `ensure`'s `meanwhile`), so the thread below finds it done."""
    from mission import plots, report, stats  # noqa: F401

    stats._scipy_stats()


def _prefetch_report() -> threading.Thread:
    """`import_report` (which the analysis and figures waited for on one core while the other
    idled) in a thread while the workers fly: the parent's main thread only waits for them
    meanwhile. (At the lowest priority it starved behind other processes on a busy machine and then
    held the import's lock.)"""
    thread = threading.Thread(target=import_report, name="prefetch-report", daemon=True)
    thread.start()
    return thread


def fly_jobs(jobs: list[Job], workers: int, progress: bool = True, prefetch: bool = False) -> list[Record]:
    """Every job's record, in job order; a progress bar counts finished runs. `prefetch`: the
    report's modules are imported while the workers fly (`_prefetch_report`)."""
    with tqdm(total=sum(j.runs for j in jobs), unit="run", disable=not progress, desc="trial") as bar:
        if workers <= 1:
            return [fly_job(j, lambda k: bar.update(1)) for j in jobs]
        with multiprocessing.Manager() as manager, ProcessPoolExecutor(max_workers=workers) as pool:
            done = manager.Queue()
            # longest jobs first, so the last one to start is a short one
            order = sorted(range(len(jobs)), key=lambda i: -jobs[i].protocol.run_s * jobs[i].runs)
            submitted = {i: pool.submit(_worker, jobs[i], done) for i in order}
            futures = [submitted[i] for i in range(len(jobs))]
            # after the submits: no worker is forked while the thread imports; joined however the
            # jobs end, so no import is left half done when a failed trial's process exits
            prefetching = _prefetch_report() if prefetch else None
            try:
                while not all(f.done() for f in futures):
                    try:
                        done.get(timeout=0.2)
                        bar.update(1)
                    except queues.Empty:
                        pass
                while not done.empty():
                    bar.update(done.get())
                return [f.result() for f in futures]
            finally:
                if prefetching is not None:
                    prefetching.join()


def run_trials(names: list[str], modes: list[str], runs: int | None, seed: int, out: Callable[[str], Path] | None,
               workers: int, direct: bool, progress: bool = True, settings: Settings = Settings(),
               mocap: str = "internal", ulog: bool = False) -> dict[str, Analysis]:
    """Fly, analyse and write every named trial; `out(name)` is that trial's folder (None: write no
    files); `runs` None flies each protocol's own count (the paper's 10); `mocap` "natnet": the
    MAVLink jobs take position through NatNet and a mocap-bridge; `ulog`: their vehicles write a .ulg
    beside the .tlog (mission.trial_vehicle). Bad modes or --set changes raise
    ValueError (settings.SettingsError) before anything flies."""
    for m in modes:
        script.mode_params(m)  # refuse an unknown mode before anything flies
    check_settings(settings, names)
    chosen = {n: protocols.get(n).with_world(settings.world) for n in names}
    folders = {n: out(n) for n in names} if out is not None else {}
    for f in folders.values():
        f.mkdir(parents=True, exist_ok=True)
    commands = {n: balance.calm_command(p, seed, settings) for n, p in chosen.items() if p.open_loop}
    jobs = [
        Job(n, m, runs or p.runs, seed, direct, str(folders[n]) if n in folders else None, settings,
            {"TFB_OUT_MIN": commands[n], "TFB_OUT_MAX": commands[n]} if n in commands else None, mocap, ulog)
        for n, p in chosen.items() for m in (p.modes or modes)
    ]
    records = fly_jobs(jobs, workers, progress, prefetch=bool(folders))
    results = {}
    for name, protocol in chosen.items():
        recs = {j.mode: r for j, r in zip(jobs, records) if j.trial == name}
        a = analyse(protocol, recs, seed, commands.get(name), settings)
        if name in folders:
            from mission import plots, report  # matplotlib: only where files are written (not in a sweep's workers)

            report.write_summary(a, folders[name])
            report.write_timeseries(protocol, a, folders[name])
            plots.all_figures(protocol, a, folders[name])
        results[name] = a
    return results


def run_trial(name: str, modes: tuple[str, ...] = ("thrust", "classic"), runs: int | None = None, seed: int = 1, *,
              overrides: dict | None = None, params: dict | None = None, direct: bool = True, out: Path | None = None,
              workers: int = 1) -> dict:
    """One trial point in this process (what a sweep calls): its summary dict (summary.json's content).
    `overrides`: world constants {"<file>.<dotted.key>": value}; `params`: flight-stack {NAME: value};
    `out`: a folder for its files and figures (None: none written)."""
    s = Settings(dict(overrides or {}), dict(params or {}))
    folder = None if out is None else (lambda n: Path(out))
    return run_trials([name], list(modes), runs, seed, folder, workers, direct, False, s)[name].summary

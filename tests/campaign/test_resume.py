"""Resume: each finished task is recorded atomically under a key of everything that determines it;
an interrupted sweep (a real SIGINT or SIGTERM to a `flightstack sweep` process) re-run with --resume flies
only what had not finished, and the table holds every run once."""

import dataclasses
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from flightstack.cli import main
from mission.campaign import runner, spec
from mission.campaign.table import Store, Task

T = Task("single-rotor-inflow", ("thrust", "classic"), 3, 1, (("fan.jet.test_speed", 4.5),))


def test_task_key_is_stable_and_names_everything_that_determines_the_run():
    assert T.key == Task(**dataclasses.asdict(T) | {"controllers": ("thrust", "classic"), "settings": (("fan.jet.test_speed", 4.5),)}).key
    variants = [
        dataclasses.replace(T, trial="seesaw-inflow"), dataclasses.replace(T, controllers=("thrust",)),
        dataclasses.replace(T, seed=4), dataclasses.replace(T, runs=2),
        dataclasses.replace(T, settings=(("fan.jet.test_speed", 4.5000001),)),
    ]
    assert len({T.key, *(v.key for v in variants)}) == 1 + len(variants)


def test_store_records_atomically_and_merges_only_the_tasks_asked(tmp_path):
    s = Store(tmp_path)
    other = dataclasses.replace(T, seed=9)
    row = {"fan.jet.test_speed": 4.5, "seed": 3, "controller": "thrust", "trial": T.trial, "runs": 1, "max_abs_pitch_deg": 1.25,
           "mean_abs_pitch_deg": 0.1, "runs_hit_limit": 0, "net_thrust_rise_pct": None, "mean_norm_error": None,
           "peak_norm_error": None, "mean_error_m": None, "rms_error_m": None, "max_error_m": None,
           "fraction_thrust_below_classic": None, "task": T.key}
    s.write(T, [row])
    s.write(other, [row | {"seed": 9, "task": other.key}])
    (s.runs / f".{T.key}.123.tmp").write_text("{half")  # what an interrupted write leaves
    assert s.done() == {T.key, other.key}
    s.clean()
    assert not list(s.runs.glob("*.tmp"))
    df = s.merge([T])
    assert len(df) == 1 and df["seed"].tolist() == [3]
    t = pq.read_table(tmp_path / "table.parquet")  # plain Parquet, no code of ours needed
    assert t.column("max_abs_pitch_deg").to_pylist() == [1.25]
    assert str(t.schema.field("rms_error_m").type) == "double" and t.column("rms_error_m").null_count in (0, 1)


def _descendants(pid: int) -> list[int]:
    """Its children and theirs (the local workers are the fork server's children, local_pool.start)."""
    out = subprocess.run(["ps", "-e", "-o", "pid=,ppid="], capture_output=True, text=True).stdout
    parent = {int(a): int(b) for a, b in (line.split() for line in out.splitlines())}
    found, frontier = [], {pid}
    while frontier:
        frontier = {p for p, pp in parent.items() if pp in frontier}
        found += sorted(frontier)
    return found


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = open(f"/proc/{pid}/stat").read().split()[2] if os.path.exists(f"/proc/{pid}/stat") else "X"
    return stat != "Z"


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupted_sweep_resumes_without_flying_a_finished_run_again(tmp_path, tiny_spec, signum, interrupted_sweep):
    # 2 plate heights x 6 seeds = 12 tasks, ~15 ms each on 2 free cores: the signal, sent once the first
    # is recorded, lands with some still to fly (with 4, a fast machine had recorded all of them)
    spec_path = tiny_spec(6, ["thrust"])
    tasks = runner.tasks_of(spec.load(spec_path))
    out = tmp_path / "out"
    store = Store(out)
    code, err, workers = interrupted_sweep([str(spec_path), "--out", str(out), "--workers", "2", "--quiet"], store, signum, _descendants)
    assert code == 130, err
    assert "interrupted" in err and "--resume" in err
    deadline = time.monotonic() + 10  # guard: multiprocessing's resource tracker exits once it reads its pipe's end
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert len(workers) >= 4 and not any(_alive(p) for p in workers)  # the fork server, its 2 workers, the resource tracker: stopped with it
    first = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in store.runs.glob("*.json")}
    assert 1 <= len(first) < len(tasks)
    assert not list(store.runs.glob(".*.tmp"))

    # without --resume the folder is refused, untouched
    assert main(["sweep", str(spec_path), "--out", str(out), "--quiet"]) == 2
    assert {p.name for p in store.runs.glob("*.json")} == set(first)

    assert main(["sweep", str(spec_path), "--out", str(out), "--workers", "2", "--resume", "--quiet"]) == 0
    after = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in store.runs.glob("*.json")}
    assert set(after) == {f"{t.key}.json" for t in tasks}
    assert all(after[n] == first[n] for n in first)  # the finished records were neither rewritten nor replaced
    df = pq.read_table(out / "table.parquet").to_pandas()
    assert len(df) == len(tasks) and df.groupby(["plate.geometry.gap_below_rotor", "seed"]).size().max() == 1

    if signum == signal.SIGINT:  # a record holds what flying its task gives
        t = next(t for t in tasks if f"{t.key}.json" in first)
        assert json.loads((store.runs / f"{t.key}.json").read_text())["rows"] == runner.fly_task(t)

    # everything done: a further --resume flies nothing and rewrites no record
    assert main(["sweep", str(spec_path), "--out", str(out), "--resume", "--quiet"]) == 0
    assert {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in store.runs.glob("*.json")} == after


def test_an_interrupted_write_leaves_no_partial_file(tmp_path):
    """A Ctrl-C between writing a run and renaming it into place removes the temporary file (the
    sweep's parent writes the store: an interrupt can land there) and leaves the old file whole."""
    from mission.campaign.table import _replace_atomically

    target = tmp_path / "run.json"
    target.write_text("old")

    def interrupted(tmp):
        Path(tmp).write_text("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _replace_atomically(target, interrupted)
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["run.json"]

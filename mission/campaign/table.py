"""The sweep's table of runs: one small JSON file per finished task, merged into one Parquet table.

A task (one point and seed, every controller) is recorded the moment it finishes, in
DIR/runs/<key>.json written to a temporary name and renamed into place (atomic on POSIX), so an
interrupted sweep never leaves a half-written record and `--resume` skips exactly the tasks whose
record exists. The key is a hash of everything that determines the run, so a changed spec can
reuse the points it shares with the old one and never mistakes a different point for a done one.
DIR/table.parquet has one row per run (task x controller): the settings, seed, controller and
every summary figure, in plain Parquet columns any Parquet reader opens, and the `code` that flew
it (mission.campaign.version's sources hash, computed where the run flew). DIR/manifest.json
lists the code versions that have flown runs into DIR, so `--resume` can refuse to mix them.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from mission.analysis import SUMMARY_MODE_KEYS
from mission.campaign import version

TABLE = "table.parquet"
RUNS = "runs"
MANIFEST = "manifest.json"
if TYPE_CHECKING:
    import pandas as pd

POINT_KEYS = ("fraction_thrust_below_classic",)  # figures of the point (both controllers), repeated on each row


@dataclass(frozen=True)
class Task:
    trial: str
    controllers: tuple[str, ...]
    seed: int
    runs: int
    settings: tuple[tuple[str, float], ...]  # sorted by key

    @property
    def key(self) -> str:
        return hashlib.sha256(json.dumps(asdict(self), sort_keys=True).encode()).hexdigest()[:20]


def rows(task: Task, summary: dict) -> list[dict]:
    """The table rows of one task's trial summary, one per controller."""
    out = []
    for mode in task.controllers:
        m = summary["modes"][mode]
        out.append({
            **dict(task.settings), "seed": task.seed, "controller": mode, "trial": task.trial,
            **{k: m[k] for k in SUMMARY_MODE_KEYS}, **{k: summary[k] for k in POINT_KEYS}, "task": task.key,
            "code": version.sources_hash(),
        })
    return out


def _replace_atomically(target: Path, write) -> None:
    """write(tmp_path) into a temporary file next to `target`, then rename it over `target`; an
    interrupt (Ctrl-C, SIGTERM) between the two removes the temporary file, so a stopped sweep
    leaves only whole files behind."""
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _write_json(obj, indent=None):
    def write(tmp):
        with open(tmp, "w") as f:
            json.dump(obj, f, indent=indent)  # floats round-trip exactly (repr)
            f.flush()
            os.fsync(f.fileno())

    return write


class Store:
    """DIR/runs/*.json, one per finished task."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.runs = self.root / RUNS

    def done(self) -> set[str]:
        return {p.stem for p in self.runs.glob("*.json")} if self.runs.is_dir() else set()

    def write(self, task: Task, task_rows: list[dict]) -> None:
        self.runs.mkdir(parents=True, exist_ok=True)
        _replace_atomically(self.runs / f"{task.key}.json", _write_json({"task": asdict(task), "rows": task_rows}))

    def code_versions(self) -> list[dict] | None:
        """The code versions (mission.campaign.version.current) that flew runs into DIR, oldest first;
        None when DIR has no manifest (a sweep from before versions were recorded)."""
        p = self.root / MANIFEST
        return json.loads(p.read_text())["code"] if p.is_file() else None

    def add_code_version(self, v: dict) -> None:
        """Record that version `v` flies runs into DIR (once per distinct sources hash)."""
        known = self.code_versions() or []
        if any(k["sources"] == v["sources"] for k in known):
            return
        self.root.mkdir(parents=True, exist_ok=True)
        _replace_atomically(self.root / MANIFEST, _write_json({"code": [*known, v]}, indent=1))

    def read(self, task: Task) -> list[dict]:
        return json.loads((self.runs / f"{task.key}.json").read_text())["rows"]

    def clean(self) -> None:
        """Temporary files of writes an interrupt cut short."""
        for p in [*(self.runs.glob(".*.tmp") if self.runs.is_dir() else ()), *self.root.glob(".manifest.*.tmp")]:
            p.unlink()

    def merge(self, tasks: list[Task]) -> pd.DataFrame:
        """The table of these tasks' finished runs (in task order), written to DIR/table.parquet."""
        import pandas as pd  # here, not at the top: the sweep's workers import this module and need no pandas (~0.5 s each)

        done = self.done()
        records = [r for t in tasks if t.key in done for r in self.read(t)]
        df = pd.DataFrame.from_records(records)
        for k in (*SUMMARY_MODE_KEYS, *POINT_KEYS):
            if k in df:  # a figure the trial does not measure is null: a float NaN column, not an object column
                df[k] = df[k].astype("float64") if k != "runs" else df[k].astype("int64")
        _replace_atomically(self.root / TABLE, lambda tmp: df.to_parquet(tmp, index=False))
        return df

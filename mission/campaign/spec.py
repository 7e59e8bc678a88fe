"""A sweep's spec file (TOML) into the points it flies; a bad spec is refused naming its line and key.

    trial = "hover-over-fan"            # any of `flightstack trial`'s
    controllers = ["thrust", "classic"] # optional, default both (any of mission/modes.py); paired runs share the seed
    seeds = 20                          # seeds 1..20, or a list such as [3, 7, 11]
    runs = 1                            # optional: disturbance runs per flight (default 1)

    [set]                               # optional: the same setting at every point
    "fan.schedule.step_time" = 0.5      # the trial's timeline follows the schedule

    [axes]                              # the grid: every combination of the axes' values
    "fan.jet.test_speed" = [1.8, 3.6, 5.4, 7.2, 9.0]      # a list
    "TFB_KP" = { start = 0.1, stop = 1.0, num = 4 }      # a range, ends included

    [lhs]                               # optional: a Latin-hypercube sample, crossed with the grid
    samples = 16
    seed = 3
    [lhs.axes]
    "fan.jet.turbulence_intensity" = [0.1, 0.3]          # [low, high]

Settings use the keys of `flightstack trial --set`: "<file>.<dotted.key>" for a world constant
(sitl/config/<file>.toml), an UPPER_SNAKE name for a flight-stack parameter. Every value is checked
against the parameter file or table before anything flies.
"""

from __future__ import annotations

import itertools
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from mission import modes, protocols
from mission.campaign import point

TOP_KEYS = {"trial", "controllers", "seeds", "runs", "set", "axes", "lhs"}
CONTROLLERS = ("thrust", "classic")  # the default; any of mission.modes.NAMES may be listed


class SpecError(ValueError):
    """A spec the sweep refuses; the message starts with `file:line: key:`."""


@dataclass(frozen=True)
class Sweep:
    trial: str
    controllers: tuple[str, ...]
    seeds: tuple[int, ...]
    runs: int  # disturbance runs per flight
    axes: tuple[str, ...]  # the keys that vary, in spec order (grid axes, then LHS axes)
    points: tuple[tuple[tuple[str, float], ...], ...]  # every point's full settings (fixed + axes), sorted by key


def _scan_keys(text: str) -> dict[tuple[str, ...], int]:
    """Line number (1-based) of every table header and `key = ...` line, by full key path."""
    lines: dict[tuple[str, ...], int] = {}
    table: tuple[str, ...] = ()
    for n, raw in enumerate(text.splitlines(), 1):
        s = raw.strip()
        if s.startswith("["):
            try:
                d = tomllib.loads(s)
            except tomllib.TOMLDecodeError:
                continue
            path: list[str] = []
            while isinstance(d, (dict, list)) and d:
                d = d[0] if isinstance(d, list) else d
                if isinstance(d, dict):
                    k = next(iter(d))
                    path.append(k)
                    d = d[k]
            table = tuple(path)
            lines.setdefault(table, n)
            continue
        eq = _first_unquoted_eq(s)
        if eq is None:
            continue
        try:
            d = tomllib.loads(s[:eq] + "= 0")
        except tomllib.TOMLDecodeError:
            continue  # a continuation line of a multi-line value
        path = []
        while isinstance(d, dict):
            k = next(iter(d))
            path.append(k)
            d = d[k]
        lines.setdefault(table + tuple(path), n)
    return lines


def _first_unquoted_eq(s: str) -> int | None:
    quote = None
    for i, c in enumerate(s):
        if quote:
            quote = None if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c == "=":
            return i
        elif c == "#":
            return None
    return None


def _show(path: tuple[str, ...]) -> str:
    return ".".join(f'"{k}"' if not k.replace("_", "").replace("-", "").isalnum() else k for k in path)


class _Reader:
    def __init__(self, name: str, text: str) -> None:
        self.name = name
        self.lines = _scan_keys(text)

    def error(self, path: tuple[str, ...], problem: str) -> SpecError:
        line = next((self.lines[path[:k]] for k in range(len(path), 0, -1) if path[:k] in self.lines), None)
        where = f"{self.name}:{line}" if line else self.name
        return SpecError(f"{where}: {_show(path)}: {problem}")

    def number(self, path: tuple[str, ...], v) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(path, f"{v!r} is not a finite number")
        return float(v)

    def integer(self, path: tuple[str, ...], v, low: int) -> int:
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise self.error(path, f"{v!r} is not an integer >= {low}")
        return v

    def table(self, path: tuple[str, ...], v, known: set[str] | None = None) -> dict:
        if not isinstance(v, dict):
            raise self.error(path, f"expected a table, got {v!r}")
        unknown = sorted(set(v) - known) if known is not None else []
        if unknown:
            raise self.error(path + (unknown[0],), f"unknown key (expected {', '.join(sorted(known))})")
        return v


def _axis_values(r: _Reader, path: tuple[str, ...], v) -> list[float]:
    if isinstance(v, list):
        if not v:
            raise r.error(path, "an empty list of values")
        values = [r.number(path, x) for x in v]
        if len(set(values)) != len(values):
            raise r.error(path, f"repeated values in {v}")
        return values
    if isinstance(v, dict):
        t = r.table(path, v, {"start", "stop", "num"})
        missing = sorted({"start", "stop", "num"} - set(t))
        if missing:
            raise r.error(path, f"a range needs start, stop and num (missing {', '.join(missing)})")
        start, stop = r.number(path + ("start",), t["start"]), r.number(path + ("stop",), t["stop"])
        num = r.integer(path + ("num",), t["num"], 1)
        if num > 1 and start == stop:
            raise r.error(path, "a range of several values needs start != stop")
        return [float(x) for x in np.linspace(start, stop, num)]
    raise r.error(path, f"expected a list of values or {{ start, stop, num }}, got {v!r}")


def _lhs(r: _Reader, v) -> tuple[list[str], list[list[float]]]:
    t = r.table(("lhs",), v, {"samples", "seed", "axes"})
    for k in ("samples", "seed", "axes"):
        if k not in t:
            raise r.error(("lhs",), f"a Latin-hypercube sample needs samples, seed and axes (missing {k})")
    n = r.integer(("lhs", "samples"), t["samples"], 1)
    seed = r.integer(("lhs", "seed"), t["seed"], 0)
    axes = r.table(("lhs", "axes"), t["axes"])
    if not axes:
        raise r.error(("lhs", "axes"), "no axes to sample")
    keys, lows, highs = [], [], []
    for key, bounds in axes.items():
        path = ("lhs", "axes", key)
        if not isinstance(bounds, list) or len(bounds) != 2:
            raise r.error(path, f"expected [low, high], got {bounds!r}")
        lo, hi = (r.number(path, b) for b in bounds)
        if not lo < hi:
            raise r.error(path, f"low {lo:g} must be below high {hi:g}")
        keys.append(key)
        lows.append(lo)
        highs.append(hi)
    from scipy.stats import qmc  # here: scipy.stats is ~1 s of imports a grid's sweep (and every worker) never needs

    sample = qmc.scale(qmc.LatinHypercube(d=len(keys), seed=seed).random(n), lows, highs)
    return keys, [[float(x) for x in row] for row in sample]


def parse(text: str, name: str = "spec", check: Callable[[str, list[tuple[str, float]]], list[str | None]] = point.problems
          ) -> Sweep:
    """The sweep a spec's text describes, or SpecError naming the line and key. `check`: each
    setting's problem or None (point.problems, here or on a sweep's worker: local_pool.problems,
    ray_workers.Cluster.problems)."""
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:  # its message carries "(at line L, column C)" when it can
        at = re.search(r"\(at line (\d+), column \d+\)", str(e))
        raise SpecError(f"{name}:{at.group(1)}: not valid TOML: {e}" if at else f"{name}: not valid TOML: {e}") from None
    r = _Reader(name, text)
    r.table((), d, TOP_KEYS)
    if "trial" not in d:
        raise SpecError(f"{name}: trial: missing (one of {', '.join(protocols.PROTOCOLS)})")
    trial = d["trial"]
    if trial not in protocols.PROTOCOLS:
        raise r.error(("trial",), f"{trial!r}: no such trial ({', '.join(protocols.PROTOCOLS)})")
    fixed_modes = protocols.get(trial).modes  # the open-loop trial flies its own mode only
    if fixed_modes and "controllers" in d:
        raise r.error(("controllers",), f"{trial} flies {', '.join(fixed_modes)} only: no controllers to choose")
    controllers = list(fixed_modes) if fixed_modes else d.get("controllers", list(CONTROLLERS))
    if not fixed_modes and (not isinstance(controllers, list) or not controllers or len(set(controllers)) != len(controllers)
            or any(c not in modes.NAMES for c in controllers)):
        raise r.error(("controllers",), f"{controllers!r}: a list of {', '.join(modes.NAMES)}, each once")
    if "seeds" not in d:
        raise SpecError(f"{name}: seeds: missing (a count, or a list of seeds)")
    s = d["seeds"]
    if isinstance(s, list):
        seeds = tuple(r.integer(("seeds",), x, 0) for x in s)
        if not seeds or len(set(seeds)) != len(seeds):
            raise r.error(("seeds",), f"{s!r}: a non-empty list of distinct seeds")
    else:
        seeds = tuple(range(1, r.integer(("seeds",), s, 1) + 1))
    runs = r.integer(("runs",), d.get("runs", 1), 1)

    fixed = {k: r.number(("set", k), v) for k, v in r.table(("set",), d.get("set", {})).items()}
    grid = {k: _axis_values(r, ("axes", k), v) for k, v in r.table(("axes",), d.get("axes", {})).items()}
    lhs_keys, lhs_rows = _lhs(r, d["lhs"]) if "lhs" in d else ([], [[]])
    where = {**{k: ("set", k) for k in fixed}, **{k: ("axes", k) for k in grid}, **{k: ("lhs", "axes", k) for k in lhs_keys}}
    seen: dict[str, tuple[str, ...]] = {}
    for path in [*(("set", k) for k in fixed), *(("axes", k) for k in grid), *(("lhs", "axes", k) for k in lhs_keys)]:
        if path[-1] in seen:
            raise r.error(path, f"also set at {_show(seen[path[-1]])}")
        seen[path[-1]] = path

    # every distinct value of every key, checked alone (the parameter files' bounds are per key)
    values: dict[str, set[float]] = {k: {v} for k, v in fixed.items()}
    for k, vs in grid.items():
        values[k] = set(vs)
    for i, k in enumerate(lhs_keys):
        values[k] = {row[i] for row in lhs_rows}
    items = [(k, v) for k, vs in values.items() for v in sorted(vs)]
    for (k, _), problem in zip(items, check(trial, items)):
        if problem is not None:
            raise r.error(where[k], problem)

    points = []
    for combo in itertools.product(*grid.values()):
        for row in lhs_rows:
            settings = {**fixed, **dict(zip(grid, combo)), **dict(zip(lhs_keys, row))}
            points.append(tuple(sorted(settings.items())))
    return Sweep(trial, tuple(controllers), seeds, runs, (*grid, *lhs_keys), tuple(points))


def load(path: str | Path, check: Callable[[str, list[tuple[str, float]]], list[str | None]] = point.problems) -> Sweep:
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise SpecError(f"{p}: cannot read: {e.strerror}") from None
    return parse(text, str(p), check)

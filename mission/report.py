"""A trial's files: DIR/summary.json, DIR/timeseries.csv (run means and spreads on the common grid),
and the table printed at the end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mission.analysis import SUMMARY_MODE_KEYS, Analysis
from mission.protocols import Protocol


def write_summary(analysis: Analysis, out: Path) -> Path:
    path = out / "summary.json"
    path.write_text(json.dumps(analysis.summary, indent=2) + "\n")
    return path


def timeseries_columns(protocol: Protocol, analysis: Analysis) -> dict[str, np.ndarray]:
    cols = {"tau_s": analysis.tau, "disturbance": protocol.disturbance_level(analysis.tau)}
    for mode, a in analysis.aligned.items():
        cols[f"{mode}_pitch_mean_deg"] = a.pitch_deg.mean(axis=0)
        cols[f"{mode}_pitch_std_deg"] = a.pitch_deg.std(axis=0)
        for k in range(a.thrust.shape[2]):
            cols[f"{mode}_thrust{k}_mean_n"] = a.thrust[:, :, k].mean(axis=0)
        cols[f"{mode}_net_thrust_mean_n"] = a.thrust.sum(axis=2).mean(axis=0)
        if a.error is not None:
            cols[f"{mode}_error_mean_m"] = a.error.mean(axis=0)
    return cols


def write_timeseries(protocol: Protocol, analysis: Analysis, out: Path) -> Path:
    cols = timeseries_columns(protocol, analysis)
    path = out / "timeseries.csv"
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="", fmt="%.6g")
    return path


def _cell(v) -> str:
    if v is None:
        return "-"
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def table(summary: dict) -> str:
    """The summary as an aligned text table, one column per controller."""
    modes = list(summary["modes"])
    rows = [["", *modes]] + [[k, *(_cell(summary["modes"][m][k]) for m in modes)] for k in SUMMARY_MODE_KEYS]
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    lines = [f"trial {summary['trial']}  seed {summary['seed']}"]
    lines += ["  ".join(cell.ljust(w) if c == 0 else cell.rjust(w) for c, (cell, w) in enumerate(zip(r, widths))) for r in rows]
    if summary["fraction_thrust_below_classic"] is not None:
        lines.append(f"fraction of the window with thrust's error below classic's: {summary['fraction_thrust_below_classic']:.3f}")
    return "\n".join(lines)

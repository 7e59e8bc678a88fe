"""From the records of one trial (one per controller) to aligned traces and the summary figures.

The summary's schema is the one of issue 5: `trial`, `seed`, `fraction_thrust_below_classic`, and
under `modes` one object per controller with `runs`, `max_abs_pitch_deg`, `mean_abs_pitch_deg`,
`runs_hit_limit`, `net_thrust_rise_pct`, `mean_norm_error`, `peak_norm_error`, `rms_error_m`,
`max_error_m` (plus `mean_error_m`, and `starts_s`: each run's disturbance start in simulated time). A figure the trial does not measure is null: rig figures for
the rigs, position errors for free flight, net thrust for the dual rig.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mission import metrics
from mission.flight_error import run_errors
from mission.protocols import LIMIT_TOLERANCE_DEG, Protocol
from mission.record import Record

RATE_HZ = 100.0  # the grid: the paper's telemetry rate

SUMMARY_MODE_KEYS = (
    "runs", "max_abs_pitch_deg", "mean_abs_pitch_deg", "runs_hit_limit", "net_thrust_rise_pct",
    "mean_norm_error", "peak_norm_error", "mean_error_m", "rms_error_m", "max_error_m",
)


@dataclass(frozen=True)
class Aligned:
    """One controller's runs on the common grid."""

    pitch_deg: np.ndarray  # (runs, n)
    thrust: np.ndarray  # (runs, n, rotors), N
    error: np.ndarray | None  # (runs, n), m; free flight only


@dataclass(frozen=True)
class Analysis:
    tau: np.ndarray  # s from disturbance start
    aligned: dict[str, Aligned]
    summary: dict


def align_record(rec: Record, tau: np.ndarray) -> Aligned:
    starts = rec.starts_us
    pitch = np.stack([metrics.align(rec.pitch.t_us, rec.pitch.values, s, tau) for s in starts])
    thrust = np.stack([metrics.align(rec.thrust.t_us, rec.thrust.values, s, tau).reshape(tau.size, -1) for s in starts])
    error = None
    if rec.position is not None and rec.setpoint is not None:
        error = run_errors(rec.position, rec.setpoint, starts, tau)
    return Aligned(np.degrees(pitch), thrust, error)


def analyse(protocol: Protocol, records: dict[str, Record], seed: int) -> Analysis:
    """Align every run and compute the summary."""
    limit_deg = protocol.limit_deg
    tau = metrics.time_grid(protocol.before[0], protocol.window[1], RATE_HZ)
    aligned = {mode: align_record(rec, tau) for mode, rec in records.items()}
    modes: dict[str, dict] = {}
    for mode, a in aligned.items():
        rig = metrics.rig_figures(a.pitch_deg, tau, protocol.window, math.inf if limit_deg is None else limit_deg, LIMIT_TOLERANCE_DEG)
        modes[mode] = {
            "runs": int(a.pitch_deg.shape[0]),
            "max_abs_pitch_deg": rig.max_abs_pitch_deg,
            "mean_abs_pitch_deg": rig.mean_abs_pitch_deg,
            "runs_hit_limit": None if limit_deg is None else rig.runs_hit_limit,
            "net_thrust_rise_pct": (
                metrics.net_thrust_rise_pct(a.thrust.sum(axis=2), tau, protocol.before, protocol.window) if protocol.net_thrust else None
            ),
        }
    errors = {m: a.error for m, a in aligned.items() if a.error is not None}
    figures = metrics.error_figures(errors, tau, protocol.window) if errors else {}
    for mode in modes:
        f = figures.get(mode)
        for key in ("mean_norm_error", "peak_norm_error", "mean_error_m", "rms_error_m", "max_error_m"):
            modes[mode][key] = None if f is None else getattr(f, key)
    fraction = None
    if {"thrust", "classic"} <= errors.keys():
        fraction = metrics.fraction_below(errors["thrust"].mean(axis=0), errors["classic"].mean(axis=0), tau, protocol.window)
    summary = {
        "trial": protocol.name,
        "seed": seed,
        "fraction_thrust_below_classic": fraction,
        "window_s": list(protocol.window),
        "modes": {m: {**{k: modes[m][k] for k in SUMMARY_MODE_KEYS}, "starts_s": [t * 1e-6 for t in records[m].starts_us]} for m in modes},
    }
    return Analysis(tau, aligned, summary)

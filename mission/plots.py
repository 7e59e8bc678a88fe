"""The paper's figures as PNG files (matplotlib, Agg: no display needed)."""

from __future__ import annotations

import os
import sys
import traceback
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from mission import metrics  # noqa: E402
from mission.analysis import Analysis  # noqa: E402
from mission.protocols import Protocol  # noqa: E402

COLOURS = {"thrust": "tab:blue", "classic": "tab:red"}


def _overlay(ax, protocol: Protocol, tau: np.ndarray) -> None:
    """The disturbance input (not to scale, as in the paper's figures) on a right-hand axis."""
    twin = ax.twinx()
    twin.fill_between(tau, protocol.disturbance_level(tau), step="post", color="tab:green", alpha=0.15)
    twin.set_ylim(0, 1.05)
    twin.set_ylabel("fan throttle" if protocol.disturbance == "fan" else "plate in", color="tab:green")


def _save(fig, out: Path, name: str) -> Path:
    path = out / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def pitch(protocol: Protocol, a: Analysis):
    modes = list(a.aligned)
    fig, axes = plt.subplots(len(modes), 1, figsize=(8, 2.8 * len(modes)), sharex=True, sharey=True, squeeze=False)
    for ax, mode in zip(axes[:, 0], modes):
        p = a.aligned[mode].pitch_deg
        m, s = p.mean(axis=0), p.std(axis=0)
        ax.plot(a.tau, m, color=COLOURS.get(mode), label=f"{mode}: mean of {p.shape[0]} runs")
        ax.fill_between(a.tau, m - s, m + s, color=COLOURS.get(mode), alpha=0.3, label="+/- 1 std")
        ax.set_ylabel("pitch (deg)\n" + ("nose up +" if protocol.flight else "+ = rotor-0 side down"))
        ax.legend(loc="upper left", fontsize=8)
        _overlay(ax, protocol, a.tau)
    axes[-1, 0].set_xlabel("time from disturbance start (s)")
    fig.suptitle(f"{protocol.name}: pitch")
    return fig


def thrust(protocol: Protocol, a: Analysis):
    modes = list(a.aligned)
    fig, axes = plt.subplots(len(modes), 1, figsize=(8, 2.8 * len(modes)), sharex=True, sharey=True, squeeze=False)
    for ax, mode in zip(axes[:, 0], modes):
        t = a.aligned[mode].thrust
        for k in range(t.shape[2]):
            ax.plot(a.tau, t[:, :, k].mean(axis=0), label=f"rotor {k}")
        ax.set_ylabel(f"{mode}: thrust (N)")
        ax.legend(loc="upper left", fontsize=8)
        _overlay(ax, protocol, a.tau)
    axes[-1, 0].set_xlabel("time from disturbance start (s)")
    fig.suptitle(f"{protocol.name}: measured rotor thrust, mean over runs")
    return fig


def net_thrust(protocol: Protocol, a: Analysis):
    fig, ax = plt.subplots(figsize=(8, 3))
    for mode, al in a.aligned.items():
        ax.plot(a.tau, al.thrust.sum(axis=2).mean(axis=0), color=COLOURS.get(mode), label=mode)
    ax.set_ylabel("net thrust (N)")
    ax.set_xlabel("time from disturbance start (s)")
    ax.legend(loc="upper left", fontsize=8)
    _overlay(ax, protocol, a.tau)
    fig.suptitle(f"{protocol.name}: net thrust, mean over runs")
    return fig


def norm_error(protocol: Protocol, a: Analysis):
    ebar = {m: al.error.mean(axis=0) for m, al in a.aligned.items() if al.error is not None}
    norm = metrics.normalize(ebar, metrics.window_mask(a.tau, protocol.window))
    fig, ax = plt.subplots(figsize=(8, 3))
    for mode, e in norm.items():
        ax.plot(a.tau, e, color=COLOURS.get(mode), label=mode)
    ax.set_ylabel("normalised 3D position error")
    ax.set_xlabel("time from disturbance start (s)")
    ax.legend(loc="upper left", fontsize=8)
    _overlay(ax, protocol, a.tau)
    fig.suptitle(f"{protocol.name}: run-averaged position error / its maximum over both controllers")
    return fig


def open_loop_thrust(protocol: Protocol, a: Analysis):
    """The paper's Fig. vortex-effects-open-loop: the fixed-command rotor's measured thrust through
    the disturbance (every run, their mean and spread), the disturbance intensity overlaid."""
    t = a.aligned[next(iter(a.aligned))].thrust[:, :, 0]
    o = a.summary["open_loop"]
    m, s = t.mean(axis=0), t.std(axis=0)
    fig, ax = plt.subplots(figsize=(8, 3.4))
    for run in t:
        ax.plot(a.tau, run, color="tab:blue", alpha=0.15, lw=0.6)
    ax.plot(a.tau, m, color="tab:blue", label=f"mean of {t.shape[0]} runs")
    ax.fill_between(a.tau, m - s, m + s, color="tab:blue", alpha=0.25, label="+/- 1 std")
    ax.axhline(o["thrust_before_n"], color="k", ls="--", lw=0.8, label=f"before: {o['thrust_before_n']:.3f} N")
    ax.set_ylabel("measured thrust (N)")
    ax.set_xlabel("time from disturbance start (s)")
    ax.legend(loc="lower left", fontsize=8)
    _overlay(ax, protocol, a.tau)
    fig.suptitle(f"{protocol.name}: rig locked level, rotor at a fixed throttle {o['command_throttle']:.3f}; "
                 f"at 100 %: x{o['thrust_at_peak_ratio']:.2f}", fontsize=10)
    return fig


def all_figures(protocol: Protocol, a: Analysis, out: Path, processes: bool = True) -> list[Path]:
    """Every figure of the trial, as out/<name>.png. `processes`: each but the last is drawn in a
    forked copy of this process, side by side (the figures were ~1 s of one core after the jobs,
    while the other idled); the files are the same bytes either way."""
    if protocol.open_loop:  # the beam is held: its pitch says nothing
        figures = [("thrust.png", open_loop_thrust)]
    else:
        figures = [("pitch.png", pitch), ("thrust.png", thrust)]
        if protocol.net_thrust:
            figures.append(("net_thrust.png", net_thrust))
        if any(al.error is not None for al in a.aligned.values()):
            figures.append(("norm_error.png", norm_error))
    forked = processes and hasattr(os, "fork")
    children = [_forked(name, make, protocol, a, out) for name, make in figures[:-1]] if forked else []
    for name, make in figures[len(children):]:
        _save(make(protocol, a), out, name)
    failed = [name for (name, _), pid in zip(figures, children) if os.waitpid(pid, 0)[1] != 0]
    if failed:
        raise RuntimeError(f"figure(s) {', '.join(failed)} failed (the traceback is on stderr above)")
    return [out / name for name, _ in figures]


def _forked(name: str, make, protocol: Protocol, a: Analysis, out: Path) -> int:
    """The pid of a fork that draws and saves one figure, then exits (1, the traceback on stderr, if it failed)."""
    pid = os.fork()
    if pid:
        return pid
    code = 1
    try:
        _save(make(protocol, a), out, name)
        code = 0
    except BaseException:  # noqa: BLE001 (the parent reports it; the fork must never return into its caller)
        traceback.print_exc()
    finally:
        sys.stderr.flush()
        os._exit(code)

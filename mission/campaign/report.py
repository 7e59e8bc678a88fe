"""A sweep's report from its table: per axis, each figure of each controller with its interval over
seeds and the paired differences with their intervals and tests (two controllers: the first minus
the second; more: every mode against classic and against thrust), as a markdown file and one PNG
per axis (DIR/report/).

At each value of an axis, a controller's sample at a seed is its figure averaged over the other
axes' values (a one-axis sweep: the figure itself), so the seed stays the unit of replication.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from mission.analysis import SUMMARY_MODE_KEYS, baselines_of  # noqa: E402
from mission import stats  # noqa: E402

REPORT = "report"
SEED = 0  # the bootstrap's generator: the same table always gives the same report
ALL = "(all points)"  # the one group of a sweep without axes
MARGIN_IN = (0.95, 0.2, 0.55, 0.45)  # a figure's left, right, bottom, top margins
TICKS = 4  # at most this many intervals between ticks per axis


def metrics_of(df: pd.DataFrame) -> list[str]:
    """The summary figures this trial measures (a figure it does not measure is all null)."""
    return [k for k in SUMMARY_MODE_KEYS if k != "runs" and k in df and df[k].notna().any()]


@dataclass(frozen=True, slots=True)
class Estimate:
    mean: float
    ci: tuple[float, float] | None  # percentile bootstrap over seeds; None with fewer than 2
    n: int  # seeds


def pairs_of(controllers: list[str]) -> list[tuple[str, str]]:
    """The differences a report gives: with two controllers the first minus the second; with more,
    every mode against classic and against thrust where those flew (mission.analysis.baselines_of,
    as a trial's summary pairs them)."""
    if len(controllers) == 2:
        return [(controllers[0], controllers[1])]
    return [(m, b) for m in controllers for b in baselines_of(m) if b in controllers]


def axis_rows(df: pd.DataFrame, axis: str | None, controllers: list[str], metric: str) -> list[dict]:
    """One row per value of the axis: each controller's Estimate (None without data), and under
    "paired" each of pairs_of(controllers)'s mission.stats.Paired difference over the two's common
    seeds (None without one)."""
    groups = [(ALL, df)] if axis is None else [(v, df[df[axis] == v]) for v in sorted(df[axis].unique())]
    out = []
    for value, g in groups:
        per_seed = {c: g[g.controller == c].groupby("seed")[metric].mean().dropna() for c in controllers}
        row: dict = {"value": value, "paired": {}}
        for c, s in per_seed.items():
            row[c] = Estimate(float(s.mean()), stats.bootstrap_ci(s.to_numpy(), SEED), len(s)) if len(s) else None
        for a, b in pairs_of(controllers):
            common = per_seed[a].index.intersection(per_seed[b].index)
            row["paired"][(a, b)] = (stats.paired(per_seed[a][common].to_numpy(), per_seed[b][common].to_numpy(), SEED)
                                     if len(common) else None)
        out.append(row)
    return out


def _ci(mean: float, ci: tuple[float, float] | list[float] | None, n: int) -> str:
    if ci is None:
        return f"{mean:.4g} (n={n})"
    return f"{mean:.4g} [{ci[0]:.4g}, {ci[1]:.4g}]"


def _est(e: Estimate | None) -> str:
    return "-" if e is None else _ci(e.mean, e.ci, e.n)


def _diff(p) -> Estimate | None:
    return None if p is None else Estimate(p.diff_mean, None if p.ci95_bootstrap is None else tuple(p.ci95_bootstrap), p.n)


def _value(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _markdown(axis: str | None, metric: str, controllers: list[str], rows: list[dict]) -> list[str]:
    """The controllers' means, one row per axis value; then the paired differences, one row per
    value and pair."""
    head = [axis or "point", *(f"{c} mean [95 % CI]" for c in controllers)]
    lines = [f"#### {metric}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join([_value(r["value"]), *(_est(r[c]) for c in controllers)]) + " |" for r in rows]
    if not any(r["paired"] for r in rows):
        return lines + [""]
    head = [axis or "point", "difference", "mean [95 % CI]", "p (Wilcoxon)", "seeds"]
    lines += ["", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        for (a, b), p in r["paired"].items():
            cells = ["-", "-", "0"] if p is None else [_est(_diff(p)), "-" if p.wilcoxon_p is None else f"{p.wilcoxon_p:.3g}", str(p.n)]
            lines.append("| " + " | ".join([_value(r["value"]), f"{a} - {b}", *cells]) + " |")
    return lines + [""]


def errorbars(ax, x, intervals, label, color=None):
    pts = [(xi, i) for xi, i in zip(x, intervals) if i is not None]
    if not pts:
        return
    xs = np.array([p[0] for p in pts], dtype=float)
    m = np.array([p[1].mean for p in pts])
    lo = np.array([p[1].ci[0] if p[1].ci else p[1].mean for p in pts])
    hi = np.array([p[1].ci[1] if p[1].ci else p[1].mean for p in pts])
    yerr = np.vstack([m - lo, hi - m])
    ax.errorbar(xs, m, yerr=yerr, marker="o", capsize=3, label=label, color=color)


def _figure(axis: str, controllers: list[str], per_metric: dict[str, list[dict]], path: Path) -> None:
    """Per metric a row: the controllers' means, then one panel of differences per subtrahend
    (with all modes: against classic, against thrust)."""
    pairs = pairs_of(controllers)
    against = list(dict.fromkeys(b for _, b in pairs))
    cols = 1 + len(against)
    width, height = 5 * cols, 2.4 * len(per_metric)
    fig, axs = plt.subplots(len(per_metric), cols, figsize=(width, height), squeeze=False, sharex=True)
    # fixed margins in inches, room for the tick labels, the metric's name and the axis's: tight_layout
    # would draw the figure once more to measure them (~0.4 s of the ~1 s a figure costs)
    fig.subplots_adjust(left=MARGIN_IN[0] / width, right=1 - MARGIN_IN[1] / width, bottom=MARGIN_IN[2] / height,
                        top=1 - MARGIN_IN[3] / height, wspace=0.25, hspace=0.15)
    for k, (metric, rows) in enumerate(per_metric.items()):
        x = [r["value"] for r in rows]
        for c in controllers:
            errorbars(axs[k, 0], x, [r[c] for r in rows], c)
        axs[k, 0].set_ylabel(metric, fontsize=8)
        for j, b in enumerate(against, 1):
            for a, b2 in pairs:
                if b2 == b:
                    errorbars(axs[k, j], x, [_diff(r["paired"][(a, b)]) for r in rows], f"{a} - {b}")
            axs[k, j].axhline(0.0, color="k", lw=0.6)
        if k == 0:
            for a in axs[0]:
                a.legend(fontsize=7)
    for a in axs[-1]:
        a.set_xlabel(axis)
    for a in axs.flat:  # each tick is an object drawn and laid out: ~60 % of a figure's time with the default ~7
        a.locator_params(nbins=TICKS)
    values = sorted({r["value"] for rows in per_metric.values() for r in rows})
    if len(values) <= TICKS + 1:  # a grid axis's few values: ticked where the sweep flew
        axs[-1, 0].set_xticks(values)
    fig.suptitle(f"mean over seeds with 95 % bootstrap CI, against {axis}", fontsize=9, y=1 - 0.1 / height, va="top")
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _file_name(axis: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", axis) + ".png"


def write(df: pd.DataFrame, axes: list[str], controllers: list[str], out: Path) -> Path:
    """DIR/report/report.md and one PNG per axis; the markdown's path."""
    folder = Path(out) / REPORT
    folder.mkdir(parents=True, exist_ok=True)
    trial = df["trial"].iloc[0] if len(df) else "-"
    lines = [f"# Sweep of {trial}", "",
             f"{len(df)} runs, {df['seed'].nunique() if len(df) else 0} seeds, controllers {', '.join(controllers)}. "
             "Means over seeds with 95 % percentile-bootstrap intervals; the differences are paired by seed.", ""]
    for axis in axes or [None]:
        per_metric = {m: axis_rows(df, axis, controllers, m) for m in metrics_of(df)}
        lines += [f"## {axis or 'all points'}", ""]
        if axis is not None and per_metric:
            _figure(axis, controllers, per_metric, folder / _file_name(axis))
            lines += [f"![{axis}]({_file_name(axis)})", ""]
        for metric, rows in per_metric.items():
            lines += _markdown(axis, metric, controllers, rows)
    path = folder / "report.md"
    path.write_text("\n".join(lines))
    return path

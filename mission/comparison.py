"""docs/comparison.md's tables and figures from a `flightstack trial all --modes ...` output folder.

    python -m mission.comparison RESULTS/all-<time> [--figures DIR] [--max-kb 120]
    python -m mission.comparison --sweep RESULTS/sweep-<spec>-<time> [--figures DIR]

prints, in markdown, the all-mode headline table (per trial the figure that trial is about: max
|pitch| everywhere, the see-saw's net thrust, the quad's mean normalised error), then per trial its
metrics table and its paired differences against classic and thrust (summary.json's
`differences`, mission.analysis), and writes one figure per trial (the modes' run-averaged traces
from timeseries.csv) into DIR, refusing one larger than --max-kb (docs/ keeps small files only).

A difference is marked * when its paired t-test gives p < 0.05 (its Student-t interval excludes
0) and ** when the Wilcoxon signed-rank test does too; with n runs the exact two-sided Wilcoxon p
cannot go below 2 / 2^n (0.0625 at n = 5), so with few runs only * can show.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

from mission import protocols
from mission.analysis import RATE_HZ  # timeseries.csv's grid

ALPHA = 0.05
SMOOTH = 50  # grid points of the net thrust's running mean in the figure: the jet's turbulence hides its level at 100 Hz
# per trial's kind, the summary figures of its metrics table (key, column heading, scale)
COMMON = (("max_abs_pitch_deg", "max \\|pitch\\| (deg)", 1.0), ("mean_abs_pitch_deg", "mean \\|pitch\\| (deg)", 1.0))
RIG = (("runs_hit_limit", "runs at the stop", 1.0),)
NET = (("net_thrust_rise_pct", "net thrust rise (%)", 1.0),)
FLIGHT = (("mean_norm_error", "mean normalised error", 1.0), ("rms_error_m", "RMS error (mm)", 1e3),
          ("max_error_m", "max error (mm)", 1e3))
# the per-run metrics whose paired differences the tables give
DIFF_KEYS = {"rig": ("max_abs_pitch_deg",), "net": ("max_abs_pitch_deg", "net_thrust_rise_pct"),
             "flight": ("max_abs_pitch_deg", "mean_error_m")}
DIFF_NAMES = {"max_abs_pitch_deg": "max \\|pitch\\| (deg)", "net_thrust_rise_pct": "net thrust rise (pp)",
              "mean_error_m": "mean error (mm)"}
DIFF_SCALE = {"mean_error_m": 1e3}
TITLES = {"rotor-in-fan": "the single rotor locked level at a fixed command in the fan's inflow (open loop, no controller)",
          "single-rotor-inflow": "the single rotor in the fan's inflow", "seesaw-inflow": "the see-saw, rotor 0 in the fan's inflow",
          "seesaw-crosswind": "the see-saw in the crosswind", "seesaw-ground-effect": "the see-saw over the moving plate (ground effect)",
          "hover-over-fan": "the quad hovering over the fan"}
# what every flight says (mode changes, arming, the landing's disarm): not listed
ROUTINE = re.compile(r"^(Mode [A-Z_]+|Arming motors|Disarming motors|Landed: disarming)$")
COLOURS = {"classic": "tab:red", "thrust": "tab:blue", "fc": "tab:green", "fc-thrust": "tab:olive", "rpm": "tab:purple",
           "power": "tab:orange", "indi": "tab:brown"}


def kind(trial: str) -> str:
    p = protocols.get(trial)
    return "open" if p.open_loop else "flight" if p.flight else "net" if p.net_thrust else "rig"


def columns(trial: str) -> tuple[tuple[str, str, float], ...]:
    return {"rig": COMMON + RIG, "net": COMMON + RIG + NET, "flight": COMMON + FLIGHT}[kind(trial)]


def _num(v, scale: float = 1.0) -> str:
    if v is None:
        return "-"
    return str(v) if isinstance(v, int) else f"{v * scale:.3f}" if abs(v * scale) < 1 else f"{v * scale:.2f}"


def mark(p: dict) -> str:
    """'**' / '*' / '' for a paired difference's tests (module docstring)."""
    t, w = p["t_test_p"], p["wilcoxon_p"]
    if t is None or t >= ALPHA:
        return ""
    return "**" if w is not None and w < ALPHA else "*"


def difference(p: dict | None, scale: float = 1.0) -> str:
    """'mean [t interval]' with its mark; '-' when the summary holds none."""
    if p is None:
        return "-"
    ci, m = p["ci95"], p["diff_mean"] * scale
    f = "+.2f" if abs(m) >= 0.1 else "+.3f"  # a difference near zero keeps a digit more
    span = "" if ci is None else f" [{ci[0] * scale:{f}}, {ci[1] * scale:{f}}]"
    return f"{m:{f}}{span}{mark(p)}"


def _pair(summary: dict, mode: str, base: str, key: str) -> dict | None:
    d = summary.get("differences", {}).get(mode, {}).get(f"vs_{base}")
    return None if d is None else d["metrics"].get(key)


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head), *("| " + " | ".join(r) + " |" for r in rows)]


def _said(summary: dict) -> dict[str, list[list]]:
    texts = summary.get("vehicle_texts", {})
    return {m: [t for t in texts.get(m, []) if not ROUTINE.match(t[1])] for m in summary["modes"]}


def common_texts(summary: dict) -> list[list]:
    """What the vehicle said, beyond the routine, under every mode alike (the rig's or the world's,
    not a mode's), as the first mode said it."""
    said = list(_said(summary).values())
    if len(said) < 2:
        return []
    return [t for t in said[0] if all(t[1] in {u[1] for u in other} for other in said[1:])]


def notable_texts(summary: dict) -> dict[str, list[list]]:
    """Per mode, what the vehicle said beyond the routine and beyond what it said under every mode
    alike (verdicts, failsafes)."""
    common = {t[1] for t in common_texts(summary)}
    return {m: [t for t in said if t[1] not in common] for m, said in _said(summary).items()}


def texts_lines(summary: dict) -> list[str]:
    notes, common = notable_texts(summary), common_texts(summary)
    starts = next(iter(summary["modes"].values()))["starts_s"]
    out = ["What the vehicle said beyond arming, modes and the landing (vehicle time; the runs span "
           f"{starts[0]:g}-{starts[-1] + summary['window_s'][1]:g} s):", ""]
    if common:
        out.append("- under every mode: " + "; ".join(f"{t:.2f} s {text}" for t, text in common))
    out += [f"- {m}: " + "; ".join(f"{t:.2f} s {text}" for t, text in said) for m, said in notes.items() if said]
    return out if len(out) > 2 else ["The vehicle said nothing beyond arming, modes and the landing under any mode."]


def trial_tables(summary: dict) -> list[str]:
    """One trial's markdown: its metrics per mode, then its paired differences."""
    trial, modes = summary["trial"], summary["modes"]
    if kind(trial) == "open":
        o = summary["open_loop"]
        return _table(["runs", "command throttle", "thrust before (N)", "at 100 % (x before)", "RMS at 100 % (x before)", "after (x before)"],
                      [[str(o["runs"]), f"{o['command_throttle']:.4f}", f"{o['thrust_before_n']:.3f}", f"{o['thrust_at_peak_ratio']:.3f}",
                        f"{o['thrust_rms_at_peak_ratio']:.3f}", f"{o['thrust_after_ratio']:.3f}"]])
    cols = columns(trial)
    lines = _table(["mode", *(c[1] for c in cols)], [[m, *(_num(v[k], s) for k, _, s in cols)] for m, v in modes.items()])
    keys = DIFF_KEYS[kind(trial)]
    head = ["mode", *(f"{DIFF_NAMES[k]} vs {b}" for k in keys for b in ("classic", "thrust"))]
    rows = [[m, *(difference(_pair(summary, m, b, k), DIFF_SCALE.get(k, 1.0)) for k in keys for b in ("classic", "thrust"))]
            for m in modes if m != "classic"]
    n = next(iter(modes.values()))["runs"]
    return lines + ["", *texts_lines(summary), "", f"Paired differences (mode minus baseline, run k against run k, n = {n}; 95 % Student-t interval; "
                        f"* paired t p < {ALPHA}, ** Wilcoxon too):", "", *_table(head, rows)]


def headline(summaries: dict[str, dict]) -> list[str]:
    """The all-mode table: a row per mode, per trial the figure that trial is about, with * / **
    where the mode differs from classic (c) or thrust (t), and † where the vehicle said more than
    the routine while it flew (texts_lines: a verdict that sent a rotor to the bypass, a failsafe)."""
    cols = []
    for trial, s in summaries.items():
        k = kind(trial)
        if k == "open":
            continue
        cols.append((trial, "max_abs_pitch_deg", "max_abs_pitch_deg", f"{trial} max \\|pitch\\| (deg)"))
        if k == "net":
            cols.append((trial, "net_thrust_rise_pct", "net_thrust_rise_pct", f"{trial} net thrust (%)"))
        if k == "flight":
            cols.append((trial, "mean_norm_error", "mean_error_m", f"{trial} mean norm. error"))
    modes = list(dict.fromkeys(m for t, *_ in cols for m in summaries[t]["modes"]))
    rows = []
    for m in modes:
        cells = [m]
        for trial, key, diff_key, _ in cols:
            s = summaries[trial]
            v = s["modes"].get(m, {}).get(key)
            tags = "".join(f"{b[0]}{mark(p)}" for b in ("classic", "thrust") if (p := _pair(s, m, b, diff_key)) and mark(p))
            said = "†" if notable_texts(s).get(m) else ""
            cells.append(_num(v) + (f" ({tags})" if tags else "") + said)
        rows.append(cells)
    return _table(["mode", *(c[3] for c in cols)], rows)


SWEEP_METRICS = {"max_abs_pitch_deg": ("max |pitch| (deg)", 1.0), "mean_abs_pitch_deg": ("mean |pitch| (deg)", 1.0),
                 "mean_norm_error": ("mean normalised error", 1.0), "rms_error_m": ("RMS error (mm)", 1e3),
                 "net_thrust_rise_pct": ("net thrust rise (%)", 1.0)}


def sweep_tables(df, axis: str, controllers: list[str]) -> list[str]:
    """A sweep's table (mission.campaign.table) per metric it measures: a row per axis value, a
    column per controller with its mean over seeds, tagged c / t (and * / ** as above) where its
    difference against classic / thrust, paired by seed, is significant."""
    from mission.campaign import report

    lines = []
    for metric in (m for m in SWEEP_METRICS if m in report.metrics_of(df)):
        name, scale = SWEEP_METRICS[metric]
        rows = []
        for r in report.axis_rows(df, axis, controllers, metric):
            cells = [f"{r['value']:.6g}"]
            for c in controllers:
                tags = " ".join(f"{b[0]}{mark(p.as_dict())}" for (a, b), p in r["paired"].items() if a == c and p and mark(p.as_dict()))
                cells.append("-" if r[c] is None else _num(r[c].mean, scale) + (f" ({tags})" if tags else ""))
            rows.append(cells)
        lines += [f"{name}, mean over {int(df['seed'].nunique())} seeds:", "", *_table([axis, *controllers], rows), ""]
    return lines


FIGURE_SWEEP_METRICS = ("max_abs_pitch_deg", "rms_error_m")


def sweep_figure(df, axis: str, controllers: list[str], path: Path) -> Path:
    """Per metric of FIGURE_SWEEP_METRICS the sweep measures, every controller's mean over seeds with
    its 95 % bootstrap interval against the axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mission.campaign import report

    metrics = [m for m in FIGURE_SWEEP_METRICS if m in report.metrics_of(df)]
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.4), squeeze=False)
    for ax, metric in zip(axes[0], metrics):
        name, scale = SWEEP_METRICS[metric]
        rows = report.axis_rows(df, axis, controllers, metric)
        for c in controllers:
            est = [None if r[c] is None else report.Estimate(r[c].mean * scale, r[c].ci and (r[c].ci[0] * scale, r[c].ci[1] * scale), r[c].n)
                   for r in rows]
            report.errorbars(ax, [r["value"] for r in rows], est, c, COLOURS.get(c))
        ax.set_ylabel(name, fontsize=8)
        ax.set_xlabel(axis, fontsize=8)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{df['trial'].iloc[0]}: mean over {int(df['seed'].nunique())} seeds, 95 % bootstrap interval", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)
    return path


def read_timeseries(path: Path) -> dict[str, np.ndarray]:
    names = path.read_text().split("\n", 1)[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


def traces(summary: dict, ts: dict[str, np.ndarray]) -> dict[str, tuple[str, dict[str, np.ndarray]]]:
    """The figure's panels, {panel: (axis label, {mode: trace on ts["tau_s"]})}: pitch; the net
    thrust's rise over its value before the disturbance (the see-saw, %, a running mean) or the
    position error over the worst mode's peak (the quad); the open-loop rotor's thrust alone."""
    k, tau = kind(summary["trial"]), ts["tau_s"]
    before, modes = tau < 0, list(summary["modes"])
    if k == "open":
        return {"thrust0": ("thrust / thrust before", {m: ts[f"{m}_thrust0_mean_n"] / ts[f"{m}_thrust0_mean_n"][before].mean()
                                                        for m in modes})}
    out = {"pitch": ("pitch (deg)", {m: ts[f"{m}_pitch_mean_deg"] for m in modes})}
    if k == "net":
        box = np.ones(SMOOTH) / SMOOTH
        rise = {m: 100.0 * (ts[f"{m}_net_thrust_mean_n"] / ts[f"{m}_net_thrust_mean_n"][before].mean() - 1.0) for m in modes}
        # the running mean over the edges would average in zeros: 'valid' and padded with the raw ends
        out["net"] = (f"net thrust rise (%),\n{SMOOTH / RATE_HZ:g} s running mean",
                      {m: np.r_[r[:SMOOTH // 2], np.convolve(r, box, mode="valid"), r[len(r) - (SMOOTH - 1 - SMOOTH // 2):]]
                       for m, r in rise.items()})
    if k == "flight":
        peak = max(ts[f"{m}_error_mean_m"][tau >= 0].max() for m in modes)
        out["error"] = ("position error / worst", {m: ts[f"{m}_error_mean_m"] / peak for m in modes})
    return out


def figure(summary: dict, ts: dict[str, np.ndarray], path: Path) -> Path:
    """traces() drawn, every mode on one axis per panel, the disturbance shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tau, panels = ts["tau_s"], traces(summary, ts)
    fig, axes = plt.subplots(len(panels), 1, figsize=(7.5, 2.6 * len(panels)), sharex=True, squeeze=False)
    for ax, (label, lines) in zip(axes[:, 0], panels.values()):
        for m, y in lines.items():
            ax.plot(tau, y, lw=0.9, color=COLOURS.get(m), label=m)
        ax.set_ylabel(label, fontsize=8)
        twin = ax.twinx()
        twin.fill_between(tau, ts["disturbance"], step="post", color="tab:green", alpha=0.12, lw=0)
        twin.set_ylim(0, 1.05)
        twin.set_yticks([])
    axes[0, 0].legend(fontsize=7, ncol=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False)
    axes[-1, 0].set_xlabel("time from the disturbance start (s); shaded: the disturbance", fontsize=8)
    n = next(iter(summary["modes"].values()))["runs"]
    fig.suptitle(f"{summary['trial']}: mean of {n} runs per mode, seed {summary['seed']}", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=72)
    plt.close(fig)
    return path


def folders(root: Path) -> dict[str, Path]:
    """Every trial's folder under ROOT (a trial's folder or `trial all`'s), in the trials' order."""
    found = {json.loads(p.read_text())["trial"]: p.parent for p in Path(root).glob("**/summary.json")}
    if not found:
        raise ValueError(f"{root}: no summary.json below it")
    return {t: found[t] for t in protocols.PROTOCOLS if t in found}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mission.comparison", description=__doc__.split("\n\n")[0])
    ap.add_argument("root", type=Path, help="a `flightstack trial` output folder")
    ap.add_argument("--figures", type=Path, help="write <trial>.png per trial here")
    ap.add_argument("--max-kb", type=float, default=120.0, help="refuse a figure larger than this (default 120)")
    ap.add_argument("--sweep", action="store_true", help="ROOT is a `flightstack sweep` folder: its tables per metric")
    args = ap.parse_args(argv)
    if args.sweep:
        return _sweep(args.root, args.figures, args.max_kb)
    try:
        where = folders(args.root)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    summaries = {t: json.loads((f / "summary.json").read_text()) for t, f in where.items()}
    lines = ["### All modes", "", *headline(summaries), ""]
    for trial, s in summaries.items():
        lines += [f"### {trial}: {TITLES[trial]}", "", *trial_tables(s), ""]
        if args.figures:
            args.figures.mkdir(parents=True, exist_ok=True)
            path = figure(s, read_timeseries(where[trial] / "timeseries.csv"), args.figures / f"{trial}.png")
            if not _small(path, args.max_kb):
                return 1
            lines += [f"![{trial}]({path.name})", ""]
    print("\n".join(lines))
    return 0


def _sweep(root: Path, figures: Path | None, max_kb: float) -> int:
    from mission.campaign import extra

    if why := extra.missing():
        print(f"error: {why}", file=sys.stderr)
        return 1
    import pandas as pd

    from mission.campaign import spec
    from mission.campaign.table import TABLE

    if not (Path(root) / TABLE).is_file():
        print(f"error: {root}: no {TABLE} (not a sweep's folder)", file=sys.stderr)
        return 2
    sweep = spec.load(Path(root) / "spec.toml")
    df = pd.read_parquet(Path(root) / TABLE)
    lines = []
    for axis in sweep.axes:
        lines += sweep_tables(df, axis, list(sweep.controllers))
        if figures:
            figures.mkdir(parents=True, exist_ok=True)
            path = sweep_figure(df, axis, list(sweep.controllers), figures / f"sweep-{sweep.trial}-{axis}.png")
            if not _small(path, max_kb):
                return 1
            lines += [f"![{axis}]({path.name})", ""]
    print("\n".join(lines))
    return 0


def _small(path: Path, max_kb: float) -> bool:
    """False (the file removed, the error printed) for a figure over max_kb."""
    kb = path.stat().st_size / 1e3
    if kb > max_kb:
        path.unlink()
        print(f"error: {path}: {kb:.0f} kB, over --max-kb {max_kb:g}: not written", file=sys.stderr)
    return kb <= max_kb


if __name__ == "__main__":
    sys.exit(main())

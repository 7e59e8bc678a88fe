"""Trial analysis on synthetic records with known answers; the summary schema of issue 5."""

import json
import os

import numpy as np
import pytest

from mission import analysis, plots, protocols, report, stats
from mission.record import Record, Series

MODE_KEYS = {
    "runs", "max_abs_pitch_deg", "mean_abs_pitch_deg", "runs_hit_limit", "net_thrust_rise_pct",
    "mean_norm_error", "peak_norm_error", "rms_error_m", "max_error_m",
}


def synthetic(protocol, mode, runs, pitch_amp_deg, extra_thrust, offset_m, lead_us=5_000_000):
    """Runs back to back from `lead_us`, 100 Hz telemetry: during each disturbance window pitch is a sine of the
    given amplitude, rotor 1 adds `extra_thrust` N while the fan blows, and the quad sits `offset_m` north of its set-point."""
    run_us = int(protocol.run_s * 1e6)
    t = np.arange(0, lead_us + runs * run_us + 1_000_000, 10_000, dtype=np.int64)
    starts = tuple(lead_us + r * run_us for r in range(runs))
    since = (t - lead_us) % run_us
    inside = (t >= lead_us) & (t < lead_us + runs * run_us)
    pitch = np.where(inside, np.radians(pitch_amp_deg) * np.sin(2 * np.pi * since / run_us), 0.0)
    # as the fan's schedule does, the disturbance leaves the last 3 s of each run settled
    blowing = inside & (since < run_us - 3_000_000)
    thrust = np.column_stack([np.full(t.size, 0.6), 0.6 + np.where(blowing, extra_thrust, 0.0)])
    pos = np.column_stack([np.where(inside, offset_m, 0.0), np.zeros(t.size), np.full(t.size, -1.0)])
    if not protocol.flight:
        return Record(mode, Series(t, pitch), Series(t, thrust), None, None, starts)
    return Record(mode, Series(t, pitch), Series(t, thrust), Series(t, pos), Series(t[:1], np.array([[0.0, 0.0, -1.0]])), starts)


def test_rig_summary_numbers_and_schema(tmp_path):
    p = protocols.get("seesaw-inflow")
    recs = {
        "thrust": synthetic(p, "thrust", 2, 5.0, 0.0, 0.0),
        "classic": synthetic(p, "classic", 2, 30.0, 0.12, 0.0),
    }
    a = analysis.analyse(p, recs, seed=3)  # the dual rig's stops are at 30 deg
    s = a.summary
    assert s["trial"] == "seesaw-inflow" and s["seed"] == 3 and s["fraction_thrust_below_classic"] is None
    assert set(s["modes"]) == {"thrust", "classic"}
    for m in s["modes"].values():
        assert MODE_KEYS <= set(m)
        assert m["mean_norm_error"] is None and m["rms_error_m"] is None  # no free flight
    c, t = s["modes"]["classic"], s["modes"]["thrust"]
    assert c["runs"] == 2
    assert c["max_abs_pitch_deg"] == pytest.approx(30.0, abs=0.01)
    assert c["mean_abs_pitch_deg"] == pytest.approx(30.0 * 2 / np.pi, rel=1e-3)  # mean |sin| = 2/pi
    assert c["runs_hit_limit"] == 2 and t["runs_hit_limit"] == 0
    # 1.2 N -> 1.32 N for 30 s of the 33 s window
    assert c["net_thrust_rise_pct"] == pytest.approx(10.0 * 30 / 33, rel=1e-3)
    assert t["net_thrust_rise_pct"] == pytest.approx(0.0)
    report.write_summary(a, tmp_path)
    assert json.loads((tmp_path / "summary.json").read_text()) == s
    csv = report.write_timeseries(p, a, tmp_path).read_text().splitlines()
    assert csv[0].split(",")[:3] == ["tau_s", "disturbance", "thrust_pitch_mean_deg"]
    assert len(csv) == 1 + a.tau.size
    names = [f.name for f in plots.all_figures(p, a, tmp_path)]
    assert names == ["pitch.png", "thrust.png", "net_thrust.png"]
    assert all((tmp_path / n).stat().st_size > 10_000 for n in names)
    assert "runs_hit_limit" in report.table(s)


def test_flight_summary_errors():
    p = protocols.get("hover-over-fan")
    recs = {
        "thrust": synthetic(p, "thrust", 3, 2.0, 0.0, 0.05),
        "classic": synthetic(p, "classic", 3, 2.0, 0.0, 0.20),
    }
    s = analysis.analyse(p, recs, seed=1).summary
    t, c = s["modes"]["thrust"], s["modes"]["classic"]
    assert t["runs_hit_limit"] is None and t["net_thrust_rise_pct"] is None
    assert c["peak_norm_error"] == pytest.approx(1.0) and t["peak_norm_error"] == pytest.approx(0.25)
    assert t["rms_error_m"] == pytest.approx(0.05) and c["max_error_m"] == pytest.approx(0.20)
    assert s["fraction_thrust_below_classic"] == pytest.approx(1.0)


def test_every_mode_is_paired_against_classic_and_thrust():
    p = protocols.get("seesaw-inflow")
    amp = {"classic": 20.0, "thrust": 5.0, "fc": 1.0, "rpm": 18.0}
    recs = {m: synthetic(p, m, 3, a, 0.1 if m in ("classic", "fc", "rpm") else 0.0, 0.0) for m, a in amp.items()}
    s = analysis.analyse(p, recs, seed=4).summary
    d = s["differences"]
    assert set(d) == {"thrust", "fc", "rpm"}  # classic is the reference, not compared
    assert set(d["thrust"]) == {"vs_classic"} and set(d["fc"]) == set(d["rpm"]) == {"vs_classic", "vs_thrust"}
    for mode, pairs in d.items():
        for key, c in pairs.items():
            base = key.removeprefix("vs_")
            assert c["difference"].startswith(f"{mode} - {base},")
            for k in ("max_abs_pitch_deg", "mean_abs_pitch_deg", "net_thrust_rise_pct"):
                want = stats.paired(s["modes"][mode]["per_run"][k], s["modes"][base]["per_run"][k], 4).as_dict()
                assert c["metrics"][k] == want
    # the sines' amplitudes: fc 1 deg against classic's 20 and thrust's 5
    assert d["fc"]["vs_classic"]["metrics"]["max_abs_pitch_deg"]["diff_mean"] == pytest.approx(-19.0, abs=0.02)
    assert d["fc"]["vs_thrust"]["metrics"]["max_abs_pitch_deg"]["diff_mean"] == pytest.approx(-4.0, abs=0.02)
    # 1.2 N -> 1.3 N for 30 s of the 33 s window: fc's rise against thrust's none
    assert d["fc"]["vs_thrust"]["metrics"]["net_thrust_rise_pct"]["diff_mean"] == pytest.approx(100 / 12 * 30 / 33, rel=1e-3)
    assert d["thrust"]["vs_classic"]["metrics"] == s["comparison"]["metrics"]  # the two-controller comparison, kept


def test_modes_whose_runs_started_apart_are_not_paired():
    p = protocols.get("seesaw-inflow")
    recs = {"classic": synthetic(p, "classic", 2, 20.0, 0.0, 0.0), "fc": synthetic(p, "fc", 2, 1.0, 0.0, 0.0, lead_us=5_100_000)}
    with pytest.raises(ValueError, match="fc's disturbance starts .* differ from classic's"):
        analysis.analyse(p, recs, seed=1)


def test_the_figures_drawn_in_forks_are_the_same_files(tmp_path, monkeypatch):
    p = protocols.get("seesaw-inflow")
    recs = {"thrust": synthetic(p, "thrust", 2, 5.0, 0.0, 0.0), "classic": synthetic(p, "classic", 2, 30.0, 0.12, 0.0)}
    a = analysis.analyse(p, recs, seed=3)
    one, forked = tmp_path / "one", tmp_path / "forked"
    one.mkdir(), forked.mkdir()
    serial = plots.all_figures(p, a, one, processes=False)
    forks = []
    fork = os.fork
    monkeypatch.setattr(os, "fork", lambda: forks.append(1) or fork())
    side_by_side = plots.all_figures(p, a, forked)
    assert [f.name for f in serial] == [f.name for f in side_by_side] == ["pitch.png", "thrust.png", "net_thrust.png"]
    assert len(forks) == 2  # every figure but the last in a fork of its own
    assert all((one / f.name).read_bytes() == (forked / f.name).read_bytes() for f in serial)

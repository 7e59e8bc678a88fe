"""`flightstack trial`: the summary schema of issue 5, and `--direct` giving the numbers of MAVLink.

Both ways fly the same absolute simulated timeline: every group of commands is sent while the SITL
holds its clock (SIM_HOLD_AT) at the instant the script chose, telemetry streams run on their own
grid of simulated time, and the world's noise is indexed by simulated time. So the two ways give
the same numbers, to the last bit, whatever the wall clock did.
"""

import json

import pytest

from flightstack.cli import main
from mission import error_cmd, tlog

MODE_KEYS = {
    "runs", "max_abs_pitch_deg", "mean_abs_pitch_deg", "runs_hit_limit", "net_thrust_rise_pct",
    "mean_norm_error", "peak_norm_error", "rms_error_m", "max_error_m",
}
def fly(tmp_path, name, runs, *extra):
    out = tmp_path / ("direct" if "--direct" in extra else "mavlink")
    assert main(["trial", name, "--runs", str(runs), "--seed", "3", "--workers", "2", "--out", str(out), "--quiet", *extra]) == 0
    return out, json.loads((out / "summary.json").read_text())


def assert_same(a, b, flight):
    assert a["modes"] == b["modes"]
    if flight:
        assert a["fraction_thrust_below_classic"] == b["fraction_thrust_below_classic"]


def error_from_sitl_tlogs(out):
    """`flightstack error` on the tlogs the two SITL processes recorded themselves."""
    logs = [tlog.read(next((out / f"logs-{mode}").glob("*.tlog"))) for mode in ("thrust", "classic")]
    figures, fraction, _, _ = error_cmd.compare(logs, ["thrust", "classic"], None, None, 100.0)
    return figures, fraction


@pytest.mark.parametrize("name, runs", [("seesaw-ground-effect", 2), ("hover-over-fan", 1)])
def test_direct_gives_the_numbers_of_mavlink_and_the_schema(tmp_path, name, runs):
    flight = name == "hover-over-fan"
    out, direct = fly(tmp_path, name, runs, "--direct")
    mavlink_out, mavlink = fly(tmp_path, name, runs, "--workers", "1")  # one SITL: its ground station keeps up best
    assert_same(direct, mavlink, flight)
    if name == "hover-over-fan":  # the vehicle's own logs tell the same story as the trial's telemetry
        figures, fraction = error_from_sitl_tlogs(mavlink_out)
        assert fraction == mavlink["fraction_thrust_below_classic"]
        for mode, f in figures.items():
            assert f.rms_error_m == pytest.approx(mavlink["modes"][mode]["rms_error_m"], rel=1e-9)
            assert f.mean_norm_error == pytest.approx(mavlink["modes"][mode]["mean_norm_error"], rel=1e-9)
    # the schema: top level, and every figure per controller (null where the trial does not measure it)
    assert {"trial", "seed", "fraction_thrust_below_classic", "modes"} <= direct.keys()
    assert direct["trial"] == name and direct["seed"] == 3 and set(direct["modes"]) == {"thrust", "classic"}
    for m in direct["modes"].values():
        assert MODE_KEYS <= m.keys() and m["runs"] == runs
        assert (m["runs_hit_limit"] is None) == flight
        assert (m["net_thrust_rise_pct"] is None) == flight
        assert all((m[k] is None) != flight for k in ("mean_norm_error", "peak_norm_error", "rms_error_m", "max_error_m"))
    assert (direct["fraction_thrust_below_classic"] is None) != flight
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["tau_s", "disturbance"] and "classic_pitch_mean_deg" in header
    pngs = {p.name for p in out.glob("*.png")}
    assert {"pitch.png", "thrust.png"} <= pngs
    assert ("norm_error.png" in pngs) == flight and ("net_thrust.png" in pngs) != flight


def test_bad_modes_are_refused_before_anything_flies(tmp_path, capsys):
    assert main(["trial", "hover-over-fan", "--modes", "thrust,fast", "--out", str(tmp_path / "x")]) == 2
    assert "--modes" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()

"""The `flightstack` command line: subcommands found through entry points, one-line errors with the
same exit code for the same kind of error in every subcommand (2 bad input, 1 run-time failure),
`--home` as ArduPilot SITL takes it (a southern latitude first, yaw optional)."""

from __future__ import annotations

import argparse
import math
import socket
import subprocess
import sys
import tomllib
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

from flightstack import cli
from flightstack.cli import build_parser, main, values_not_options

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "mission" / "missions" / "hover_over_fan.waypoints"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "flightstack", *args], capture_output=True, text=True, timeout=120)


def _one_line_error(out: subprocess.CompletedProcess, code: int, *words: str) -> None:
    assert out.returncode == code, (out.returncode, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    for w in words:
        assert w in lines[0], lines[0]


# -- entry points -------------------------------------------------------------------------------

def test_subcommands_are_the_entry_points_declared_in_pyproject():
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"][cli.GROUP]
    assert set(declared) == {"error", "fly", "mocap-bridge", "sitl", "sweep", "trial"}
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == set(declared)  # fails when the installed metadata is stale: pip install -e .


def test_a_registered_entry_point_becomes_a_subcommand(monkeypatch):
    def add_parser(subparsers):
        subparsers.add_parser("hello").set_defaults(func=lambda args: 7)

    monkeypatch.setitem(sys.modules, "fake_cmd", type(sys)("fake_cmd"))
    sys.modules["fake_cmd"].add_parser = add_parser
    monkeypatch.setattr(cli, "entry_points", lambda group: [EntryPoint("hello", "fake_cmd:add_parser", group)])
    assert main(["hello"]) == 7


def test_a_source_tree_whose_metadata_is_older_uses_its_pyproject(monkeypatch):
    # The source tree is this checkout, wherever the imported module was installed from (a plain
    # `pip install .` puts it in site-packages, which has no pyproject.toml beside it).
    monkeypatch.setattr(cli, "entry_points", lambda group: [])
    monkeypatch.setattr(cli, "__file__", str(ROOT / "flightstack" / "cli.py"))
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == {"error", "fly", "mocap-bridge", "sitl", "sweep", "trial"}


def test_no_registered_command_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setattr(cli, "entry_points", lambda group: [])
    monkeypatch.setattr(cli, "__file__", str(tmp_path / "flightstack" / "cli.py"))  # no pyproject.toml there
    with pytest.raises(SystemExit, match="pip install -e"):
        build_parser()


def test_every_option_of_every_subcommand_has_help_text():
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    missing = [f"{name} {a.dest}" for name, p in sub.choices.items() for a in p._actions if not a.help]
    assert missing == []


# -- --home -------------------------------------------------------------------------------------

def test_negative_comma_lists_are_values():
    assert values_not_options(["sitl", "--home", "-27.4975,153.0137,20"]) == ["sitl", "--home=-27.4975,153.0137,20"]
    assert values_not_options(["--home", "-33.9,-70.6,500,-90"]) == ["--home=-33.9,-70.6,500,-90"]
    assert values_not_options(["--duration", "-1"]) == ["--duration", "-1"]  # argparse takes this one itself
    assert values_not_options(["--direct", "-v"]) == ["--direct", "-v"]


@pytest.mark.parametrize("text, lat, lon, alt, yaw", [
    ("-27.4975,153.0137,20", -27.4975, 153.0137, 20.0, None),  # Brisbane, the paper's lab
    ("-27.4975,153.0137,20,90", -27.4975, 153.0137, 20.0, 90.0),
    ("-35.363261,149.165230,584,-10", -35.363261, 149.16523, 584.0, 350.0),  # ArduPilot's CMAC, yaw wrapped
    ("47.397742,8.545594,488.0", 47.397742, 8.545594, 488.0, None),
])
def test_home_as_ardupilot_takes_it(text, lat, lon, alt, yaw):
    home = build_parser().parse_args(["sitl", "--home", text]).home
    assert (home.origin.lat_deg, home.origin.lon_deg, home.origin.alt_m) == (lat, lon, alt)
    assert home.yaw_deg == (None if yaw is None else pytest.approx(yaw))


@pytest.mark.parametrize("text, words", [
    ("95,8,400", ["latitude 95", "-90..90"]),
    ("-27.5,181,20", ["longitude 181", "-180..180"]),
    ("-27.5,153", ["LAT,LON,ALT[,YAW]"]),
    ("-27.5,153,20,90,1", ["LAT,LON,ALT[,YAW]"]),
    ("-27.5,nan,20", ["LAT,LON,ALT[,YAW]"]),
    ("north,153,20", ["LAT,LON,ALT[,YAW]"]),
])
def test_bad_home_is_refused(text, words, capsys):
    with pytest.raises(SystemExit) as e:
        build_parser().parse_args(["sitl", "--home", text])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--home" in err and all(w in err for w in words)


def test_home_yaw_is_the_quads_initial_heading_and_a_rig_refuses_it():
    from sitl.process import build_sim

    sim = build_sim("quad", 0, urls=[], yaw_deg=90.0)
    try:
        assert sim.world.truth().yaw == pytest.approx(math.pi / 2, abs=1e-9)
        for _ in range(10):  # 0.1 s: the first IMU samples arrive
            sim.step()
        assert sim.fc.state.yaw == pytest.approx(math.pi / 2, abs=0.02)  # the IMU's heading, noise included
    finally:
        sim.close()
    with pytest.raises(ValueError, match="beam is fixed"):
        build_sim("seesaw", 0, urls=[], yaw_deg=90.0)


# -- errors and exit codes ----------------------------------------------------------------------

@pytest.mark.parametrize("args, words", [
    (["fly", str(MISSION), "--connect", "bogus://x:1"], ["--connect", "bogus://x:1", "not a MAVLink connection string"]),
    (["sitl", "--mavlink", "udpout:999.1.1.1:5"], ["--mavlink", "999.1.1.1 is not an IPv4 address"]),
    (["sitl", "--mavlink", "udpout:127.0.0.1:99999"], ["--mavlink", "port '99999'"]),
    (["sitl", "--mavlink", "udpout:no-such-host.invalid:5"], ["unknown host"]),
    (["trial", "hover-over-fan", "--runs", "0"], ["--runs", ">= 1"]),
    (["trial", "hover-over-fan", "--workers", "-2"], ["--workers", ">= 1"]),
    (["sitl", "--duration", "-1"], ["--duration", "> 0"]),
    (["sitl", "--duration", "nan"], ["--duration", "finite"]),
    (["fly", str(MISSION), "--timeout", "0"], ["--timeout", "> 0"]),
    (["error", "x.tlog", "--rate", "-5"], ["--rate", "> 0"]),
    (["sitl", "--param", "TFB_ENABLE"], ["--param", "NAME=VALUE"]),
    (["sitl", "--vehicle", "hexa"], ["--vehicle", "hexa"]),
])
def test_bad_arguments_are_one_line_usage_errors(args, words):
    _one_line_error(_run(*args), 2, *words)


@pytest.mark.parametrize("args, words", [
    (["fly", "/no/such/mission.waypoints"], ["fly", "/no/such/mission.waypoints"]),
    (["error", "/no/such/run.tlog"], ["error", "/no/such/run.tlog"]),
    (["sitl", "--params", "/no/such/params.toml", "--mavlink", "udpout:127.0.0.1:9"], ["sitl", "/no/such/params.toml"]),
])
def test_a_missing_input_file_is_exit_2_in_every_subcommand(args, words):
    _one_line_error(_run(*args), 2, *words)


def test_a_vehicle_that_never_answers_is_a_runtime_failure(tmp_path):
    # nothing sends to this port: the wall-clock guard expires -> exit 1, one line
    out = _run("fly", str(MISSION), "--connect", "udpin:127.0.0.1:0", "--timeout", "0.5",
               "--tlog", str(tmp_path / "f.tlog"))
    _one_line_error(out, 1, "fly")


def _prints_no_module(code: str) -> None:
    """`code`, run in a fresh interpreter, prints the (sorted) modules it found imported: none."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_help_imports_no_simulation_nor_mavlink():
    # `flightstack --help` builds every subcommand's parser: their modules stay light (lazy imports)
    code = ("import sys; from flightstack.cli import build_parser; build_parser(); "
            "print(sorted({m.split('.')[0] if m.startswith(('pymavlink', 'numba', 'matplotlib')) else m for m in sys.modules "
            "if m.startswith(('pymavlink', 'numba', 'matplotlib', 'sitl.process', 'sitl.world', 'mission.gcs', 'mission.tlog'))}))")
    _prints_no_module(code)


def test_a_port_that_cannot_be_listened_on_is_bad_input_a_refused_peer_a_failure(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy, socket.socket() as closed:
        busy.bind(("127.0.0.1", 0))
        closed.bind(("127.0.0.1", 0))  # bound, never listening: a connect is refused
        port, refused = busy.getsockname()[1], closed.getsockname()[1]
        fly = _run("fly", str(MISSION), "--connect", f"udpin:127.0.0.1:{port}", "--tlog", str(tmp_path / "a.tlog"))
        _one_line_error(fly, 2, "--connect", "in use")
        sitl = _run("sitl", "--mavlink", f"udpin:127.0.0.1:{port}", "--log-dir", str(tmp_path))
        _one_line_error(sitl, 2, "--mavlink", "in use")
        _one_line_error(_run("fly", str(MISSION), "--connect", f"tcp:127.0.0.1:{refused}", "--tlog",
                             str(tmp_path / "b.tlog")), 1, "--connect", "refused")


# -- the sweep extra (pyproject.toml: pandas and pyarrow for `flightstack sweep` alone) ----------

def test_the_main_job_imports_nothing_of_the_sweep_extra():
    # what `flightstack trial` and its vehicles import: a plain `pip install .` without the extra suffices
    code = ("import sys, mission.trial_cmd, mission.trial, mission.plots, mission.report, mission.comparison, "
            "sitl.process, sitl.cli; from mission.campaign import extra; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in extra.MODULES))")
    _prints_no_module(code)


def test_the_test_and_cluster_extras_hold_the_sweep_extra():
    from mission.campaign import extra

    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    names = {r.split(">")[0].split("=")[0].split("[")[0] for r in extras["sweep"]}
    assert names == set(extra.MODULES)
    assert set(extras["sweep"]) <= set(extras["test"]) and set(extras["sweep"]) <= set(extras["cluster"])


@pytest.mark.parametrize("gone", ["pandas", "pyarrow"])
def test_a_sweep_without_its_extra_names_the_extra_and_changes_nothing(gone, monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, gone, None)  # importlib.util.find_spec then finds nothing
    spec = ROOT / "docs" / "sweeps" / "hover-fan-strength.toml"
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and gone in err[0] and "flightstack[sweep]" in err[0], err
    assert not (tmp_path / "out").exists()
    from mission import comparison

    assert comparison.main([str(tmp_path), "--sweep"]) == 1
    assert "flightstack[sweep]" in capsys.readouterr().err


def test_a_child_flightstack_is_this_one_whatever_the_working_directory(tmp_path):
    # the quick start runs `flightstack trial` inside the clone: its vehicles (`python -m flightstack
    # sitl`) must import the package the trial imports (and the numba cache mission.precompile
    # filled), not a `flightstack` in the working directory
    from mission import child

    shadow = tmp_path / "flightstack"
    shadow.mkdir()
    (shadow / "__init__.py").write_text("")
    (shadow / "__main__.py").write_text("print('the working directory\\'s flightstack')")
    cmd, env = child.flightstack("--help")
    out = subprocess.run(cmd, env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("usage: flightstack") and "working directory" not in out.stdout
    code = "import mission, sys; print(mission.__file__)"
    out = subprocess.run([cmd[0], "-P", "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert Path(out.stdout.strip()).resolve() == (Path(child.ROOT) / "mission" / "__init__.py").resolve()

"""A small sweep through a local Ray cluster (`ray start --head`, a cluster of one) gives the table
the local processes give, bit for bit, and the report of it."""

import os
import socket

import pandas as pd
import pytest

from flightstack.cli import main

ray = pytest.importorskip("ray")


def test_ray_sweep_gives_the_local_table_bit_for_bit(tmp_path, tiny_spec, ray_cluster):
    spec = tiny_spec(1)
    local, remote = tmp_path / "local", tmp_path / "ray"
    assert main(["sweep", str(spec), "--out", str(local), "--workers", "2", "--quiet"]) == 0
    assert main(["sweep", str(spec), "--out", str(remote), "--workers", "2", "--ray", ray_cluster, "--quiet"]) == 0
    a, b = pd.read_parquet(local / "table.parquet"), pd.read_parquet(remote / "table.parquet")
    assert len(a) == 2 * 2 and a.equals(b)
    # the classic controller tilts further than thrust feedback with the plate at the paper's 11 cm (Sec. VI)
    near = a[a["plate.geometry.gap_below_rotor"] == 0.11].set_index("controller")["max_abs_pitch_deg"]
    assert near["classic"] > near["thrust"]
    md = (remote / "report" / "report.md").read_text()
    assert "## plate.geometry.gap_below_rotor" in md and "#### max_abs_pitch_deg" in md and "thrust - classic" in md
    assert (remote / "report" / "plate.geometry.gap_below_rotor.png").stat().st_size > 5000


def test_unreachable_ray_cluster_is_a_clear_error(tmp_path, tiny_spec, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # bound, not listening: nothing accepts there
        assert main(["sweep", str(tiny_spec(1)), "--out", str(tmp_path / "o"), "--ray", f"127.0.0.1:{port}", "--quiet"]) == 1
    assert f"no Ray cluster at 127.0.0.1:{port}" in capsys.readouterr().err
    assert not (tmp_path / "o" / "runs").exists()


def test_the_lean_head_is_a_real_cluster_without_the_helpers_no_sweep_uses(ray_cluster):
    """local_ray.head (the tests' and the bench's cluster): GCS and raylet, none of the log monitor,
    the autoscaler's monitor or the metrics collection (their CPU was ~2 s of an 80-run sweep's)."""
    from mission.campaign import local_ray

    folder = os.environ["RAY_AUTH_TOKEN_PATH"].rsplit("/", 1)[0]
    words = {p: [w.rsplit("/", 1)[-1] for w in open(f"/proc/{p}/cmdline").read().split("\0") if w]
             for p in local_ray.pids_under(folder)}
    names = {w for ws in words.values() for w in ws[:3]}  # the program, or the interpreter's script
    assert {"gcs_server", "raylet"} <= names
    assert not names & {"log_monitor.py", "monitor.py"}
    raylet = next(p for p, ws in words.items() if ws and ws[0] == "raylet")
    assert b"RAY_enable_metrics_collection=0\0" in open(f"/proc/{raylet}/environ", "rb").read()

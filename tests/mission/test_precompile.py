"""mission.precompile.warm: a cold cache (no index of the lockstep frame, or one older than its
source) is told from a warm one without importing numba."""

from __future__ import annotations

import os
from pathlib import Path

import sitl
from mission import precompile


def test_warm_reads_the_lockstep_frames_index_under_numba_cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not precompile.warm()  # nothing cached there
    folder = tmp_path / "sitl_0123abcd"
    folder.mkdir()
    index = folder / "lockstep.run_frame-150.py311.nbi"
    index.write_bytes(b"")
    src = Path(sitl.__file__).with_name("lockstep.py").stat().st_mtime
    os.utime(index, (src - 10, src - 10))
    assert not precompile.warm()  # older than the source: numba would recompile
    os.utime(index, (src + 10, src + 10))
    assert precompile.warm()
    (folder / "lockstep.deliver-115.py311.nbi").write_bytes(b"")
    index.unlink()
    assert not precompile.warm()  # another function's index is not the frame's


def test_warm_with_quiet_also_needs_the_quiet_frames_index(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    folder = tmp_path / "sitl_0123abcd"
    folder.mkdir()
    late = Path(sitl.__file__).with_name("quiet.py").stat().st_mtime + 10
    late = max(late, Path(sitl.__file__).with_name("lockstep.py").stat().st_mtime + 10)
    frame = folder / "lockstep.run_frame-150.py311.nbi"
    frame.write_bytes(b"")
    os.utime(frame, (late, late))
    assert precompile.warm() and not precompile.warm(quiet=True)  # a MAVLink trial's cache: no quiet frames
    quiet = folder / "quiet.run_quiet-130.py311.nbi"
    quiet.write_bytes(b"")
    os.utime(quiet, (late, late))
    assert precompile.warm(quiet=True)
    frame.unlink()
    assert not precompile.warm(quiet=True)  # the quiet frames call the lockstep frame



def test_ensure_runs_the_callers_preparation_once_and_only_when_it_compiles(monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(precompile, "warm", lambda quiet=False: True)
    assert precompile.ensure(meanwhile=lambda: calls.append(1)) == 0.0
    assert calls == [] and capsys.readouterr().err == ""  # warm: nothing compiles, nothing is said
    monkeypatch.setattr(precompile, "warm", lambda quiet=False: False)
    # stand-in parts a spawned worker can import (what is checked is the stages and the caller's turn)
    monkeypatch.setattr(precompile, "STAGES", ((os.getpid, os.getppid), (os.getpid,)))
    precompile.ensure(meanwhile=lambda: calls.append(1))
    assert calls == [1]
    said = capsys.readouterr().err.splitlines()
    assert said[0] == precompile.PROGRESS
    assert [p.split(" ")[0] for p in said[1].split("(", 1)[1].split(", ")] == ["getpid", "getppid", "getpid"]

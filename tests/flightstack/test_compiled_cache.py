"""flightstack/compiled_cache.py: numba's caches are dropped when a compiled source, or a module it
imports, changes; edits elsewhere and mere touches keep them."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import flightstack
from flightstack import compiled_cache as cc

CALLER = """
from numba import njit
from .callee import g

@njit(cache=True)
def f():
    return g() + OFFSET

OFFSET = 0
"""
CALLEE = """
from numba import njit
from pkg import consts

@njit(cache=True)
def g():
    return consts.VALUE
"""


def _tree(tmp: Path, value: int) -> Path:
    pkg = tmp / "pkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(CALLER)
    (pkg / "callee.py").write_text(CALLEE)
    (pkg / "consts.py").write_text(f"VALUE = {value}\n")  # no numba: frozen into g at its compile
    (pkg / "other.py").write_text("X = 1\n")  # imported by no compiled module
    return pkg


def _caches(pkg: Path) -> list[str]:
    cache = pkg / "__pycache__"
    cache.mkdir(exist_ok=True)
    for name in ("pkg.caller.f-5.py311.nbi", "pkg.caller.f-5.py311.1.nbc"):
        (cache / name).write_bytes(b"x")
    return sorted(p.name for p in cache.glob("*.nb[ic]"))


def test_a_changed_compiled_source_or_its_imports_drop_every_cache_and_nothing_else_does(tmp_path):
    pkg = _tree(tmp_path, 1)
    stamp = pkg / "__pycache__" / cc.STAMP
    assert sorted(p.name for p in cc.compiled_sources(cc._sources([pkg]))) == [
        "__init__.py", "callee.py", "caller.py", "consts.py"]
    made = _caches(pkg)
    assert sorted(p.name for p in cc.drop_stale([pkg], stamp)) == made  # no stamp yet: dropped
    _caches(pkg)
    assert cc.drop_stale([pkg], stamp) == []  # nothing changed
    (pkg / "other.py").write_text("X = 2\n")
    assert cc.drop_stale([pkg], stamp) == []  # a module no compiled code reads
    os.utime(pkg / "caller.py", ns=(1, 1))
    assert cc.drop_stale([pkg], stamp) == []  # touched, same content
    (pkg / "consts.py").write_text("VALUE = 2\n")
    assert len(cc.drop_stale([pkg], stamp)) == 2  # a constant the callee froze
    assert list((pkg / "__pycache__").glob("*.nb[ic]")) == []
    _caches(pkg)
    (pkg / "callee.py").write_text(CALLEE + "\n# an edit\n")
    assert len(cc.drop_stale([pkg], stamp)) == 2  # the callee, relatively imported by the caller


def test_numba_cache_dir_is_checked_too(tmp_path, monkeypatch):
    pkg = _tree(tmp_path, 1)
    root = tmp_path / "numba-cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(root))
    theirs = cc._cache_dirs(pkg)[1]
    theirs.mkdir(parents=True)
    (theirs / "pkg.caller.f-5.py311.nbi").write_bytes(b"x")
    assert cc.drop_stale([pkg], tmp_path / "stamp.json") == [theirs / "pkg.caller.f-5.py311.nbi"]


def test_a_caller_cached_by_numba_runs_its_changed_callee(tmp_path):
    """End to end with numba: the caller's cache would keep the old constant (numba checks only
    the caller's own file); the guard, run first in each process, makes it compile again."""
    pkg = _tree(tmp_path, 1)
    run = textwrap.dedent(f"""
        from pathlib import Path
        from flightstack.compiled_cache import drop_stale
        drop_stale([Path({str(pkg)!r})], Path({str(tmp_path / 'stamp.json')!r}))
        from pkg.caller import f
        print(f())
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(Path(flightstack.__file__).parents[1])])}

    def value() -> int:
        return int(subprocess.run([sys.executable, "-c", run], env=env, check=True, capture_output=True,
                                  text=True).stdout)

    assert value() == 1
    assert list((pkg / "__pycache__").glob("caller.f-*.nbi"))  # numba cached it
    (pkg / "consts.py").write_text("VALUE = 7\n")
    assert value() == 7


def test_the_projects_compiled_sources_are_the_compiled_path_and_what_it_imports():
    base = Path(flightstack.__file__).resolve().parents[1]
    found = {str(p.relative_to(base)) for p in cc.compiled_sources(cc._sources(
        [base / name for name in cc.PACKAGES]))}
    # the world's rotor formulas (inlined into dynamics.rotor_wrench), its layout constants, the
    # controller's laws and the frame that composes them
    for path in ("sitl/physics/rotor.py", "sitl/physics/dynamics.py", "sitl/physics/layout.py",
                 "sitl/world.py", "sitl/lockstep.py", "flightstack/frame.py", "flightstack/controller.py"):
        assert path in found
    for path in ("mission/report.py", "mission/trial.py", "flightstack/cli.py", "sitl/process.py", "bridge/relay.py"):
        assert path not in found

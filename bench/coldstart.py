"""The newcomer's first trial from a cold numba cache (issue 19: install plus the first
`flightstack trial hover-over-fan` under 60 s on 2 cores).

    python bench/coldstart.py [TREE ...]    for each tree (default: this one), in turn: delete its
                                            numba caches, time the first trial (wall, CPU of every
                                            process, the precompile's own line), then the second
                                            (warm); the load average around each
    python bench/coldstart.py --precompile [TREE ...]  the same for the precompile alone, cold
    python bench/coldstart.py --install [REV ...]   the README's first command as a newcomer runs it: for
                                            each commit (default HEAD) of this repository, a fresh
                                            clone and venv, `pip install .`, then the first and the
                                            second `flightstack trial hover-over-fan`, each timed
                                            (wall, CPU); last line `install_and_first_s=<seconds>`
    python bench/coldstart.py --compiles [PART ...]  instead: the precompile's parts in this process one
                                            after the other from a cold cache, numba's compile
                                            events per function: every specialisation's own
                                            seconds, the functions compiled more than once, each
                                            part's CPU

Trees are run from their own root with PYTHONPATH set to it, so a reference checkout of main can
be timed back to back against this one (`git worktree add --detach /tmp/ref main`).
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path


def clear(tree: Path) -> int:
    """Delete the tree's numba caches; how many files."""
    files = [p for p in tree.rglob("*.nb[ic]") if "__pycache__" in p.parts]
    for p in files:
        p.unlink()
    return len(files)


def trial(tree: Path, only_compile: bool = False) -> tuple[float, float, str]:
    """Wall and CPU seconds (every process the trial started) of one trial, or of its precompile
    alone; the precompile's line."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    env.pop("NUMBA_CACHE_DIR", None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory() as out:
        args = (["-c", "from mission import precompile; precompile.ensure()"] if only_compile else
                ["-m", "flightstack", "trial", "hover-over-fan", "--out", out])
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, *args], cwd=tree, env=env, capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    line = " | ".join(ln for ln in done.stderr.splitlines() if "compil" in ln)
    return wall, cpu, line


def load() -> str:
    return "%.1f" % os.getloadavg()[0]


def timings(trees: list[Path], only_compile: bool) -> None:
    for tree in trees:
        n = clear(tree)
        l0 = load()
        wall, cpu, line = trial(tree, only_compile)
        print(f"{tree}: cold ({n} cache files deleted) {wall:.1f} s wall, {cpu:.1f} s CPU, load {l0}-{load()}; {line}",
              flush=True)
        if only_compile:
            continue
        l0 = load()
        wall, cpu, _ = trial(tree)
        print(f"{tree}: warm {wall:.1f} s wall, {cpu:.1f} s CPU, load {l0}-{load()}", flush=True)


def compiles(parts: list[str], top: int) -> None:
    """The precompile's parts one after the other in this process, numba's compile events per
    specialisation (its own time: its callees' compiles subtracted)."""
    from numba.core import event

    from mission import precompile

    clear(Path(__file__).resolve().parents[1])
    stack: list[list] = []  # [name, start, callees' seconds]
    done: list[tuple[str, str, float]] = []  # part, function, own seconds

    class Listener(event.Listener):
        part = ""

        def on_start(self, ev):
            f = ev.data["dispatcher"].py_func
            stack.append([f"{f.__module__}.{f.__qualname__}", time.process_time(), 0.0])

        def on_end(self, ev):
            name, t0, inner = stack.pop()
            took = time.process_time() - t0
            if stack:
                stack[-1][2] += took
            done.append((self.part, f"{name}{ev.data['args']}", took - inner))

    listener = Listener()
    event.register("numba:compile", listener)
    for part in [p for p in precompile.PARTS if not parts or p.__name__.strip("_") in parts]:
        listener.part = part.__name__
        c0 = time.process_time()
        part()
        mine = [d for d in done if d[0] == part.__name__]
        print(f"{part.__name__}: {time.process_time() - c0:.1f} s CPU, {len(mine)} compiles, "
              f"{sum(d[2] for d in mine):.1f} s of them", flush=True)
    per = defaultdict(list)
    for part, sig, own in done:
        per[re.sub(r"\(.*", "", sig)].append((own, part, sig))
    print(f"\n{len(done)} compiles, {sum(d[2] for d in done):.1f} s; the {top} largest (own CPU seconds):")
    for part, sig, own in sorted(done, key=lambda d: -d[2])[:top]:
        print(f"  {own:5.2f} {part:12s} {sig[:160]}")
    print("\ncompiled more than once:")
    for name, sigs in sorted(per.items(), key=lambda kv: -sum(s[0] for s in kv[1])):
        if len(sigs) > 1:
            print(f"  {name}: {len(sigs)}x, {sum(s[0] for s in sigs):.2f} s")
            for own, part, sig in sigs:
                print(f"      {own:5.2f} {part:12s} {sig[:300]}")


def fresh(revs: list[str]) -> None:
    """For each commit: clone, venv, `pip install .` (plain, as the README), the first trial and the
    second, from the clone's parent folder (not the source tree: the installed package runs)."""
    repo = Path(__file__).resolve().parents[1]
    for rev in revs or ["HEAD"]:
        with tempfile.TemporaryDirectory() as d:
            clone, env = Path(d) / "clone", {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
            subprocess.run(["git", "clone", "-q", str(repo), str(clone)], check=True)
            subprocess.run(["git", "-C", str(clone), "checkout", "-q", rev], check=True)
            venv = clone / ".venv"
            subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
            env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env['PATH']}"
            steps = [("install", ["pip", "install", "-q", "."], clone)] + [
                (name, ["flightstack", "trial", "hover-over-fan", "--out", f"{d}/{name}"], Path(d))
                for name in ("first", "second")]
            took = {}
            for name, cmd, cwd in steps:
                l0, before = load(), resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=True)
                took[name] = time.perf_counter() - t0
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
                print(f"{rev} {name}: {took[name]:.1f} s wall, {cpu:.1f} s CPU, load {l0}-{load()}", flush=True)
        print(f"install_and_first_s={took['install'] + took['first']:.1f}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("trees", nargs="*", type=Path)
    ap.add_argument("--compiles", nargs="*", metavar="PART",
                    help="the precompile's parts (world, controller, frame, gated, quiet; default all), in this order")
    ap.add_argument("--precompile", action="store_true", help="time the precompile alone (cold), not the trial")
    ap.add_argument("--top", type=int, default=25, help="with --compiles: how many of the largest to list")
    ap.add_argument("--install", nargs="*", metavar="REV",
                    help="a fresh clone and venv per commit: `pip install .`, the first trial, the second")
    a = ap.parse_args()
    if a.install is not None:
        fresh(a.install)
    elif a.compiles is not None:
        compiles(a.compiles, a.top)
    else:
        timings([t.resolve() for t in a.trees] or [Path(__file__).resolve().parents[1]], a.precompile)


if __name__ == "__main__":
    main()

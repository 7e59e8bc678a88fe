"""numba's caches of the compiled path, dropped when one of its sources changed since.

numba checks a cached function against its own file only (mtime and size): when a compiled callee
in another file changes, or a module constant the function froze at its compile, the caller's
cache stays and runs the old code (e.g. rotor.py's formulas in dynamics.rotor_wrench). So at
the first import of flightstack, every compiled source (a project file that imports numba, and
every project module those import, transitively) is compared with a stamp next to the caches;
when one changed, every cached function of the project is dropped and compiles again at its first
call. Edits of modules no compiled code imports (the trials, reports, CLI, bridge) keep the caches.

The check costs one `stat` a source file when nothing changed; the imports are parsed (ast) only
when some file's mtime or size moved. Only the caches numba keeps next to the sources or under
NUMBA_CACHE_DIR are checked: an installation whose folders are read-only is changed only by
reinstalling, which rewrites every file and so every file's own stamp.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import sys
from pathlib import Path

PACKAGES = ("flightstack", "sitl", "mission", "bridge")
STAMP = "compiled-sources.json"  # in the first root's __pycache__, beside numba's own files


def _sources(roots: list[Path]) -> dict[str, Path]:
    """Module name -> file of every .py under the package roots."""
    out = {}
    for root in roots:
        for path in root.rglob("*.py"):
            parts = path.relative_to(root.parent).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> tuple[bool, set[str]]:
    """Whether the module imports numba, and the project modules it imports (with their packages)."""
    tree = ast.parse(path.read_bytes(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    numba, found = False, set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for target in targets:
            numba |= target == "numba" or target.startswith("numba.")
            parts = target.split(".")
            found.update(m for m in (".".join(parts[: i + 1]) for i in range(len(parts))) if m in modules)
    return numba, found


def compiled_sources(modules: dict[str, Path]) -> list[Path]:
    """The files the compiled code is built from: numba's importers and what they import."""
    edges, todo = {}, []
    for name, path in modules.items():
        numba, edges[name] = _imports(name, path, modules)
        if numba:
            todo.append(name)
    seen = set(todo)
    while todo:
        for dep in edges[todo.pop()] - seen:
            seen.add(dep)
            todo.append(dep)
    return sorted(modules[m] for m in seen)


def _cache_dirs(folder: Path) -> list[Path]:
    """Where numba keeps a folder's caches: beside it, or under NUMBA_CACHE_DIR (numba's layout)."""
    dirs = [folder / "__pycache__"]
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        full = os.path.abspath(folder)
        dirs.append(Path(root) / f"{os.path.basename(full)}_{hashlib.sha1(full.encode()).hexdigest()}")
    return dirs


def drop_stale(roots: list[Path], stamp: Path) -> list[Path]:
    """Delete every numba cache file of the roots' folders when a compiled source changed since
    `stamp` was written (or there is no stamp); returns the deleted files."""
    modules = _sources(roots)
    files = sorted(modules.values())
    quick = hashlib.sha256()
    for path in files:
        st = path.stat()
        quick.update(f"{path}\0{st.st_mtime_ns}\0{st.st_size}\n".encode())
    try:
        old = json.loads(stamp.read_text())
    except (OSError, ValueError):
        old = {}
    if old.get("stat") == quick.hexdigest():
        return []
    content = hashlib.sha256()
    for path in compiled_sources(modules):
        content.update(str(path.relative_to(roots[0].parent)).encode() + b"\0" + path.read_bytes())
    dropped = []
    if old.get("content") != content.hexdigest():
        for folder in sorted({p.parent for p in files}):
            for cache in _cache_dirs(folder):
                for f in (*cache.glob("*.nbi"), *cache.glob("*.nbc")):
                    try:
                        f.unlink()
                        dropped.append(f)
                    except FileNotFoundError:  # another process dropped it first
                        pass
    try:
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"{stamp.name}.{os.getpid()}")
        tmp.write_text(json.dumps({"stat": quick.hexdigest(), "content": content.hexdigest()}))
        os.replace(tmp, stamp)
    except OSError:  # a read-only installation: nothing there changes in place
        pass
    return dropped


def guard() -> None:
    """drop_stale for this project's packages, saying so on stderr when it dropped any."""
    if os.environ.get("NUMBA_DISABLE_JIT", "0") != "0":
        return
    base = Path(__file__).resolve().parents[1]
    roots = [base / name for name in PACKAGES if (base / name / "__init__.py").is_file()]
    dropped = drop_stale(roots, roots[0] / "__pycache__" / STAMP)
    if dropped:
        print(f"flightstack: compiled sources changed since numba cached them: {len(dropped)} cache "
              "files dropped, the compiled path compiles again at first use", file=sys.stderr)

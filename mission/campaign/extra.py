"""The sweep's own dependencies, pandas and pyarrow for its Parquet table: the `sweep` extra of
pyproject.toml, not in a plain `pip install .` (the main job never imports them; 255 MB and ~10 s of
the install's CPU), so a command that needs them says which extra brings them."""

from __future__ import annotations

import importlib.util

MODULES = ("pandas", "pyarrow")


def missing() -> str | None:
    """The error when the extra is not installed (looked up, not imported), else None."""
    gone = [m for m in MODULES if importlib.util.find_spec(m) is None]
    if not gone:
        return None
    return (f"{' and '.join(gone)} not installed: a sweep's table needs the sweep extra, "
            f"pip install 'flightstack[sweep]' (from a clone: pip install '.[sweep]')")

"""flightstack: a multirotor flight stack with per-rotor load-cell thrust feedback."""

from flightstack import compiled_linking as _linking
from flightstack.compiled_cache import guard as _guard

__version__ = "0.1.0"

_guard()  # before any compiled function's first call in this process (compiled_cache.py: why)
_linking.install()  # each compiled library runs its own callee copies (compiled_linking.py: why)

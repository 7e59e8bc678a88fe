"""The local sweep workers' fork base: multiprocessing's fork server imports this module before it
forks any worker (local_pool.start's preload), so every worker starts warm (runner._warm: the
task function's imports, numba's cache loaded, a first flight), paid once, not once per worker.
Nothing else imports it: importing it flies that warm-up.

A failed warm-up is left to the workers, whose tasks then raise it, each reported as its task's
failure (here it would end the fork server and fail the pool with no message). The fork server
leaves without the interpreter's teardown (numba's and LLVM's, ~0.5 s of CPU): it writes nothing.
"""

import atexit
import os

from mission.campaign import runner

try:
    runner._warm()
except Exception:  # noqa: BLE001 - see above: each task meets it again and reports it
    pass
atexit.register(os._exit, 0)

"""Import first in a bench script: the numeric libraries run single-threaded, so a bench of one core
measures one core (an OpenBLAS pool left spinning after a set-up call would otherwise burn the
other core and show up in the process's CPU time). Same setting as the sweep's workers
(mission/campaign/local_pool.py ONE_THREAD); an explicit setting in the environment wins."""

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

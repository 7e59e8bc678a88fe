"""sitl: the simulated world (rigid bodies, rotors, environment, sensors) and the lockstep runner."""

import flightstack  # noqa: F401  (its import drops stale numba caches and makes each library's callee copies local)

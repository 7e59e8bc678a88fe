"""sitl: the simulated world (rigid bodies, rotors, environment, sensors) and the lockstep runner."""

import flightstack  # noqa: F401  (its import drops numba caches a changed source made stale)

"""sitl: the simulated world (rigid bodies, rotors, environment, sensors) and the lockstep runner."""

import flightstack  # noqa: F401  (its import drops numba caches a changed source made stale)
from sitl import local_copies

local_copies.install()  # before any of the world compiles: each library runs its own callee copies

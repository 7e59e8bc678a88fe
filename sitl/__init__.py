"""sitl: the simulated world (rigid bodies, rotors, environment, sensors) and the lockstep runner."""

"""The world around the vehicle: the disturbance fan's jet, the moving ground plate, wind and gusts.

Each model is a parameter array (from a TOML file), a state array and compiled pure functions over
them (see docs/architecture.md "The fast path"); a small Python class per model owns its seeded
generator and its pre-drawn noise block.
"""

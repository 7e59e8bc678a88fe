"""Simulated sensors: load cells with their NAU7802 ADC, the BNO055 IMU, Optitrack motion capture
and the INA226 power monitor. Each keeps an exact integer-microsecond sample clock, its own seeded
generator, and (except the load cells, read by the compiled thrust loops directly) a delivery
ring from which the World polls `flightstack.types` samples once their latency has passed.
"""

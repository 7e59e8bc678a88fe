"""flightstack: a multirotor flight stack with per-rotor load-cell thrust feedback."""

__version__ = "0.1.0"

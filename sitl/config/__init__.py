"""World parameter files (TOML, every constant with its unit and source) and their loader."""

from sitl.config.loader import ConfigError, Spec, load_config

__all__ = ["ConfigError", "Spec", "load_config"]

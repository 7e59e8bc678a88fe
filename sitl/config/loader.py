"""Load a world parameter file against the schema the code expects.

A file is TOML whose leaves are `name = { value = <number or array>, unit = "<unit>", source = "<where
it came from>" }`, grouped in tables. The caller passes a schema of dotted keys -> Spec; every key
must be present, carry exactly the expected unit and a non-empty source, and satisfy the Spec's
bounds. Errors name the file and the key. Keys in the file that the schema does not know are errors
too: a typo must not silently fall back to a default.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Mapping

import numpy as np


class ConfigError(ValueError):
    """A missing, malformed or out-of-range world parameter; the message names the key."""


@dataclass(frozen=True, slots=True)
class Spec:
    unit: str  # expected unit string, e.g. "kg", "m", "N/(rad/s)^2", "" for dimensionless
    min: float = -math.inf  # inclusive bounds, applied to every element of an array value
    max: float = math.inf
    length: int | None = None  # arrays: required element count (None: scalar)
    positive: bool = False  # strictly > 0 (masses, inertias, resistances, rates)


def _flatten(table: Mapping, prefix: str = "") -> dict[str, Mapping]:
    leaves: dict[str, Mapping] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and "value" in v:
            leaves[key] = v
        elif isinstance(v, Mapping):
            leaves.update(_flatten(v, key + "."))
        else:
            raise ConfigError(f"{key}: expected {{ value = ..., unit = ..., source = ... }}, got {v!r}")
    return leaves


@lru_cache(maxsize=1)
def _shipped():
    return resources.files("sitl.config")  # ~0.2 ms a call: once per process


def _resolve(name: str | Path) -> tuple[str, str]:
    """A bare name (e.g. "quad") is a file shipped in sitl/config; anything else is a path."""
    p = Path(name)
    if p.suffix != ".toml" and p.parent == Path("."):
        res = _shipped().joinpath(f"{p.name}.toml")
        if not res.is_file():
            raise ConfigError(f"{name}: no shipped parameter file sitl/config/{p.name}.toml")
        return str(res), res.read_text()
    try:
        return str(p), p.read_text()
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such parameter file") from None


@lru_cache(maxsize=64)
def _leaves(where: str, text: str) -> dict[str, Mapping]:
    """The file's leaves by dotted key, parsed once per distinct text (a sweep builds a world per
    flight from the same ~16 files: their TOML parse was ~2/3 of a world's construction)."""
    try:
        return _flatten(tomllib.loads(text))
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{where}: not valid TOML: {e}") from None
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None


def _value(where: str, key: str, spec: Spec, raw: object) -> float | np.ndarray:
    """A leaf's value checked against its Spec: a float, or a float64 array for a Spec with a length."""
    try:
        arr = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: {key}: {raw!r} is not a number") from None
    if spec.length is None and arr.ndim != 0:
        raise ConfigError(f"{where}: {key}: expected a number, got {raw!r}")
    if spec.length is not None and arr.shape != (spec.length,):
        raise ConfigError(f"{where}: {key}: expected {spec.length} numbers, got {raw!r}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{where}: {key}: {raw!r} is not finite")
    if spec.positive and np.any(arr <= 0):
        raise ConfigError(f"{where}: {key}: {raw!r} must be > 0 [{spec.unit}]")
    if np.any(arr < spec.min) or np.any(arr > spec.max):
        raise ConfigError(f"{where}: {key}: {raw!r} outside [{spec.min:g}, {spec.max:g}] [{spec.unit}]")
    return float(arr) if spec.length is None else arr


@dataclass(frozen=True, slots=True)
class _Checked:
    """One file's text checked against one schema, each verdict kept as the load would meet it: the
    file's first unknown key, its leaves, and per schema key the problem of its unit or source (or
    its absence), and its value or the value's problem (an override replaces the value only)."""

    unknown: str | None
    leaves: frozenset[str]
    meta: dict[str, str | None]
    values: dict[str, float | np.ndarray]
    bad: dict[str, str]


@lru_cache(maxsize=256)
def _checked(where: str, text: str, schema: tuple[tuple[str, Spec], ...]) -> _Checked:
    """`load_config`'s checks of the file's own leaves, once per file text and schema (a sweep builds
    a world per flight from the same files: checking them was ~2/3 of a world's construction once
    parsed). Keyed on the text, so a file changed on disk is checked anew."""
    leaves = _leaves(where, text)
    unknown = sorted(set(leaves) - {key for key, _ in schema})
    meta: dict[str, str | None] = {}
    values: dict[str, float | np.ndarray] = {}
    bad: dict[str, str] = {}
    for key, spec in schema:
        leaf = leaves.get(key)
        if leaf is None:
            meta[key] = f"{where}: missing key {key!r} [{spec.unit}]"
            continue
        unit, source = leaf.get("unit"), leaf.get("source")
        if unit != spec.unit:
            meta[key] = f"{where}: {key}: unit {unit!r}, expected {spec.unit!r}"
        elif not isinstance(source, str) or not source.strip():
            meta[key] = f"{where}: {key}: no source given"
        else:
            meta[key] = None
        try:
            values[key] = _value(where, key, spec, leaf["value"])
        except ConfigError as e:
            bad[key] = str(e)
    return _Checked(f"{where}: unknown key {unknown[0]!r}" if unknown else None, frozenset(leaves), meta, values, bad)


def load_config(
    name: str | Path, schema: Mapping[str, Spec], overrides: Mapping[str, object] | None = None
) -> dict[str, float | np.ndarray]:
    """Values of every schema key (floats, or float64 arrays for Specs with a length), a fresh copy
    each call: a caller may change what it gets, no other load sees it.

    `overrides` replaces the value of existing keys (dotted, as in the schema) before any check, so
    an overridden value is validated like one in the file; overriding an unknown key is an error.
    """
    where, text = _resolve(name)
    c = _checked(where, text, tuple(schema.items()))
    if c.unknown is not None:
        raise ConfigError(c.unknown)
    overrides = overrides or {}
    for key in overrides:
        if key not in c.leaves:
            raise ConfigError(f"{where}: override of unknown key {key!r}")
    out: dict[str, float | np.ndarray] = {}
    for key, spec in schema.items():
        if c.meta[key] is not None:
            raise ConfigError(c.meta[key])
        if key in overrides:
            out[key] = _value(where, key, spec, overrides[key])
            continue
        if key in c.bad:
            raise ConfigError(c.bad[key])
        value = c.values[key]
        out[key] = value if spec.length is None else value.copy()
    return out


def parse_assignment(text: str) -> tuple[str, object]:
    """`KEY=VALUE` from a command line as an override: the key as given ("<file>.<dotted.key>"),
    the value as TOML reads it (a number or an array of numbers); checked later by load_config."""
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key or not raw:
        raise ValueError(f"{text!r}: expected KEY=VALUE")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        raise ValueError(f"{text!r}: {raw!r} is not a number or an array of numbers") from None
    if isinstance(value, bool) or not isinstance(value, (int, float, list)):
        raise ValueError(f"{text!r}: {raw!r} is not a number or an array of numbers")
    return key, value

"""The parameter table: every tunable with its metadata, saved and loaded atomically."""

from flightstack.params.table import ParamDef, ParamError, ParamTable, ParamType

__all__ = ["ParamDef", "ParamError", "ParamTable", "ParamType"]

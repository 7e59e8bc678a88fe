"""Logs: the telemetry log (.tlog) of every MAVLink message, and the on-board ULog of loop signals."""

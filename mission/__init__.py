"""mission: the ground-station side (missions over MAVLink, the paper's trials, metrics, reports)."""

"""The MAVLink 2 endpoint of the vehicle: links, signing, parameters, commands, missions, telemetry."""

"""Pure control laws: PID, Butterworth filter, static thrust map, thrust loop (+ bypass), attitude,
mixer and position. No clock, no socket: samples, set-points and dt in, commands out."""

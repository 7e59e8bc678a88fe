"""Telemetry log: each MAVLink packet prefixed by an 8-byte big-endian microsecond time stamp,
the format pymavlink, MAVProxy and MAVExplorer read.

The stamp is `epoch_us + t_us`: the wall-clock instant the run started plus *simulated* time, so
a log of a run at --speed 10 still spaces its packets in vehicle time. The packets queued since
the last `flush` go to the file in one unbuffered write (the SITL flushes every frame it waits
after, else every few frames: sitl.process OUTPUT_FRAMES), so a killed process leaves whole
packets behind.
"""

from __future__ import annotations

import os
import struct

_STAMP = struct.Struct(">Q")


class TlogWriter:
    def __init__(self, path: str | os.PathLike, epoch_us: int) -> None:
        self.path = os.fspath(path)
        self._f = open(self.path, "wb", buffering=0)
        self._epoch_us = epoch_us
        self._pending: list[bytes] = []
        self._stamp_t_us, self._stamp = None, b""  # a frame's packets share one time stamp: packed once

    def add(self, t_us: int, packet: bytes) -> None:
        if t_us != self._stamp_t_us:
            self._stamp_t_us, self._stamp = t_us, _STAMP.pack(self._epoch_us + t_us)
        self._pending += (self._stamp, packet)

    def flush(self) -> None:
        if self._pending:
            self._f.write(b"".join(self._pending))
            self._pending.clear()

    def close(self) -> None:
        self.flush()
        self._f.close()

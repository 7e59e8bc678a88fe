"""A minimal ULog writer (PX4's on-board log format, read by pyulog, PlotJuggler, Flight Review).

Definitions (format, info, initial parameters, subscriptions) are written when logging starts;
afterwards each `write` adds one data message and `param` a changed parameter. Messages are
collected and written by `flush` in one unbuffered write, so a process killed between flushes
leaves a file that ends on a whole message and reads back up to the last flush.
"""

from __future__ import annotations

import os
import struct
from typing import Iterable, Sequence

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1
_CTYPE = {"float": "f", "double": "d", "uint8_t": "B", "int32_t": "i", "uint64_t": "Q", "bool": "?"}
Field = tuple[str, str, int]  # (name, ULog type, array length; 1 = scalar)


def _msg(kind: bytes, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), kind[0]) + payload


def _key_value(key: str, value: bytes) -> bytes:
    k = key.encode()
    return struct.pack("<B", len(k)) + k + value


class ULogWriter:
    def __init__(self, path: str | os.PathLike, t_us: int, info: dict[str, str] | None = None) -> None:
        self.path = os.fspath(path)
        self._f = open(self.path, "wb", buffering=0)
        self._pending: list[bytes] = []
        self._topics: dict[str, tuple[int, struct.Struct]] = {}
        self._started = False
        header = MAGIC + bytes([VERSION]) + struct.pack("<Q", t_us)
        flags = _msg(b"B", bytes(16) + struct.pack("<3Q", 0, 0, 0))
        # the definitions section, in the order readers expect: subscriptions ('A') end it
        self._head = [header, flags]
        self._params: list[bytes] = []
        self._subscriptions: list[bytes] = []
        for key, value in (info or {}).items():
            v = value.encode()
            self._head.append(_msg(b"I", _key_value(f"char[{len(v)}] {key}", v)))

    def add_topic(self, name: str, fields: Sequence[Field]) -> None:
        """Define a topic; its first field is always `uint64_t timestamp` (us)."""
        if self._started:
            raise RuntimeError("ULog topics must be defined before the first data message")
        spec = "".join(f"{t}{f'[{n}]' if n > 1 else ''} {f};" for f, t, n in fields)
        fmt = "<Q" + "".join(f"{n}{_CTYPE[t]}" for _, t, n in fields)
        msg_id = len(self._topics)
        self._head.append(_msg(b"F", f"{name}:uint64_t timestamp;{spec}".encode()))
        self._subscriptions.append(_msg(b"A", struct.pack("<BH", 0, msg_id) + name.encode()))
        self._topics[name] = (msg_id, struct.Struct(fmt))

    def param(self, name: str, value: float | int) -> None:
        """A parameter value (all of them before the first data message, then each change)."""
        if isinstance(value, int):
            body = _key_value(f"int32_t {name}", struct.pack("<i", value))
        else:
            body = _key_value(f"float {name}", struct.pack("<f", value))
        (self._pending if self._started else self._params).append(_msg(b"P", body))

    def write(self, name: str, t_us: int, values: Iterable[float]) -> None:
        if not self._started:
            self._f.write(b"".join(self._head + self._params + self._subscriptions))
            self._started = True
        msg_id, packer = self._topics[name]
        self._pending.append(_msg(b"D", struct.pack("<H", msg_id) + packer.pack(t_us, *values)))

    def text(self, t_us: int, level: int, message: str) -> None:
        """A logged string (level 0 emergency .. 7 debug, as syslog and MAV_SEVERITY)."""
        self._pending.append(_msg(b"L", struct.pack("<BQ", ord("0") + level, t_us) + message.encode()))

    def flush(self) -> None:
        if self._pending and self._started:
            self._f.write(b"".join(self._pending))
            self._pending.clear()

    def close(self) -> None:
        self.flush()
        self._f.close()

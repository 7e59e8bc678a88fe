"""Integer-microsecond sample clocks and latency-delayed delivery rings shared by the sensors.

Clock: sample `k` of a device at `rate_hz` is stamped `t_k = (k * 1_000_000) // rate_hz` us and is
computed at the first base tick at or after `t_k` (docs/architecture.md "Rates"). The index of the
next sample lives in the sensor's state array.

Delivery: a sensor writes each finished sample as one row of its ring, `[stamp_us, visible_us,
values...]`, and counts rows written in its state. `Delivery.poll(now_us)` returns, in order, the
rows that became visible (visible_us <= now_us) since the last poll. Latency is constant per
sensor, so visibility order is write order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

STAMP = 0  # ring columns common to every sensor
VISIBLE = 1


@njit(cache=True)
def due_stamp(state, k_index, rate_hz, t_us):
    """Stamp (us) of the next sample if it is due at tick `t_us`, else -1; advances the index.

    `state[k_index]` holds the next sample index k (in place). One sample per call: the rates
    served here (<= 1 kHz, checked at load) never owe two samples in one 1 ms tick.
    """
    k = np.int64(state[k_index])
    t_k = (k * np.int64(1_000_000)) // np.int64(rate_hz)
    if t_us < t_k:
        return np.int64(-1)
    state[k_index] = k + 1
    return t_k


@njit(cache=True)
def ring_row(state, count_index, ring):
    """Row of `ring` to write the next sample into; advances the write count in `state`."""
    n = int(state[count_index])
    state[count_index] = n + 1
    return n % ring.shape[0]


class Delivery:
    """Reads a sensor's ring in write order, returning rows whose latency has elapsed."""

    def __init__(self, ring: np.ndarray, state: np.ndarray, count_index: int):
        self.ring = ring
        self.state = state
        self.count_index = count_index
        self.read = 0

    def poll(self, now_us: int) -> list[np.ndarray]:
        written = int(self.state[self.count_index])
        if written - self.read > self.ring.shape[0]:
            raise RuntimeError(
                f"sensor ring overrun: {written - self.read} samples pending in a ring of "
                f"{self.ring.shape[0]}; poll more often"
            )
        rows = []
        while self.read < written:
            row = self.ring[self.read % self.ring.shape[0]]
            if row[VISIBLE] > now_us:
                break
            rows.append(row.copy())
            self.read += 1
        return rows

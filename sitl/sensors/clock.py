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

import math

import numpy as np
from numba import njit

from sitl.borrowed import NO_NRT
from sitl.config import ConfigError
from sitl.environment.noise import NoiseBlock, take_row

STAMP = 0  # ring columns common to every sensor
VISIBLE = 1

# state header common to every sensor: noise cursor (see sitl.environment.noise), index of the
# next sample, rows written to the ring, stamp of the next sample (us; kept so that a tick with
# nothing due costs one comparison)
H_CURSOR, H_K, H_COUNT, H_NEXT = 0, 1, 2, 3
N_HEADER = 4

MAX_RATE_HZ = 1000.0  # one sample per 1 ms base tick at most


def check_rate(file: str, key: str, rate_hz: float) -> float:
    """A sample rate must be a whole number of hertz (exact clocks) no faster than the base tick."""
    if rate_hz != round(rate_hz) or not 1.0 <= rate_hz <= MAX_RATE_HZ:
        raise ConfigError(f"{file}: {key}: {rate_hz!r} Hz must be a whole number in 1..{MAX_RATE_HZ:g}")
    return rate_hz


@njit(cache=True, error_model="numpy", **NO_NRT)
def due_stamp(state, rate_hz, t_us):
    """Stamp (us) of the next sample if it is due at tick `t_us`, else -1; advances the clock.

    `state[H_K]` holds the next sample index k and `state[H_NEXT]` its stamp (in place; a fresh
    state of zeros is sample 0 at 0 us). One sample per call: the rates served here (<= 1 kHz,
    checked at load) never owe two samples in one 1 ms tick.
    """
    if t_us < state[H_NEXT]:
        return np.int64(-1)
    t_k = np.int64(state[H_NEXT])
    k = np.int64(state[H_K]) + 1
    state[H_K] = k
    state[H_NEXT] = (k * np.int64(1_000_000)) // np.int64(rate_hz)
    return t_k


@njit(cache=True)
def clock_running(state):
    """False while the clock is stopped (stop_clock): no sample comes due."""
    return state[H_NEXT] < math.inf


@njit(cache=True)
def stop_clock(state):
    """Stop a sensor nobody reads: its stamp of the next sample goes to +inf, so the world tick's
    due check (`t_end >= state[H_NEXT]`) fails with no extra predicate."""
    state[H_NEXT] = math.inf


@njit(cache=True)
def start_clock(state, rate_hz, t_us, tick_us):
    """Restart a stopped clock on its grid at `t_us` (the end of the last tick of `tick_us`) with the
    sample an always-running clock would take next: it has taken every stamp up to t_us, at most one
    a tick (due_stamp), so a clock at the tick's own rate stays one sample behind."""
    rate, m, t = np.int64(rate_hz), np.int64(1_000_000), np.int64(t_us)
    k = min((t * rate) // m + 1, t // np.int64(tick_us))  # stamps <= t; ticks ended
    state[H_K] = k
    state[H_NEXT] = (k * m) // rate


@njit(cache=True, error_model="numpy", **NO_NRT)
def ring_row(state, count_index, ring):
    """Row of `ring` to write the next sample into; advances the write count in `state`."""
    n = int(state[count_index])
    state[count_index] = n + 1
    return n % ring.shape[0]


@njit(cache=True, error_model="numpy", **NO_NRT)
def stamp_row(state, ring, stamp, latency_us):
    """Claim the next ring row for a sample taken at `stamp` and visible `latency_us` later; its index."""
    r = ring_row(state, H_COUNT, ring)
    ring[r, STAMP] = stamp
    ring[r, VISIBLE] = stamp + latency_us
    return r


@njit(cache=True, error_model="numpy", **NO_NRT)
def open_sample(state, rate_hz, latency_us, noise, ring, t_us):
    """If a sample is due at tick `t_us`: its noise row and its stamped ring row; else (-1, -1)."""
    stamp = due_stamp(state, rate_hz, t_us)
    if stamp < 0:
        return -1, -1
    row = take_row(state, noise)
    return row, stamp_row(state, ring, stamp, latency_us)


@njit(cache=True, error_model="numpy", **NO_NRT)
def visible_end(ring, state, count_index, read, now_us):
    """The write count up to which the rows of `ring` after the `read` first ones are visible by
    `now_us` (the one rule of every reader of a ring: Delivery, World.sync's drains, the lockstep's
    intake; in write order, a row waits for the one before); -1 if more rows are unread than the
    ring holds (an overrun: Delivery raises)."""
    written = np.int64(state[count_index])
    n = ring.shape[0]
    if written - read > n:
        return np.int64(-1)
    k = np.int64(read)
    while k < written and ring[k % n, VISIBLE] <= now_us:
        k += 1
    return k


class Delivery:
    """Reads a sensor's ring in write order, returning rows whose latency has elapsed.

    The read count lives in `cursor[slot]` (int64), so compiled code (the lockstep's intake) can
    advance it in place; `use_cursor` moves it into a shared array."""

    def __init__(self, ring: np.ndarray, state: np.ndarray, count_index: int):
        self.ring = ring
        self.state = state
        self.count_index = count_index
        self.cursor = np.zeros(1, dtype=np.int64)
        self.slot = 0

    def use_cursor(self, cursor: np.ndarray, slot: int) -> None:
        cursor[slot] = self.read
        self.cursor, self.slot = cursor, slot

    @property
    def read(self) -> int:
        return int(self.cursor[self.slot])

    @read.setter
    def read(self, value: int) -> None:
        self.cursor[self.slot] = value

    def _unread(self) -> tuple[int, int]:
        """(read, written) row counts; raises if more rows are pending than the ring holds."""
        written = int(self.state[self.count_index])
        read = self.read
        if written - read > self.ring.shape[0]:
            raise RuntimeError(
                f"sensor ring overrun: {written - read} samples pending in a ring of "
                f"{self.ring.shape[0]}; poll more often"
            )
        return read, written

    def poll(self, now_us: int) -> list[np.ndarray]:
        read, written = self._unread()
        rows = []
        while read < written:
            row = self.ring[read % self.ring.shape[0]]
            if row[VISIBLE] > now_us:
                break
            rows.append(row.copy())
            read += 1
        self.read = read
        return rows

    def rows(self, now_us: int) -> list[list[float]]:
        """`poll` as Python lists, one slice of the ring converted at once: for a reader of a few
        rows a frame in Python (the SITL's load-cell log), where `take`'s numpy calls cost more."""
        read, written = self._unread()
        n = self.ring.shape[0]
        if written == read:
            return []
        start = read % n
        stop = start + (written - read)
        rows = self.ring[start:stop].tolist() if stop <= n else self.ring[start:].tolist() + self.ring[: stop - n].tolist()
        k = 0
        while k < len(rows) and rows[k][VISIBLE] <= now_us:
            k += 1
        self.read = read + k
        return rows[:k] if k < len(rows) else rows

    def discard(self) -> None:
        """Every row written marked read, none copied (World.place: samples of the old pose); an
        overrun raises as in `take`."""
        self.read = self._unread()[1]

    def take(self, now_us: int) -> np.ndarray:
        """`poll` as one 2-D copy of the rows (numpy, no Python loop per row): for draining many
        rows at once (World.sync's half-full rings), where `poll`'s
        per-row copies cost ~3x the compiled ticks that wrote them (the plant alone, bench/plant.py)."""
        read, _ = self._unread()  # (raises on an overrun)
        return self.take_rows(visible_end(self.ring, self.state, self.count_index, read, now_us) - read)

    def take_rows(self, k: int) -> np.ndarray:
        """The next `k` unread rows (visible_end less the read ones) as one 2-D copy, marked read."""
        read = self.read
        n = self.ring.shape[0]
        start = read % n
        stop = start + k
        self.read = read + k
        return self.ring[start:stop].copy() if stop <= n else np.concatenate((self.ring[start:], self.ring[: stop - n]))


class SampledSensor:
    """What every sensor's Python side holds: state, parameters, a noise block and a delivery ring.

    The World hands `state`, `params`, `noise.noise` and `ring` to the sensor's compiled sample
    function, calls `refill()` at least every `capacity_ticks` base ticks and polls in between.
    Each sensor's `samples(rows)` turns ring rows (a 2-D array, as `Delivery.take` gives them) into
    its typed samples (flightstack.types).
    """

    def __init__(self, params, state, rng, rate_hz, latency_s, noise_cols, ring_cols, block_ticks):
        self.params = params
        self.state = state
        per_block = int(np.ceil(block_ticks * rate_hz / 1000.0)) + 1
        self.noise = NoiseBlock(rng, per_block, noise_cols)
        pending = int(np.ceil(latency_s * rate_hz)) + 1  # samples written but not yet visible
        self.ring = np.zeros((per_block + pending, ring_cols))
        self.delivery = Delivery(self.ring, state, H_COUNT)
        self.block_ticks = block_ticks

    @property
    def capacity_ticks(self) -> int:
        return self.block_ticks

    def refill(self) -> None:
        self.noise.refill(self.state)

    def poll(self, now_us: int) -> list:
        """The samples (flightstack.types) whose rows became visible by `now_us`, in write order
        (the rows as one block: a numpy copy per row cost as much as the sample made of it)."""
        return self.samples(self.delivery.take(now_us))

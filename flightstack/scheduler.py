"""The one place that owns the flight stack's rates.

Everything runs off one base tick. A loop runs on every base tick whose index is a multiple of
its divisor, so its rate is exact over any number of ticks (no float accumulation). Sensors keep
their own integer-microsecond clocks (architecture.md): sample k of a device at f Hz is stamped
(k * 1_000_000) // f. The lockstep runner and its compiled `run_frame` take their divisors from here.
"""

from __future__ import annotations

BASE_TICK_US = 1000  # 1 kHz base tick; physics steps once per tick
THRUST_DIV = 2  # per-rotor thrust loops: 500 Hz (paper)
OUTER_DIV = 10  # estimator, position, attitude, mixer: 100 Hz, the IMU rate (paper)
TELEMETRY_DIV = 10  # telemetry: 100 Hz (paper)
LOADCELL_HZ = 320  # NAU7802 conversion rate (paper); the Butterworth filter is designed for it

FRAME_US = OUTER_DIV * BASE_TICK_US  # one Python frame = one outer-loop period
THRUST_DT = THRUST_DIV * BASE_TICK_US * 1e-6  # s
OUTER_DT = FRAME_US * 1e-6  # s


def rate_hz(divisor: int) -> float:
    """The rate of a loop that runs every `divisor` base ticks."""
    if divisor < 1:
        raise ValueError(f"divisor {divisor} must be a positive integer")
    return 1e6 / (divisor * BASE_TICK_US)


def due(tick: int, divisor: int) -> bool:
    """Whether a loop of this divisor runs on base tick number `tick`."""
    return tick % divisor == 0


def sample_time_us(k: int, rate: int) -> int:
    """Time stamp of sample k of a device clocked at `rate` Hz (exact integer microseconds)."""
    return (k * 1_000_000) // rate


def _check() -> None:
    # The frame must hold a whole number of thrust-loop periods, or the 500 Hz loop would drift
    # against the frame boundary.
    if FRAME_US % (THRUST_DIV * BASE_TICK_US):
        raise ValueError("the outer-loop period must be a multiple of the thrust-loop period")


_check()

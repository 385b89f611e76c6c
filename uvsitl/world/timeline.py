"""The simulated timeline: physics, sensors and autopilot on one clock of integer microseconds.

Tick k of a task at rate f (Hz) falls at floor(k * 1e6 / f), an absolute time computed from k, so rounding never
accumulates and rates that do not divide one another (1000 Hz physics, 400 Hz autopilot) share the timeline
exactly.
"""

from __future__ import annotations

import math

US_PER_S = 1_000_000


def tick_time_us(k: int, rate_hz: int) -> int:
    """Simulated time (us) of tick k of a task running at rate_hz."""
    return k * US_PER_S // rate_hz


def first_tick(time_s: float, rate_hz: int) -> int:
    """The first tick of a task at rate_hz at or after time_s (s)."""
    k = max(math.ceil(time_s * rate_hz), 0)
    while k > 0 and tick_time_us(k - 1, rate_hz) / US_PER_S >= time_s:
        k -= 1
    while tick_time_us(k, rate_hz) / US_PER_S < time_s:
        k += 1
    return k


def first_tick_s(time_s: float, rate_hz: int) -> float:
    """The time (s) of the first tick of a task at rate_hz at or after time_s (s)."""
    return tick_time_us(first_tick(time_s, rate_hz), rate_hz) / US_PER_S


def steps_until(time_us: int, rate_hz: int) -> int:
    """How many fixed steps of 1/rate_hz end at or before time_us: the physics steps run before a tick at time_us."""
    return time_us * rate_hz // US_PER_S


def last_tick_at(time_us: int, rate_hz: int) -> int:
    """The last tick of a task at rate_hz at or before time_us (us): the largest k with tick_time_us(k) <= time_us."""
    return ((time_us + 1) * rate_hz - 1) // US_PER_S

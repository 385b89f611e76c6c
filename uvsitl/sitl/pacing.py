"""Pacing: the simulated timeline (uvsitl.world.timeline) held to the wall clock, and how late the ticks came.

Wall-clock pacing uses absolute deadlines (start + simulated / speedup) on time.monotonic, as the timeline's
ticks are absolute, so the clock never drifts.
"""

from __future__ import annotations

import math
import time
from array import array
from collections.abc import Callable
from dataclasses import dataclass, field

from uvsitl.world.timeline import US_PER_S


@dataclass
class LatenessStats:
    """Distribution of how late each autopilot tick started against its wall deadline (s).

    A fixed histogram (10 us bins up to 100 ms, then an overflow bin) keeps memory bounded on long runs; its
    counts are an array of machine integers, which the garbage collector does not visit one by one (a list's
    10,001 are visited at each collection while it is young: ~1 ms for twenty of a fleet's vehicles started
    together).
    """

    bin_s: float = 10e-6
    bins: array = field(default_factory=lambda: array("q", [0]) * 10_001)
    count: int = 0
    misses: int = 0
    max_s: float = 0.0

    def add(self, late_s: float, missed: bool, ticks: int = 1) -> None:
        """Record the lateness (s, >= 0) of ticks ticks and whether they missed their deadline."""
        self.count += ticks
        self.misses += ticks if missed else 0
        if late_s > self.max_s:
            self.max_s = late_s
        self.bins[min(int(late_s / self.bin_s), len(self.bins) - 1)] += ticks

    def percentile_s(self, q: float) -> float:
        """The q-th percentile (0-100) of lateness (s), to the histogram's resolution (upper bin edge)."""
        if not self.count:
            return 0.0
        rank = math.ceil(q / 100.0 * self.count)
        seen = 0
        for i, n in enumerate(self.bins):
            seen += n
            if seen >= max(rank, 1):
                return min((i + 1) * self.bin_s, self.max_s)
        return self.max_s


@dataclass(frozen=True)
class Shortfall:
    """The loop could not keep up with the promised speedup over the last window (wall seconds)."""

    promised: float
    achieved: float
    window_s: float


class Pacer:
    """Holds simulated time to speedup x wall time on absolute deadlines; speedup None runs flat out.

    miss_tolerance_s: lateness (wall s) above which a tick counts as a deadline miss;
    max_lag_s: lag beyond which the pacer stops trying to catch up (the deadlines are re-anchored, so a
    stall is not followed by a burst) and reports a Shortfall; report_interval_s: at most one report per
    this many wall seconds; start_s: when simulated time 0 falls due (clock's s; default now).
    """

    def __init__(self, speedup: float | None, miss_tolerance_s: float = 1e-3, max_lag_s: float = 1.0,
                 report_interval_s: float = 5.0, clock: Callable[[], float] = time.monotonic,
                 start_s: float | None = None) -> None:
        self.speedup = speedup
        self.miss_tolerance_s = miss_tolerance_s
        self.max_lag_s = max_lag_s
        self.report_interval_s = report_interval_s
        self.clock = clock
        self.stats = LatenessStats()
        self.slips = 0
        self._anchor_wall = clock() if start_s is None else start_s
        self._anchor_sim_us = 0
        self._window_wall = self._anchor_wall
        self._window_sim_us = 0
        self._short_in_window = False
        self._start_wall = self._anchor_wall
        self._stop_wall: float | None = None

    def deadline(self, sim_us: int) -> float:
        """Wall time (monotonic s) at which simulated time sim_us (us) is due."""
        return self._anchor_wall + (sim_us - self._anchor_sim_us) / (US_PER_S * self.speedup)

    def wait_until(self, sim_us: int, wait: Callable[[float], None], max_wait_s: float = 0.05) -> None:
        """Block until sim_us is due, calling wait(timeout_s) (e.g. a socket poll) in slices of at most max_wait_s."""
        if self.speedup is None:
            return
        due = self.deadline(sim_us)
        while True:
            remaining = due - self.clock()
            if remaining <= 0.0:
                return
            wait(min(remaining, max_wait_s))

    def due_us(self) -> int:
        """The simulated time (us) due now: the deadline of every tick up to it has come."""
        return self._anchor_sim_us + math.floor((self.clock() - self._anchor_wall) * US_PER_S * self.speedup)

    def record(self, sim_us: int, ticks: int = 1, since_s: float = -math.inf) -> Shortfall | None:
        """Note that the tick due at sim_us starts now (or ticks ticks, the last at sim_us, flown at once);
        returns a Shortfall when the speedup is not being held. since_s (monotonic s): when a host (a fleet's
        event loop) was due to look at the vehicle; a tick counts late only by how long after both its deadline
        and since_s it ran (docs/sitl.md, Many vehicles in one process)."""
        now = self.clock()
        if self.speedup is not None:
            late = max(now - max(self.deadline(sim_us), since_s), 0.0)
            self.stats.add(late, late > self.miss_tolerance_s, ticks)
            if late > self.max_lag_s:
                self._anchor_wall, self._anchor_sim_us = now, sim_us
                self.slips += 1
                self._short_in_window = True
        window = now - self._window_wall
        if window < self.report_interval_s:
            return None
        achieved = (sim_us - self._window_sim_us) / US_PER_S / window
        report = (Shortfall(self.speedup, achieved, window)
                  if self.speedup is not None and self._short_in_window else None)
        self._window_wall, self._window_sim_us, self._short_in_window = now, sim_us, False
        return report

    def stop(self) -> None:
        """The vehicle flies no more: real_time_factor's wall clock stops now, however long its saving waits."""
        if self._stop_wall is None:
            self._stop_wall = self.clock()

    def real_time_factor(self, sim_us: int) -> float:
        """Simulated seconds per wall second since the pacer started (until stop(), if it was called)."""
        elapsed = (self.clock() if self._stop_wall is None else self._stop_wall) - self._start_wall
        return sim_us / US_PER_S / elapsed if elapsed > 0 else 0.0

"""Log lines for a person on stderr: a handler that writes to whatever sys.stderr is at the time, and a rate limit
for lines a peer can cause at will (a Foxglove client that goes away with messages queued makes the SDK log an
error for each): a few lines an interval, then one count of what was dropped."""

from __future__ import annotations

import logging
import math
import sys
import threading
import time
from collections.abc import Callable


class StderrHandler(logging.StreamHandler):
    """Log lines to whatever sys.stderr is at the time (a command may be run in-process, e.g. by tests)."""

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, _value) -> None:
        pass


class RateLimit(logging.Filter):
    """Lets the first `burst` records of every `interval_s` through (of `clock`, s) and drops the rest; the first
    record let through after some were dropped says how many, and take_suppressed() hands over the count not
    yet told (for a last line at shutdown)."""

    def __init__(self, burst: int, interval_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__()
        self.burst, self.interval_s = burst, interval_s
        self._clock = clock
        self._lock = threading.Lock()  # records come from the SDK's threads as well as ours
        self._window_s = -math.inf
        self._passed = 0
        self._suppressed = 0

    def filter(self, record: logging.LogRecord) -> bool:
        now = self._clock()
        with self._lock:
            if now - self._window_s >= self.interval_s:
                self._window_s, self._passed = now, 0
            if self._passed >= self.burst:
                self._suppressed += 1
                return False
            self._passed += 1
            suppressed, self._suppressed = self._suppressed, 0
        if suppressed:
            record.msg, record.args = f"{record.getMessage()} (after {suppressed} lines suppressed)", ()
        return True

    def take_suppressed(self) -> int:
        """The records dropped since the last one let through (or the last call), and start that count afresh."""
        with self._lock:
            suppressed, self._suppressed = self._suppressed, 0
        return suppressed

    def describe(self, suppressed: int) -> str:
        """The line that tells of `suppressed` dropped records."""
        return f"{suppressed} lines suppressed (at most {self.burst} every {self.interval_s:g} s)"

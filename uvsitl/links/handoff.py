"""The fixed-rate loop's hand-off to a publisher thread: the loop only enqueues, the thread does the slow I/O.

A bounded queue (a sample finding it full is dropped and counted) and one daemon thread that calls
deliver(kind, item) for every entry in order. After draining the queue the thread pauses DRAIN_PAUSE_S,
so at high sample rates (speedup max) it takes the GIL from the loop a few hundred times a second instead
of once a sample; a sample arriving after a quiet spell (the normal case at speedup 1) goes out at once.
Zenoh telemetry and the Foxglove view each have one.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from typing import Any

QUEUE_SIZE = 10_000              # samples waiting for the publisher thread
CLOSE_TIMEOUT_S = 5.0            # longest close() waits for the queue to drain
DRAIN_PAUSE_S = 0.005            # publisher thread's pause after emptying the queue

_STOP = object()


class Handoff:
    """A queue drained by a thread named name into deliver(kind, item); a failing deliver is logged to log."""

    def __init__(self, name: str, deliver: Callable[[str, Any], None], log: logging.Logger) -> None:
        self._deliver = deliver
        self._log = log
        self._name = name
        self._closed = False
        self._lock = threading.Lock()
        self.dropped = 0  # samples dropped because the queue was full
        self._queue: queue.SimpleQueue = queue.SimpleQueue()  # C-level put: the cheapest hand-off
        self._worker = threading.Thread(target=self._run, name=name, daemon=True)
        self._worker.start()

    def put(self, kind: str, item: Any) -> None:
        """Queue one sample (from the loop: never blocks); nothing after close()."""
        if self._closed:
            return
        if self._queue.qsize() >= QUEUE_SIZE:
            self.dropped += 1
        else:
            self._queue.put((kind, item))

    def close(self) -> None:
        """Deliver what is queued (at most CLOSE_TIMEOUT_S), then stop the thread; safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._queue.put(_STOP)
        self._worker.join(CLOSE_TIMEOUT_S)
        if self._worker.is_alive():
            self._log.warning("%s: thread did not finish within %.0f s; closing anyway", self._name, CLOSE_TIMEOUT_S)
        if self.dropped:
            self._log.warning("%s: %d samples dropped (queue full)", self._name, self.dropped)

    def _run(self) -> None:
        q = self._queue
        while True:
            entry = q.get()
            while entry is not _STOP:
                kind, item = entry
                try:
                    self._deliver(kind, item)
                except Exception as exc:  # a failed delivery must not end the thread and lose the rest
                    self._log.warning("%s: cannot publish %s: %s", self._name, kind, exc)
                try:
                    entry = q.get_nowait()
                except queue.Empty:
                    break
            if entry is _STOP:
                return
            time.sleep(DRAIN_PAUSE_S)

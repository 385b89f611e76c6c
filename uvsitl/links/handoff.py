"""The fixed-rate loop's hand-off to a publisher thread: the loop only enqueues, the thread does the slow I/O.

A bounded queue (a sample finding it full is dropped and counted) and one daemon thread that hands every entry,
in order, to the lane that queued it. After draining the queue the thread pauses DRAIN_PAUSE_S, so at high sample
rates (speedup max) it takes the GIL from the loop a few hundred times a second instead of once a sample; a sample
arriving after a quiet spell (the normal case at speedup 1) goes out at once. Zenoh telemetry and the Foxglove view
of a vehicle each have one (own_lane); the vehicles of a fleet's process share one, each publisher on a lane of
its own (Handoff.lane): a thread per vehicle would take the GIL from the loop at every sample of every vehicle.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from typing import Any

QUEUE_SIZE = 10_000              # samples waiting for the publisher thread
CLOSE_TIMEOUT_S = 5.0            # longest a close waits for the queue to drain
DRAIN_PAUSE_S = 0.005            # publisher thread's pause after emptying the queue

_STOP = object()


class Lane:
    """One publisher's way into a Handoff: put(kind, item) has the thread call deliver(kind, item); a failing
    deliver is logged to log. Its drops are its own."""

    def __init__(self, handoff: Handoff, name: str, deliver: Callable[[str, Any], None], log: logging.Logger,
                 owned: bool) -> None:
        self._handoff, self._name, self._deliver, self._log, self._owned = handoff, name, deliver, log, owned
        self._closed = False
        self._lock = threading.Lock()
        self.dropped = 0  # samples dropped because the queue was full

    def put(self, kind: str, item: Any) -> None:
        """Queue one sample (from the loop: never blocks); nothing after close()."""
        if self._closed:
            return
        if not self._handoff.offer((self, kind, item)):
            self.dropped += 1

    def deliver(self, kind: str, item: Any) -> None:
        """The thread's call: deliver one sample, a failure logged (it must not end the thread and lose the rest)."""
        try:
            self._deliver(kind, item)
        except Exception as exc:  # noqa: BLE001 - see the docstring
            self._log.warning("%s: cannot publish %s: %s", self._name, kind, exc)

    def close(self) -> None:
        """Deliver what this lane queued (at most CLOSE_TIMEOUT_S), then take no more; the thread stopped too
        when the hand-off is this lane's own. Safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        if self._owned:
            self._handoff.close()
        elif not self._handoff.flush(CLOSE_TIMEOUT_S):
            self._log.warning("%s: queue not drained within %.0f s; closing anyway", self._name, CLOSE_TIMEOUT_S)
        if self.dropped:
            self._log.warning("%s: %d samples dropped (queue full)", self._name, self.dropped)


class Handoff:
    """A queue drained by a thread named name into the lanes that fill it."""

    def __init__(self, name: str, log: logging.Logger) -> None:
        self._name, self._log = name, log
        self._closed = False
        self._lock = threading.Lock()
        self._queue: queue.SimpleQueue = queue.SimpleQueue()  # C-level put: the cheapest hand-off
        self._worker = threading.Thread(target=self._run, name=name, daemon=True)
        self._worker.start()

    def lane(self, name: str, deliver: Callable[[str, Any], None], log: logging.Logger) -> Lane:
        """A publisher's lane on this shared hand-off (its owner closes the hand-off)."""
        return Lane(self, name, deliver, log, owned=False)

    def offer(self, entry: tuple) -> bool:
        """Queue entry unless the queue is full or closed; whether it was queued."""
        if self._closed or self._queue.qsize() >= QUEUE_SIZE:
            return False
        self._queue.put(entry)
        return True

    def flush(self, timeout_s: float) -> bool:
        """Wait until everything queued so far is delivered (at most timeout_s); whether it was."""
        if self._closed:
            return True
        done = threading.Event()
        self._queue.put(done)
        return done.wait(timeout_s)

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

    def _run(self) -> None:
        q = self._queue
        while True:
            entry = q.get()
            while entry is not _STOP:
                if isinstance(entry, threading.Event):
                    entry.set()
                else:
                    lane, kind, item = entry
                    lane.deliver(kind, item)
                try:
                    entry = q.get_nowait()
                except queue.Empty:
                    break
            if entry is _STOP:
                return
            time.sleep(DRAIN_PAUSE_S)


def own_lane(name: str, deliver: Callable[[str, Any], None], log: logging.Logger,
             shared: Handoff | None = None) -> Lane:
    """A publisher's lane: on the shared hand-off when given one, else on a hand-off (and thread) of its own."""
    if shared is not None:
        return shared.lane(name, deliver, log)
    return Lane(Handoff(name, log), name, deliver, log, owned=True)

"""Many vehicles on one event loop (a fleet's process): one selector over every vehicle's links, one timed wait
for the earliest moment any of them needs Python, and each vehicle flown, when the host looks at it, up to the tick
the wall clock has reached.

A vehicle is looked at when a frame comes for it and when its next tick that needs Python falls due (a stream, a
publish, a scheduled task: Sitl.next_look); the quiet ticks before that one are flown then, as compiled spans, so
an idle vehicle costs the host a few calls a simulated second instead of one a tick. Its chores ride on the first
look after they fall due. What each
vehicle flies is what `uvsitl run` flies, tick for tick: the same Sitl, its own pacer, its own files and links.
A vehicle whose loop fails is logged with its cause, saved and closed, and reported to on_exit; the others fly on.
Between looks the host sleeps; with busy_wait it spins through the gaps between one look and the next that are
shorter than its selector's resolution, as a dense fleet's are (100 vehicles at 20 Hz: a look every 0.5 ms): an
idle virtual CPU may wake milliseconds late, every look due meanwhile a deadline miss, and a CPU that spins is not
idle. A sparse fleet's longer waits are slept, their ends too, so it spins only while it is dense; then it costs
the core the loop runs on, which the process's other threads (Zenoh's) and the machine's other work do not get.
Log lines written while the host works on a vehicle carry its key (uvsitl.fleet.log_tag), so a fleet's stderr
says whose they are.
"""

from __future__ import annotations

import gc
import heapq
import itertools
import logging
import math
import selectors
import socket
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from uvsitl.fleet.log_tag import VEHICLE
from uvsitl.sitl.vehicle import UNPACED_CLOCK_TICKS, Sitl

log = logging.getLogger("uvsitl.sitl")

EPOLL_RESOLUTION_S = 1e-3    # the selector's timeout is in whole ms (rounded up): the rest of a wait is slept
MAX_WAIT_S = 2.5e-3          # the longest the host waits at once: on a busy machine a process that sleeps 0.1 s
                             # is woken ~1 ms late (median; 0.1 ms waking every 2.5 ms, as `uvsitl run` does), a
                             # deadline miss for every tick of the span it flies then; a wake-up costs ~30 us
LOOK_PASSES = 64             # passes (spans or Python ticks) one fly call runs before the host checks the target
LOOK_CALLS = 4               # fly calls one look makes at most: a vehicle far behind catches up turn by turn
CHORES_SLACK_S = 0.25        # wall s the chores (every sitl.params_save_interval_s) may wait for a look that flies
                             # a tick, instead of a look of their own
ENDED_SLACK_S = 3e-3         # wall s to the next look that a vehicle ended by itself waits for before it is saved
                             # (~2 ms), so the vehicles still flying are not late for it
ENDED_WAIT_MAX_S = 1.0       # wall s it waits for such a gap at most
START_LEAD_S = 0.3e-3        # wall s a vehicle that run() begins with adds to the time before the first clock falls
                             # due: starting one takes ~0.08 ms, and a clock due before the last is started has its
                             # first looks late
WARM_UP_S = 1.0              # wall s after the last start of the vehicles a run began with: what their first looks
                             # made is frozen out of the collector's scans then (its collection took ~9 ms of a look)
GRID_PERIODS_SIM_S = (0.05, 0.1)  # simulated s: the periods of the ticks that need Python (20 Hz publishing, 10 Hz
                                  # streams and scheduled tasks), each a whole multiple of the one before


def phase_offset_sim_s(i: int, count: int) -> float:
    """Where vehicle i of count started together starts its clock (simulated s after the first): evenly spread
    within the finest period of GRID_PERIODS_SIM_S, and within each coarser one by i's digits in the mixed radix of
    the periods' ratios, so the vehicles' looks on each grid come one after another, not all at once."""
    offset, place = i / count * GRID_PERIODS_SIM_S[0], i
    for period, coarser in itertools.pairwise(GRID_PERIODS_SIM_S):
        slots = round(coarser / period)
        offset, place = offset + place % slots * period, place // slots
    return offset


@dataclass
class _Hosted:
    key: int
    sitl: Sitl
    fds: tuple[int, ...]
    next_chores_s: float
    seq: int = -1                          # the heap entry that stands for this vehicle (older ones are stale)
    look_s: float = field(default=-math.inf)  # when the host should look next (monotonic s): what lateness is
                                              # measured from (Pacer.record's since_s); a look behind keeps it
    look_k: int | None = None              # the tick that look is for (None: as far as the wall clock has reached)


class Host:
    """The vehicles of one process, each under an integer key. on_exit(key, sitl, code) hears of a vehicle that
    ended by itself (--duration: 0, a loop fault: 1), after it was saved and closed. busy_wait: a gap between looks
    shorter than EPOLL_RESOLUTION_S is spun through, the links polled, not slept (the module docstring says why)."""

    def __init__(self, on_exit: Callable[[int, Sitl, int], None], clock: Callable[[], float] = time.monotonic,
                 busy_wait: bool = False) -> None:
        self.on_exit = on_exit
        self.clock = clock
        self.busy_wait = busy_wait
        self.stop_requested = False
        self._selector = selectors.DefaultSelector()
        self._vehicles: dict[int, _Hosted] = {}
        self._heap: list[tuple[float, int, int]] = []  # (look_s, seq, key)
        self._seq = 0
        self._running = False
        self._freeze_s = math.inf  # when the vehicles run() started have warmed up (WARM_UP_S; monotonic s)
        self._ended: deque[tuple[_Hosted, int, float]] = deque()  # ended by themselves, to save: (hosted, code,
                                                                  # when it ended, monotonic s)
        self._wake_rx, self._wake_tx = socket.socketpair()
        for sock in (self._wake_rx, self._wake_tx):
            sock.setblocking(False)
        self._selector.register(self._wake_rx, selectors.EVENT_READ, self._drain_wake)

    def __len__(self) -> int:
        return len(self._vehicles) + len(self._ended)

    def __contains__(self, key: int) -> bool:
        return key in self._vehicles or any(hosted.key == key for hosted, _, _ in self._ended)

    def wake_fd(self) -> int:
        """A file descriptor whose write wakes the loop (signal.set_wakeup_fd's, so a signal is seen at once)."""
        return self._wake_tx.fileno()

    def request_stop(self, *_: object) -> None:
        """Ask run() to return (safe from a signal handler; the wake-up fd makes it return at once)."""
        self.stop_requested = True

    def watch(self, fileobj: object, on_readable: Callable[[], None]) -> None:
        """Call on_readable() whenever fileobj (a control channel) has something to read."""
        self._selector.register(fileobj, selectors.EVENT_READ, on_readable)

    def unwatch(self, fileobj: object) -> None:
        self._selector.unregister(fileobj)

    def add(self, key: int, sitl: Sitl) -> None:
        """Fly sitl (built hosted) under key: its clock starts now, or, before run(), when run() starts (a fleet
        built vehicle by vehicle starts together)."""
        hosted = _Hosted(key, sitl, sitl.links.wake_fds(), math.inf)
        for fd in hosted.fds:
            self._selector.register(fd, selectors.EVENT_READ, key)
        self._vehicles[key] = hosted
        if self._running:
            self._start(hosted)

    def _start(self, hosted: _Hosted, start_s: float | None = None) -> None:
        """Start the vehicle's clock at start_s (monotonic s; None: now); its first look then."""
        start_s = self.clock() if start_s is None else start_s
        token = VEHICLE.set(hosted.key)
        try:
            hosted.sitl.start(start_s)
        finally:
            VEHICLE.reset(token)
        hosted.next_chores_s = start_s + hosted.sitl.chores_interval_s
        self._schedule(hosted, start_s)

    def remove(self, key: int) -> int:
        """Stop vehicle key as `uvsitl run` would stop (remove_all of it alone); its exit code."""
        return self.remove_all([key])[key]

    def remove_all(self, keys: list[int]) -> dict[int, int]:
        """Stop the vehicles keys where `uvsitl run` would stop, each flown through the tick due now before any is
        saved (~2 ms a vehicle, which the ones still to fly would otherwise fly late through). Their exit codes: 0,
        or 1 when the last ticks or the saving fault (logged with the cause; the other vehicles are saved still)."""
        return self._save(self._fly_last_all(keys))

    def _fly_last_all(self, keys: list[int]) -> dict[int, tuple[_Hosted, int]]:
        """Each vehicle of keys out of the loop and flown through the tick due now (one that ended by itself and
        waits to be saved: as it is), with its exit code so far."""
        stopping: dict[int, tuple[_Hosted, int]] = {}
        for key in keys:
            if key in self._vehicles:
                hosted = self._vehicles.pop(key)
                self._release(hosted)
                stopping[key] = hosted, self._guarded(hosted, self._fly_last, hosted.look_s)
                continue
            entry = next((e for e in self._ended if e[0].key == key), None)
            if entry is None:
                raise KeyError(key)
            self._ended.remove(entry)
            stopping[key] = entry[:2]
        return stopping

    def _save(self, stopping: dict[int, tuple[_Hosted, int]]) -> dict[int, int]:
        """Each stopping vehicle saved and closed; the exit codes, 1 where the saving faults."""
        return {key: max(code, self._guarded(hosted, lambda sitl: sitl.finish()))
                for key, (hosted, code) in stopping.items()}

    @staticmethod
    def _guarded(hosted: _Hosted, step: Callable[..., object], *args: object) -> int:
        """step(the vehicle's Sitl, *args) under its log tag: 0, or 1 when it raises (logged with the cause)."""
        sitl, token = hosted.sitl, VEHICLE.set(hosted.key)
        try:
            step(sitl, *args)
            return 0
        except Exception as exc:  # noqa: BLE001 - one vehicle's fault must not keep the others from being saved
            sitl.log_fault(exc)
            return 1
        finally:
            VEHICLE.reset(token)

    def _fly_last(self, sitl: Sitl, since_s: float) -> None:
        """A stopping vehicle's last flight, through the tick due now (unpaced, it stops where it is, as alone)."""
        if sitl.pacer is None:
            return
        due = sitl.due_k()
        if due is not None:
            self._fly_due(sitl, due, since_s)
        sitl.pacer.stop()

    def close(self) -> dict[int, int]:
        """Stop every vehicle: those still flying flown through the tick due now, then those that ended by
        themselves saved and reported, then the others saved; then the selector released. The exit codes of those
        that were still flying."""
        stopping = self._fly_last_all(list(self._vehicles))
        try:
            self._save_ended(everyone=True)
        finally:
            codes = self._save(stopping)
            self._selector.close()
            self._wake_rx.close()
            self._wake_tx.close()
        return codes

    def run(self) -> None:
        """Fly every vehicle until request_stop(): wait for the earliest look or a readable link, look."""
        gc.collect()
        gc.freeze()  # the setup's objects (pymavlink's dialect above all) leave the collector's scans
        self._running = True
        waiting = list(self._vehicles.values())
        speedups = [hosted.sitl.options.speedup for hosted in waiting]
        base_s = self.clock() + START_LEAD_S * len(waiting)  # one base, so the phases stay as phase_offset_sim_s's
        starts_s = [None if x is None else base_s + phase_offset_sim_s(i, len(waiting)) / x
                    for i, x in enumerate(speedups)]
        for hosted, start_s in zip(waiting, starts_s):
            self._start(hosted, start_s)
        self._freeze_s = max((t for t in starts_s if t is not None), default=self.clock()) + WARM_UP_S
        heap, select, clock = self._heap, self._selector.select, self.clock
        between_looks = True  # no timed select since the last look: a short wait now is a gap between looks
        while not self.stop_requested:
            now = clock()  # the looks due by now, then the links: a look scheduled meanwhile waits its turn
            while heap and heap[0][0] <= now and not self.stop_requested:
                _, seq, key = heapq.heappop(heap)
                hosted = self._vehicles.get(key)
                if hosted is not None and hosted.seq == seq:
                    self._look(hosted, hosted.look_s, readable=False)
                    between_looks = True
            self._save_ended()  # a report may stop the fleet
            if self.stop_requested:
                return
            now = clock()
            if now >= self._freeze_s:
                gc.freeze()
                self._freeze_s = math.inf
            wait_s = min(heap[0][0] - now, MAX_WAIT_S) if heap else None
            if wait_s is not None and wait_s < EPOLL_RESOLUTION_S:
                ready = select(0)
                if not ready and wait_s > 0:
                    if self.busy_wait and between_looks:
                        ready = self._spin(wait_s)
                    else:
                        time.sleep(wait_s)  # nothing is read meanwhile: the next turn's select is
            else:  # whole ms, less half of one: the selector rounds up, so it never wakes late
                ready = select(None if wait_s is None else (math.floor(wait_s * 1e3) - 0.5) * 1e-3)
                between_looks = False
            if ready:
                woke = clock()
                for selector_key, _ in ready:
                    target = selector_key.data
                    if callable(target):
                        target()
                    else:
                        hosted = self._vehicles.get(target)
                        if hosted is not None:
                            self._look(hosted, min(woke, hosted.look_s), readable=True)
                            between_looks = True

    def _spin(self, wait_s: float) -> list[tuple[selectors.SelectorKey, int]]:
        """Let wait_s (s) pass on the clock polling the links (busy_wait): what became readable meanwhile, as soon as
        it did. The selector at timeout 0 lets go of the interpreter's lock for each poll, not of the CPU: a
        links' thread waiting for the lock may take it then, though not as surely as from a sleep."""
        until_s, select = self.clock() + wait_s, self._selector.select
        while self.clock() < until_s:
            ready = select(0)
            if ready:
                return ready
        return []

    def _look(self, hosted: _Hosted, since_s: float, readable: bool) -> None:
        """Fly the vehicle through the tick this look is for (a frame came: up to the tick due now, where
        `uvsitl run` would take it in; the quiet ticks after that one wait for the next look, as they have nothing
        to send), serve its links (when a frame came, or some wait from the last poll, or unpaced: its held frames
        go out a link period apart), its chores when due, and schedule its next look; a fault ends it (logged,
        saved, reported)."""
        sitl, token = hosted.sitl, VEHICLE.set(hosted.key)
        try:
            due, ahead = sitl.due_k(), None
            if readable or due is None or hosted.look_k is None:
                alive, behind = self._fly_due(sitl, due, since_s), due is not None and sitl.k <= due
            else:
                alive, behind, ahead = self._fly_looks(sitl, hosted.look_k, due, since_s)
            if not alive:
                self._end(hosted, 0)
                return
            if readable or due is None or sitl.links.pending():
                sitl.serve()
                ahead = None  # what it handled may change the next look
            now = self.clock()
            if now >= hosted.next_chores_s:
                sitl.housekeeping()
                hosted.next_chores_s = now + sitl.chores_interval_s
            if behind:  # the rest after the others' turn, as late as it is, up to the tick due then
                self._schedule(hosted, since_s)
            else:
                look_s, look_k = ahead or sitl.next_look()
                chores_s = hosted.next_chores_s + CHORES_SLACK_S
                self._schedule(hosted, *((look_s, look_k) if look_s <= chores_s else (chores_s, None)))
        except Exception as exc:  # noqa: BLE001 - one vehicle's fault must not stop the others
            sitl.log_fault(exc)
            self._end(hosted, 1)
        finally:
            VEHICLE.reset(token)

    @staticmethod
    def _fly_due(sitl: Sitl, due: int | None, since_s: float) -> bool:
        """One look's flying: paced, through tick due in at most LOOK_CALLS fly calls (a vehicle far behind, one
        that cannot hold its speedup, stays behind: the rest at its next look); unpaced (due None), a batch of
        ticks. False once past --duration."""
        if due is None:
            return sitl.fly(None, UNPACED_CLOCK_TICKS)
        alive, calls = True, 0
        while alive and sitl.k <= due and calls < LOOK_CALLS:
            alive = sitl.fly(due, LOOK_PASSES, since_s)
            calls += 1
        return alive

    @staticmethod
    def _fly_looks(sitl: Sitl, look_k: int, due: int,
                   since_s: float) -> tuple[bool, bool, tuple[float, int | None] | None]:
        """A look for tick look_k: through it, and, the wall clock past the next tick that needs Python too (a look
        late, a vehicle behind), through that one, at most LOOK_CALLS such ticks (the quiet ticks after the last
        wait for the next look: they have nothing to send). (False once past --duration, whether still behind,
        the next look when it was asked for: Sitl.next_look's.)"""
        for _ in range(LOOK_CALLS):
            last = min(due, look_k)
            if not sitl.fly(last, LOOK_PASSES, since_s):
                return False, False, None
            if sitl.k <= last:
                return True, True, None
            if sitl.k > due:
                return True, False, None
            ahead = sitl.next_look()
            if ahead[1] is None or ahead[1] > due:
                return True, False, ahead
            look_k = ahead[1]
        return True, True, None

    def _schedule(self, hosted: _Hosted, look_s: float, look_k: int | None = None) -> None:
        """The vehicle's next look at look_s, for tick look_k (None: up to the tick due then); one already due
        (unpaced, frames waiting, behind) after the others' turn: in the heap at now, not before."""
        self._seq += 1
        hosted.seq, hosted.look_s, hosted.look_k = self._seq, look_s, look_k
        heapq.heappush(self._heap, (max(look_s, self.clock()), self._seq, hosted.key))

    def _end(self, hosted: _Hosted, code: int) -> None:
        """A vehicle that ended by itself: out of the loop, to be saved, closed and reported (_save_ended)."""
        del self._vehicles[hosted.key]
        self._release(hosted)
        if hosted.sitl.pacer is not None:
            hosted.sitl.pacer.stop()
        self._ended.append((hosted, code, self.clock()))

    def _save_ended(self, everyone: bool = False) -> None:
        """Save, close and report (on_exit) the vehicles that ended by themselves, oldest first, each once the next
        look is ENDED_SLACK_S away or it has waited ENDED_WAIT_MAX_S (everyone: all now). A fleet whose vehicles end
        at their --duration together saves them as the others' looks leave room, not ~2 ms apiece in their way."""
        while self._ended:
            hosted, code, ended_s = self._ended[0]
            now = self.clock()
            room = not self._heap or self._heap[0][0] - now >= ENDED_SLACK_S
            if not (everyone or room or now - ended_s >= ENDED_WAIT_MAX_S):
                return
            self._ended.popleft()
            code = self._save({hosted.key: (hosted, code)})[hosted.key]
            token = VEHICLE.set(hosted.key)
            try:
                self.on_exit(hosted.key, hosted.sitl, code)
            except Exception:  # noqa: BLE001 - a report that fails (its stdout closed) must not stop the others'
                log.exception("reporting the vehicle's exit (code %d) failed", code)
            finally:
                VEHICLE.reset(token)

    def _release(self, hosted: _Hosted) -> None:
        for fd in hosted.fds:
            self._selector.unregister(fd)

    def _drain_wake(self) -> None:
        try:
            self._wake_rx.recv(4096)
        except BlockingIOError:
            pass

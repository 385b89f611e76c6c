"""Unpaced, the ticks that need no Python flown as one compiled call (uvsitl.sitl.fast_loop), and taken back.

The autopilot's quiet_window says how far its ticks are arithmetic only; fast_loop flies them with the plant and
the sensors between, and Autopilot.absorb_span runs the scheduled tasks (the failsafe checks) on the checkpoints
their ticks left. Should a task act at one, the run resumes from that checkpoint: the ticks after it are void.
"""

from __future__ import annotations

import numpy as np

from firmware_sim.autopilot import Autopilot
from firmware_sim.flight.spans import QuietWindow
from uvsitl.sitl import fast_loop
from uvsitl.world.faults import FaultInjector
from uvsitl.world.sensors import DepthSensor
from uvsitl.world.timeline import US_PER_S, first_tick_s, tick_time_us

QUIET_MAX_TICKS = 1000        # ticks one compiled call runs at most (well within a link period of wall time)
QUIET_CHECKPOINTS = 32        # ticks with scheduled tasks due that one compiled call runs at most
QUIET_RETRY_TICKS = 16        # ticks run one by one after a compiled call refused its first (an SMC at a bound)
NO_END_US = 2**62             # the last tick time of a run without --duration


class QuietSpans:
    """Flies an autopilot's quiet ticks over the plant (row plant_row, state plant_state, stepped at physics_hz)
    and its sensor, ticking at autopilot_hz. Only with no SIM_* fault (faults.fault_free): a fault's effects are
    Python's."""

    def __init__(self, autopilot: Autopilot, faults: FaultInjector, sensor: DepthSensor, plant_row: np.ndarray,
                 plant_state: np.ndarray, autopilot_hz: int, physics_hz: int) -> None:
        self.autopilot, self.faults, self.sensor = autopilot, faults, sensor
        self.plant_row, self.plant_state = plant_row, plant_state
        self.autopilot_hz, self.physics_hz = autopilot_hz, physics_hz
        self.retry_k = 0  # the tick before which no span is tried again (after one refused its first tick)
        self._ahead: tuple[int, bool, QuietWindow | None] | None = None  # quiet_until_s's (tick, streaming, window)
        self._checkpoints = np.empty((QUIET_CHECKPOINTS, fast_loop.CHECKPOINT.size))

    def fly(self, k: int, done_steps: int, z: float, v: float, a: float, end_us: int | None,
            until_s: float) -> tuple[int, int, float, float, float]:
        """Ticks k, k + 1, ... in one compiled call while they need no Python, before until_s (s) and end_us (us);
        (ticks run, physics steps done, z m, v m/s, z'' m/s^2) after them, (0, ...) unchanged when none ran."""
        autopilot, ap_hz = self.autopilot, self.autopilot_hz
        now_us = tick_time_us(k, ap_hz)
        ahead, self._ahead = self._ahead, None
        if now_us / US_PER_S >= until_s or end_us is not None and now_us > end_us:
            return 0, done_steps, z, v, a  # tick k is where the span would end: no window asked, no refusal
        if ahead is not None and ahead[0] == k and ahead[1] == autopilot.streaming:
            window = ahead[2]
        else:
            window = autopilot.quiet_window(now_us / US_PER_S) if self.faults.fault_free else None
        if window is None:
            return 0, done_steps, z, v, a  # tick k needs Python: no refusal
        checkpoints = self._checkpoints
        ticks = fast_loop.Ticks(first=k, max_ticks=QUIET_MAX_TICKS, until_s=until_s,
                                last_us=NO_END_US if end_us is None else end_us, ap_hz=ap_hz, phys_hz=self.physics_hz)
        ran, (done_steps, z, v, a), kept = fast_loop.fly_window(window, ticks, fast_loop.Motion(done_steps, z, v, a),
                                                                self.plant_row, self.plant_state, self.sensor,
                                                                checkpoints)
        if not ran:
            self.retry_k = k + QUIET_RETRY_TICKS
            return 0, done_steps, z, v, a
        acted = autopilot.absorb_span(window, lambda time_s: first_tick_s(time_s, ap_hz),
                                      fast_loop.span_rows(checkpoints, kept))
        if acted is not None:
            ran, done_steps, z, v, a = self._resume(k, checkpoints[acted])
        self.faults.hold_after_span(tick_time_us(k + ran - 1, ap_hz) / US_PER_S, z, v, a)
        return ran, done_steps, z, v, a

    def quiet_until_s(self, k: int) -> float:
        """Until when (s) the ticks from k on need no Python: tick k's own time when it does, else the end of the
        autopilot's quiet window or its scheduled tasks' next run, whichever is first (where a host looks again).
        The window is kept for a fly from tick k that comes before anything else changes the firmware (forget)."""
        t = tick_time_us(k, self.autopilot_hz) / US_PER_S
        window = self.autopilot.quiet_window(t) if self.faults.fault_free and k >= self.retry_k else None
        self._ahead = (k, self.autopilot.streaming, window)
        return t if window is None else min(window.until_s, self.autopilot.scheduler.next_due_s)

    def forget(self) -> None:
        """The firmware is about to change other than by flying (a frame handled): the window kept is void."""
        self._ahead = None

    def _resume(self, k: int, row: np.ndarray) -> tuple[int, int, float, float, float]:
        """The span cut at the checkpoint row where the scheduled tasks acted (from tick k): the plant, the sensor's
        held sample and the steps as they were there; (ticks run, physics steps done, z, v, a)."""
        there: fast_loop.Checkpoint = fast_loop.CHECKPOINT.unpack(row)
        self.sensor.held = there.held
        self.plant_state[:] = there.plant_state
        return (there.tick - k + 1, *there.motion)

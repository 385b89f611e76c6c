"""The firmware's task table, in the shape of ArduSub's scheduler (Sub::scheduler_tasks, ArduSub.cpp).

ArduSub runs its fast loop every 400 Hz tick (sensors, EKF, flight mode, motor output) and the rest of
the table at fixed rates. Here the fast loop is Autopilot.tick's fixed sequence; SLOW_TASKS are run
by Scheduler at their rates on simulated time, so a shell that wants to run many fast-loop ticks at once
(the SITL between two events) knows from next_due_s when the Python tasks must run again, and from
deadlines and due_after_s when they would run after that.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

FAST_LOOP_HZ = 400.0  # ArduSub's main loop rate (SCHED_LOOP_RATE)
_GRID_SLACK = 1e-9  # periods: a tick at 0.3 s is on the 0.1 s grid although 0.3 / 0.1 = 2.9999999999999996
                    # and 3 * 0.1 = 0.30000000000000004


@dataclass(frozen=True)
class Task:
    """One row of the table: the Autopilot method it calls, its rate (Hz) and the ArduSub function it mirrors."""

    method: str
    rate_hz: float
    mirrors: str


# The fast loop, every tick in this order; each method takes the tick's SensorReading. The scheduled tasks
# run second, after the sensors are read and before the flight mode, so what they decide (a failsafe's
# mode change) is flown in the same tick.
FAST_LOOP: tuple[Task, ...] = (
    Task("_read_sensors", FAST_LOOP_HZ, "Sub::read_AHRS + read_inertia + read_barometer (depth, climb rate), "
                                        "AP_BattMonitor::read (the current drawn since the last tick)"),
    Task("_run_scheduled", FAST_LOOP_HZ, "AP_Scheduler::run: the SLOW_TASKS that are due"),
    Task("_update_flight_mode", FAST_LOOP_HZ, "Sub::update_flight_mode: the mode's run() (mode_*.cpp)"),
    Task("_motors_output", FAST_LOOP_HZ, "Sub::motors_output: the thrust command"),
    Task("_update_send", FAST_LOOP_HZ, "GCS::update_send: the streams and mission protocol messages due"),
)
SLOW_TASKS: tuple[Task, ...] = (
    Task("_failsafe_checks", 10.0, "Sub::fifty_hz_loop + three_hz_loop failsafe_*_check, "
                                   "update_batt_compass (handle_battery_failsafe)"),
    Task("_one_hz_loop", 1.0, "Sub::one_hz_loop: the pre-arm checks AP_Notify and SYS_STATUS report"),
)


def due_after_s(now_s: float, period_s: float) -> float:
    """When a task of period_s (s) that ran at now_s (s) is next due: the following multiple of its period, so
    no rounding accumulates; one late by several periods is next due at the multiple after now_s. Plain
    floats: Scheduler runs it as Python, a compiled span of ticks (uvsitl.sitl.fast_loop) compiled."""
    return (math.floor(now_s / period_s + _GRID_SLACK) + 1 - _GRID_SLACK) * period_s


class Scheduler:
    """Calls each task's function when due on simulated time (AP_Scheduler without time budgets: a simulated
    tick never overruns). Task i is due at the multiples of its period, so no rounding accumulates; one
    late by several periods runs once and is next due at the following multiple."""

    def __init__(self, tasks: Sequence[Task], functions: Sequence[Callable[[float], None]]) -> None:
        self._periods = [1.0 / task.rate_hz for task in tasks]
        self._functions = list(functions)
        self._next = [0.0] * len(tasks)
        self.next_due_s = 0.0

    def run_due(self, now_s: float) -> None:
        """Run the tasks due at now_s (s), in table order (an idle tick costs one comparison)."""
        if now_s < self.next_due_s:
            return
        nxt = self._next
        for i, due in enumerate(nxt):
            if now_s >= due:
                nxt[i] = due_after_s(now_s, self._periods[i])
                self._functions[i](now_s)
        self.next_due_s = min(nxt)

    def deadlines(self) -> tuple[list[float], list[float]]:
        """(when each task is next due, its period), in table order (s)."""
        return list(self._next), list(self._periods)

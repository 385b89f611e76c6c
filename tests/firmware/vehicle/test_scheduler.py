"""The firmware's task table (ArduSub's scheduler shape): every task exists, runs at its rate on simulated time."""

import pytest

from firmware_sim.autopilot import Autopilot
from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.vehicle.scheduler import FAST_LOOP, FAST_LOOP_HZ, SLOW_TASKS, Scheduler, Task


def test_every_task_of_the_table_is_an_autopilot_method_and_says_what_it_mirrors():
    ap = Autopilot(FirmwareConfig())
    for task in FAST_LOOP + SLOW_TASKS:
        assert callable(getattr(ap, task.method)) and "::" in task.mirrors, task
        assert 0 < task.rate_hz <= FAST_LOOP_HZ


def test_tasks_run_at_their_rates_in_table_order_and_a_late_one_keeps_its_rate_from_then():
    calls: list[tuple[str, float]] = []
    tasks = (Task("ten", 10.0, "A::ten"), Task("one", 1.0, "A::one"))
    sched = Scheduler(tasks, [lambda t, n=t.method: calls.append((n, t)) for t in tasks])
    for k in range(801):  # 2 s of 400 Hz ticks
        sched.run_due(k / FAST_LOOP_HZ)
    assert calls[:2] == [("ten", 0.0), ("one", 0.0)]
    assert sum(1 for n, _ in calls if n == "ten") == 21 and sum(1 for n, _ in calls if n == "one") == 3
    tens = [t for n, t in calls if n == "ten"]
    assert all(b - a == pytest.approx(0.1, abs=1.0 / FAST_LOOP_HZ) for a, b in zip(tens, tens[1:]))
    calls.clear()
    sched.run_due(10.0)  # 8 s without a tick: each runs once, then 0.1 s / 1 s on from 10 s
    sched.run_due(10.05)
    sched.run_due(10.1)
    assert calls == [("ten", 10.0), ("one", 10.0), ("ten", 10.1)]
    assert sched.next_due_s == pytest.approx(10.2)

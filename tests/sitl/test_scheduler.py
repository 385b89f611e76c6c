"""The fixed-rate timeline, the wall-clock pacer, and the loop's float plant against uvsitl.world.plant."""

import math

import numpy as np
import pytest

from uvsitl.world.plant import PlantParams, integrate, rk4_step
from uvsitl.sitl.pacing import LatenessStats, Pacer
from uvsitl.world.timeline import steps_until, tick_time_us


def test_rates_that_do_not_divide_share_one_timeline_without_drift():
    hour_ticks = 400 * 3600
    assert tick_time_us(hour_ticks, 400) == 3600 * 1_000_000
    assert steps_until(tick_time_us(hour_ticks, 400), 1000) == 1000 * 3600
    gaps = {steps_until(tick_time_us(k + 1, 400), 1000) - steps_until(tick_time_us(k, 400), 1000)
            for k in range(4000)}
    assert gaps == {2, 3}


def test_a_rate_that_does_not_divide_a_microsecond_keeps_its_average():
    times = [tick_time_us(k, 3000) for k in range(3001)]
    assert times[-1] == 1_000_000
    assert set(np.diff(times)) == {333, 334}
    assert steps_until(1_000_000, 3000) == 3000


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_pacer_waits_until_the_absolute_deadline():
    clock = FakeClock()
    pacer = Pacer(10.0, clock=clock)
    waits = []

    def wait(timeout):
        waits.append(timeout)
        clock.t += timeout

    pacer.wait_until(1_000_000, wait)  # 1 s simulated at 10x: due 0.1 s after start
    assert clock.t == pytest.approx(100.1)
    assert all(w <= 0.05 + 1e-12 for w in waits)
    assert pacer.record(1_000_000) is None
    assert pacer.stats.misses == 0


def test_pacer_reports_a_shortfall_and_re_anchors_instead_of_bursting():
    clock = FakeClock()
    pacer = Pacer(100.0, max_lag_s=0.2, report_interval_s=1.0, clock=clock)
    clock.t += 2.0  # two wall seconds for 10 simulated seconds: 5x, far behind 100x
    report = pacer.record(10_000_000)
    assert report is not None and report.promised == 100.0 and report.achieved == pytest.approx(5.0)
    assert pacer.slips == 1
    assert pacer.stats.misses == 1
    assert pacer.deadline(10_000_000) == pytest.approx(clock.t)
    assert pacer.record(10_000_000) is None  # within the new window, nothing more to report
    clock.t += 1.5
    report = pacer.record(10_000_000 + 10_000)
    assert report is not None and report.promised == 100.0 and report.achieved < 1.0


def test_the_real_time_factor_stops_when_the_vehicle_stops_flying():
    clock = FakeClock()
    pacer = Pacer(10.0, clock=clock)
    clock.t += 1.0
    pacer.stop()
    clock.t += 1.0  # its saving waits a second: not flight
    pacer.stop()  # a second stop keeps the first
    assert pacer.real_time_factor(10_000_000) == pytest.approx(10.0)


def test_pacer_flat_out_never_waits():
    pacer = Pacer(None)
    pacer.wait_until(10**12, lambda t: pytest.fail("waited"))
    assert pacer.record(10**12) is None


def test_lateness_percentiles_from_the_histogram():
    stats = LatenessStats()
    for i in range(100):
        stats.add(i * 1e-5, i * 1e-5 > 5e-4)
    assert stats.count == 100 and stats.misses == 49
    assert stats.percentile_s(50) == pytest.approx(5e-4, abs=1e-5)
    assert stats.percentile_s(100) == pytest.approx(99e-5)


@pytest.mark.parametrize("kw", [{}, {"a": 0.75, "disturbance_n": 5.0}, {"current_n": -2.0}])
def test_integrate_is_rk4_steps_below_the_surface(kw):
    plant = PlantParams(**kw)
    p, x = plant.row, plant.start_state()
    t, z, v = 0.0, 3.0, 0.1
    zs, vs = z, v
    for step in range(2000):
        thrust = 46.0 if step < 1000 else -20.0
        z, v = rk4_step(t, z, v, thrust, 1e-3, p)
        zs, vs, _ = integrate(t, zs, vs, thrust, 1e-3, 1, p, x)
        t += 1e-3
    assert zs == pytest.approx(float(z), rel=1e-12) and vs == pytest.approx(float(v), rel=1e-12, abs=1e-12)


def test_several_steps_at_once_equal_single_steps():
    plant = PlantParams(a=0.2, disturbance_n=5.0)
    p, x = plant.row, plant.start_state()
    z1, v1, _ = integrate(1.0, 2.0, 0.5, 30.0, 1e-3, 3, p, x)
    z, v = 2.0, 0.5
    for i in range(3):
        z, v, _ = integrate(1.0 + i * 1e-3, z, v, 30.0, 1e-3, 1, p, x)
    assert (z1, v1) == pytest.approx((z, v), rel=1e-12)


def test_a_floating_vehicle_stops_at_the_surface():
    p, x = PlantParams().row, PlantParams().start_state()
    z, v, acc = integrate(0.0, 0.05, 0.0, 0.0, 1e-3, 5000, p, x)
    assert z == 0.0 and v == 0.0 and acc == 0.0
    z, v, acc = integrate(0.0, 0.0, 0.0, 46.0, 1e-3, 10, p, x)
    assert z > 0.0 and v > 0.0 and acc > 0.0 and math.isfinite(z)

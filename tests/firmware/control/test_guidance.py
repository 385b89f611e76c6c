"""Guidance alone: the reference matches Trajectory.sample, replanning starts on the reference, arrival once."""

import math

import numpy as np
import pytest

from firmware_sim.control.guidance import Guidance
from firmware_sim.model import PlannerConfig, ThrustConfig, VehicleModel

V, T, P = VehicleModel(), ThrustConfig(), PlannerConfig()


def test_the_per_tick_reference_is_the_trajectory_sampled_at_the_same_times():
    g = Guidance()
    traj = g.replan(12.0, 0.0, 0.0, 0.0, V, T, P)
    times = np.arange(0.0, traj.t_end + 2.0, 1.0 / 400.0)
    walked = np.array([g.tick_reference(t) for t in times])
    z, v, a = traj.sample(times)
    assert np.allclose(walked[:, 0], z, atol=1e-12) and np.allclose(walked[:, 1], v, atol=1e-12)
    assert np.allclose(walked[:, 2], a, atol=1e-12)


@pytest.mark.parametrize("rate_hz", [400, 300, 1000])
def test_the_tick_reference_is_the_trajectory_sampled_at_each_tick(rate_hz):
    """Tick times as the SITL makes them (whole microseconds): regular at 400 Hz, uneven at 300 Hz; exactly
    the compiled sample a span of the SITL takes (uvsitl.sitl.fast_loop)."""
    g = Guidance()
    traj = g.replan(12.0, 0.0, 0.0, 0.0, V, T, P)
    times = [(k * 1_000_000 // rate_hz) / 1e6 for k in range(int((traj.t_end + 1.0) * rate_hz))]
    ticked = np.array([g.tick_reference(t) for t in times])
    z, v, a = traj.sample(np.array(times))
    assert np.array_equal(ticked[:, 0], z) and np.array_equal(ticked[:, 1], v) and np.array_equal(ticked[:, 2], a)


def test_a_replan_between_ticks_takes_the_reference_at_that_time():
    g = Guidance()
    g.replan(12.0, 0.0, 0.0, 0.0, V, T, P)
    for k in range(1200):
        g.tick_reference(k / 400.0)
    first = g.plan
    traj = g.replan(5.0, 1199.5 / 400.0, 0.0, 0.0, V, T, P)
    assert traj.segments[0].z_start == pytest.approx(float(first.sample(1199.5 / 400.0)[0]), abs=1e-12)
    assert g.tick_reference(3.0) == pytest.approx(tuple(float(x) for x in traj.sample(3.0)), abs=1e-12)


def test_a_replan_starts_from_the_reference_not_the_estimate():
    g = Guidance()
    g.replan(12.0, 0.0, 0.0, 0.0, V, T, P)
    z_d, v_d, _ = g.tick_reference(5.0)
    traj = g.replan(4.0, 5.0, z_est=z_d + 0.3, v_est=0.0, vehicle=V, thrust=T, planner=P)
    assert traj.segments[0].z_start == pytest.approx(z_d) and traj.segments[0].v_start == pytest.approx(v_d)
    assert g.tick_reference(5.0)[:2] == pytest.approx((z_d, v_d))
    g.clear()
    assert g.plan is None and math.isnan(g.target_depth_m)
    traj = g.replan(4.0, 6.0, z_est=2.5, v_est=0.1, vehicle=V, thrust=T, planner=P)
    assert traj.segments[0].z_start == 2.5 and traj.segments[0].v_start == 0.1


def test_arrival_is_reported_once_after_the_planned_time_within_tolerance():
    g = Guidance()
    traj = g.replan(2.0, 0.0, 0.0, 0.0, V, T, P)
    assert not g.check_arrival(traj.t_end - 0.01, 2.0, 0.1)
    assert not g.check_arrival(traj.t_end + 0.01, 1.5, 0.1)
    assert g.check_arrival(traj.t_end + 0.02, 1.95, 0.1) and g.arrived
    assert not g.check_arrival(traj.t_end + 0.03, 2.0, 0.1)


def test_a_moved_goal_keeps_an_arrival_made_and_a_new_goal_does_not():
    g = Guidance()
    traj = g.replan(2.0, 0.0, 0.0, 0.0, V, T, P)
    assert g.check_arrival(traj.t_end, 2.0, 0.05) and g.arrived
    g.replan(2.05, traj.t_end + 1.0, 2.0, 0.0, V, T, P, keep_arrival=True)   # SURFTRAK's seafloor moved
    assert g.arrived and g.target_depth_m == 2.05
    g.replan(3.0, traj.t_end + 2.0, 2.05, 0.0, V, T, P)
    assert not g.arrived

"""The planner reproduces the paper's Section V figures (docs/paper.md, Figures reproduced) within 0.5 %."""

import math

import pytest

from firmware_sim.control.energy import plan_energy_j
from firmware_sim.control.planner import plan


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


def test_plan_one_twelve_metres(config):
    traj = plan(0.0, 0.0, 12.0, config.vehicle(), config.thrust(), config.planner())
    assert traj.plan == "I"
    assert rel(traj.v_m, 0.877) < 0.005
    assert rel(traj.z_e_star, 5.88) < 0.005
    assert rel(traj.t1, 6.062) < 0.005
    assert rel(traj.t2, 13.04) < 0.005
    assert rel(traj.t_end, 19.1) < 0.005
    accel = traj.segments[0]
    assert rel(accel.z_end, 4.134) < 0.005
    assert rel(12.0 - traj.segments[2].z_start, 1.743) < 0.005


def test_plan_two_two_metres(config):
    traj = plan(0.0, 0.0, 2.0, config.vehicle(), config.thrust(), config.planner())
    assert traj.plan == "II"
    assert rel(traj.t1, 1.86) < 0.005
    assert rel(traj.t_end, 7.35) < 0.005
    assert rel(traj.v_max, 0.65) < 0.005


def test_accelerations_quoted_in_section_v(config):
    v = config.vehicle()
    traj = plan(0.0, 0.0, 12.0, v, config.thrust(), config.planner())
    _, _, a0 = traj.sample(0.0)
    assert a0 == pytest.approx((46.0 - 6.0) / 89.0)  # Eq. 11 at rest: F2 / A (erratum: not 0.517)
    _, _, a_coast = traj.sample(traj.t2 + 1e-12)
    assert a_coast == pytest.approx(-0.517, abs=5e-4)
    _, _, a_end = traj.sample(traj.t_end - 1e-9)
    assert a_end == pytest.approx(-6.0 / 89.0, abs=1e-6)


def test_faithful_cruise_steps_velocity_and_continuous_removes_it(config):
    from dataclasses import replace

    faithful = plan(0.0, 0.0, 12.0, config.vehicle(), config.thrust(), config.planner())
    _, v_before, _ = faithful.sample(faithful.t1 - 1e-9)
    _, v_after, _ = faithful.sample(faithful.t1 + 1e-9)
    assert v_after - v_before == pytest.approx((1 - 0.996) * faithful.v_m, rel=1e-3)
    smooth = plan(0.0, 0.0, 12.0, config.vehicle(), config.thrust(), replace(config.planner(), continuous=True))
    _, v_before, _ = smooth.sample(smooth.t1 - 1e-9)
    _, v_after, _ = smooth.sample(smooth.t1 + 1e-9)
    assert v_after == pytest.approx(v_before, abs=1e-7)
    assert smooth.t_end > faithful.t_end


def test_time_optimal_is_faster_and_costs_more(config):
    from dataclasses import replace

    eet = plan(0.0, 0.0, 12.0, config.vehicle(), config.thrust(), config.planner())
    fast = plan(0.0, 0.0, 12.0, config.vehicle(), config.thrust(), replace(config.planner(), kind="time-optimal"))
    assert [s.thrust_n for s in fast.segments[:2]] == [config.thrust().max_n, config.thrust().min_n]
    assert fast.t_end < eet.t_end
    assert plan_energy_j(fast, config.power()) > plan_energy_j(eet, config.power())
    z, v, _ = fast.sample(fast.t_end)
    assert (z, v) == (pytest.approx(12.0), pytest.approx(0.0, abs=1e-9))


def test_hold_force_is_net_buoyancy(config):
    traj = plan(0.0, 0.0, 12.0, config.vehicle(), config.thrust(), config.planner())
    assert traj.segments[-1].kind == "hold"
    assert traj.segments[-1].thrust_n == 6.0
    assert math.isinf(traj.segments[-1].t_end)


def test_replan_mid_cruise_at_the_critical_velocity(config):
    """A new goal during the paper's cruise starts exactly at v_m: the plan cruises on, then coasts."""
    first = plan(0.0, 0.0, 12.0, config.vehicle(), config.thrust(), config.planner())
    t = 0.5 * (first.t1 + first.t2)
    z, v, _ = first.sample(t)
    second = plan(z, v, 20.0, config.vehicle(), config.thrust(), config.planner(), t0=t)
    assert [s.kind for s in second.segments] == ["cruise", "decelerate", "hold"]
    assert second.sample(second.t_end)[0] == pytest.approx(20.0)
    shorter = plan(z, v, z + 1.0, config.vehicle(), config.thrust(), config.planner(), t0=t)
    assert shorter.segments[0].kind == "brake"
    assert shorter.sample(shorter.t_end)[0] == pytest.approx(z + 1.0)

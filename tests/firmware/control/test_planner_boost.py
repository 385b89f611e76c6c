"""The eet-boost planner: a descent boosts at U3, then flies the paper's EET; closed form, at rest at both ends."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.control.energy import plan_energy_j
from firmware_sim.control.planner import plan
from firmware_sim.errors import PlanError
from firmware_sim.model import PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.vehicle.params import ParamTable, param_specs
from uvsitl.config import ConfigError
from uvsitl.offline.min_energy import min_energy


def check_shape(traj, z0, v0, z_target, thrust, boost_n):
    """At (z0, v0) at the start, at rest at the target at arrival; z and v continuous at every join but the
    paper's own (1 - xi) v_m step into a cruise; thrust within bounds; a boost only at boost_n."""
    z_start, v_start, _ = traj.sample(traj.t_start)
    assert math.isclose(z_start, z0, abs_tol=1e-9) and math.isclose(v_start, v0, abs_tol=1e-9)
    z_end, v_end, a_end = traj.sample(traj.t_end)
    assert math.isclose(z_end, z_target, abs_tol=1e-7) and abs(v_end) < 1e-7 and a_end == 0.0
    for prev, nxt in zip(traj.segments, traj.segments[1:]):
        z_prev, v_prev, _ = prev.sample(prev.t_end)
        z_next, v_next, _ = nxt.sample(nxt.t_start)
        assert nxt.t_start == prev.t_end
        # a join is found to ~1e-9 of the segment's travel: a 50 m, 180 s arc from rest joins within 1e-7 m
        span_m = max(1.0, abs(prev.z_end - prev.z_start))
        assert math.isclose(float(z_prev), float(z_next), abs_tol=1e-7 * span_m), (prev, nxt)
        if nxt.kind != "cruise":
            assert math.isclose(float(v_prev), float(v_next), abs_tol=1e-6), (prev, nxt)
    for seg in traj.segments:
        assert thrust.min_n <= seg.thrust_n <= thrust.max_n
        assert seg.kind != "boost" or (seg.thrust_n == pytest.approx(boost_n) and seg.sign == 1)


@pytest.mark.parametrize("continuous", [False, True])
@pytest.mark.parametrize("depth", [0.3, 2.0, 12.0])
def test_a_descent_boosts_then_flies_the_eet_and_stops_at_the_target(boost_setup, depth, continuous):
    vehicle, thrust, _, cfg = boost_setup
    cfg = replace(cfg, continuous=continuous)
    traj = plan(0.0, 0.0, depth, vehicle, thrust, cfg)
    kinds = [s.kind for s in traj.segments]
    assert kinds[0] == "boost" and kinds[-2:] == ["decelerate", "hold"]
    check_shape(traj, 0.0, 0.0, depth, thrust, cfg.boost_n)
    boost = traj.segments[0]
    accel_end = cfg.xi * math.sqrt((thrust.u2_n - vehicle.N) / vehicle.C)
    assert 0.0 < boost.v_end <= accel_end + 1e-12


def test_the_designed_thrust_flown_open_loop_arrives_at_rest_at_the_target(boost_setup):
    """Integrating A z'' + C z'|z'| + N = U numerically, segment by segment, agrees with the closed forms."""
    vehicle, thrust, _, cfg = boost_setup
    traj = plan(0.0, 0.0, 2.0, vehicle, thrust, cfg)
    y = [0.0, 0.0]
    for seg in traj.segments[:-1]:
        def rhs(_t, s, u=seg.thrust_n):
            return [s[1], (u - vehicle.N - vehicle.C * s[1] * abs(s[1])) / vehicle.A]

        sol = solve_ivp(rhs, (seg.t_start, seg.t_end), y, rtol=1e-11, atol=1e-12)
        y = sol.y[:, -1]
        assert y[0] == pytest.approx(seg.z_end, abs=1e-6) and y[1] == pytest.approx(seg.v_end, abs=1e-6)
    assert y[0] == pytest.approx(2.0, abs=1e-6) and abs(y[1]) < 1e-6


def test_at_2_m_it_uses_less_energy_than_the_eet_and_is_within_the_target_of_the_numerical_minimum(boost_setup):
    vehicle, thrust, power, cfg = boost_setup
    boosted = plan(0.0, 0.0, 2.0, vehicle, thrust, cfg)
    plain = plan(0.0, 0.0, 2.0, vehicle, thrust, replace(cfg, kind="eet"))
    e_boost, e_plain = plan_energy_j(boosted, power), plan_energy_j(plain, power)
    assert e_boost < e_plain
    bound = min_energy(2.0, boosted.duration, boosted, vehicle, thrust, power)
    assert bound.max_defect < 1e-6 and bound.arrival_s <= boosted.duration + 1e-9
    assert bound.energy_j <= e_boost * (1.0 + 1e-9)
    assert e_boost / bound.energy_j <= 1.05  # the boost's design target: within 5 % of the minimum energy
    assert e_plain / bound.energy_j > e_boost / bound.energy_j


def test_no_boost_fraction_is_the_plain_eet_and_ascents_are_the_paper_s(boost_setup):
    vehicle, thrust, _, cfg = boost_setup
    eet = replace(cfg, kind="eet")
    for z0, v0, z_target in ((0.0, 0.0, 5.0), (3.0, 0.2, 0.5), (10.0, -0.3, 12.0)):
        assert plan(z0, v0, z_target, vehicle, thrust, replace(cfg, boost_fraction=0.0)).segments == \
            plan(z0, v0, z_target, vehicle, thrust, eet).segments
    assert plan(8.0, 0.0, 1.0, vehicle, thrust, cfg).segments == plan(8.0, 0.0, 1.0, vehicle, thrust, eet).segments


@pytest.mark.parametrize(("change", "match"), [
    ({"boost_n": math.nan}, "boost thrust"),
    ({"boost_n": math.inf}, "boost thrust"),
    ({"boost_n": 5.0}, "must exceed U2"),
    ({"boost_n": 150.0}, "thrust max"),
    ({"boost_fraction": math.nan}, "boost fraction"),
    ({"boost_fraction": -0.1}, "boost fraction"),
    ({"boost_fraction": 1.5}, "boost fraction"),
])
def test_an_infeasible_boost_is_a_plan_error(boost_setup, change, match):
    vehicle, thrust, _, cfg = boost_setup
    with pytest.raises(PlanError, match=match):
        plan(0.0, 0.0, 2.0, vehicle, thrust, replace(cfg, **change))


def test_bad_dive_input_is_a_plan_error(boost_setup):
    vehicle, thrust, _, cfg = boost_setup
    with pytest.raises(PlanError, match="finite"):
        plan(0.0, math.nan, 2.0, vehicle, thrust, cfg)
    with pytest.raises(PlanError, match="outside"):
        plan(0.0, 0.0, cfg.max_depth_m + 1.0, vehicle, thrust, cfg)


@st.composite
def boosted_dives(draw):
    """A random feasible vehicle, U2 above its buoyancy, a boost above U2 within the bounds, and a dive."""
    vehicle = VehicleModel(draw(st.floats(20.0, 300.0)), draw(st.floats(5.0, 200.0)), draw(st.floats(0.5, 30.0)),
                           0.0, 0.0, 0.0, 0.0)
    u2 = vehicle.N + draw(st.floats(0.5, 80.0))
    thrust = ThrustConfig(0.0, u2, -150.0, 150.0)
    cfg = PlannerConfig("eet-boost", draw(st.floats(0.9, 0.999)), draw(st.booleans()), 100.0,
                        u2 + draw(st.floats(0.01, 1.0)) * (thrust.max_n - u2), draw(st.floats(0.0, 1.0)))
    dive = (draw(st.floats(0.0, 100.0)), draw(st.floats(-1.0, 1.0)), draw(st.floats(0.0, 100.0)))
    return vehicle, thrust, cfg, dive


@settings(max_examples=400, deadline=None)
@given(boosted_dives())
def test_any_dive_is_continuous_within_bounds_and_ends_at_rest(d):
    vehicle, thrust, cfg, (z0, v0, z_target) = d
    traj = plan(z0, v0, z_target, vehicle, thrust, cfg)
    check_shape(traj, z0, v0, z_target, thrust, cfg.boost_n)
    z, _, _ = traj.sample(np.linspace(traj.t_start, traj.t_end, 200))
    assert np.all(np.isfinite(z))


@settings(max_examples=100, deadline=None)
@given(depth=st.floats(0.05, 100.0))
def test_from_rest_the_boost_never_costs_more_than_the_eet(boost_setup, depth):
    vehicle, thrust, power, cfg = boost_setup
    boosted = plan(0.0, 0.0, depth, vehicle, thrust, cfg)
    assert boosted.segments[0].kind == "boost"
    assert plan_energy_j(boosted, power) < plan_energy_j(plan(0.0, 0.0, depth, vehicle, thrust,
                                                              replace(cfg, kind="eet")), power)


def test_config_accepts_eet_boost_and_rejects_a_bad_boost(config):
    boosted = config.with_overrides(["planner.kind=eet-boost", "thrust.U2=11.7"]).planner()
    assert boosted.kind == "eet-boost" and boosted.boost_n == config["planner"]["boost_thrust"]
    assert boosted.boost_fraction == config["planner"]["boost_fraction"]
    for overrides, match in ((["planner.kind=eet-boost"], r"needs thrust.U2 < planner.boost_thrust"),
                             (["planner.kind=eet-boost", "thrust.U2=11.7", "planner.boost_thrust=120"], "thrust.max"),
                             (["planner.boost_fraction=1.5"], r"in \[0, 1\]"),
                             (["planner.boost_thrust=.nan"], "finite")):
        with pytest.raises(ConfigError, match=match):
            config.with_overrides(overrides)


def test_the_firmware_parameters_carry_the_boost(boost_setup):
    _, _, _, cfg = boost_setup
    table = ParamTable(param_specs(FirmwareConfig(planner=cfg)))
    assert table.values["EET_PLANNER"] == 2
    assert table.planner() == cfg
    assert table.problem("EET_BOOST_FRAC", 1.5) is not None and table.problem("EET_PLANNER", 3) is not None


def test_a_dive_to_a_goal_it_is_already_at_while_moving_stops_past_it_and_comes_back():
    """Found by hypothesis: from z0 = 0 at 1 m/s to a goal 5e-324 m away, no braking force stops exactly there
    (the coasting formula divides by expm1(0)); the hardest brake stops past it and the plan comes back."""
    vehicle = VehicleModel(20.0, 5.0, 1.0, 0.0, 0.0, 0.0, 0.0)
    thrust = ThrustConfig(0.0, 2.0, -150.0, 150.0)
    cfg = PlannerConfig("eet-boost", 0.9375, False, 100.0, 150.0, 0.0)
    traj = plan(0.0, 1.0, 5e-324, vehicle, thrust, cfg)
    check_shape(traj, 0.0, 1.0, 5e-324, thrust, cfg.boost_n)
    assert traj.segments[0].kind == "brake" and traj.segments[0].thrust_n == thrust.min_n

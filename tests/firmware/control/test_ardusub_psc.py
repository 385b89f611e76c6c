"""ArduSub's depth controller (firmware_sim.control.ardusub_psc): the sqrt controller's closed form, the shaping within
its speed, acceleration and jerk limits, the PIDs' filters and integrators in closed form, the throttle's PWM
through uvsitl's propulsion, and closed loops on the paper's plant that reach their goal and stay there."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_sim.control import ardusub_psc as psc
from firmware_sim.model import ThrustConfig, VehicleModel
from uvsitl.world.plant import PlantParams, integrate
from uvsitl.world.propulsion import PROPULSION, Propulsion, pwm_of_share

DT = 0.0025  # s, SCHED_LOOP_RATE 400
THRUST = ThrustConfig()
ERRORS = st.floats(-50.0, 50.0, allow_nan=False)
GAINS = st.floats(0.1, 10.0)
LIMITS = st.floats(0.05, 10.0)


@settings(deadline=None)  # the first example compiles the kernels
@given(ERRORS, GAINS, LIMITS)
def test_sqrt_controller_is_linear_then_square_root(error, p, limit):
    linear_dist = limit / p ** 2
    if abs(error) <= linear_dist:
        expected = p * error
    else:
        expected = math.copysign(math.sqrt(2.0 * limit * (abs(error) - linear_dist / 2.0)), error)
    assert psc.sqrt_controller(error, p, limit, 0.0) == pytest.approx(expected, rel=1e-12, abs=1e-12)


@settings(deadline=None)
@given(GAINS, LIMITS)
def test_sqrt_controller_is_continuous_in_value_and_slope_where_it_turns(p, limit):
    edge, h = limit / p ** 2, 1e-7 * limit / p ** 2
    below, above = psc.sqrt_controller(edge - h, p, limit, 0.0), psc.sqrt_controller(edge + h, p, limit, 0.0)
    assert above - below == pytest.approx(2.0 * h * p, rel=1e-3)  # slope p on both sides


@settings(deadline=None)
@given(st.floats(-5.0, 5.0, allow_nan=False), GAINS, LIMITS)
def test_inverse_sqrt_controller_undoes_it(rate, p, limit):
    error = psc.inv_sqrt_controller(rate, p, limit)
    assert psc.sqrt_controller(error, p, limit, 0.0) == pytest.approx(rate, rel=1e-9, abs=1e-12)


def test_sqrt_controller_does_not_pass_zero_in_one_step():
    assert psc.sqrt_controller(1e-4, 3.0, 1.0, DT) == pytest.approx(3e-4)       # p e, within e / dt
    assert psc.sqrt_controller(1e-4, 1000.0, 0.0, DT) == pytest.approx(1e-4 / DT)  # p e would pass zero
    assert psc.sqrt_controller(-2.0, 0.0, 1.0, 0.0) == pytest.approx(-2.0)       # no gain: sqrt(2 a |e|)


def fly_shaping(goal_m, limits, seconds):
    """input_pos_vel_accel alone (no controller, no limit flags) from rest at 0 to goal_m (m, up): the desired
    path's position, velocity and acceleration each step."""
    q = psc.PscParams().row()
    x = psc.new_state(q)
    psc.engage(limits, 0.0, 0.0, 0.0, q, x)
    x[psc.STATE.goal_pos] = goal_m
    path = []
    for _ in range(round(seconds / DT)):
        psc.input_pos_vel_accel(DT, x)
        path.append((x[psc.STATE.pos_desired], x[psc.STATE.vel_desired], x[psc.STATE.accel_desired]))
    return np.array(path), x


@pytest.mark.parametrize("goal_m", [-12.0, -0.3, 2.0, 12.0])
def test_shaping_keeps_within_its_speed_acceleration_and_jerk_and_stops_at_the_goal(goal_m):
    limits = psc.GUIDED_LIMITS
    path, x = fly_shaping(goal_m, limits, 25.0)
    pos, vel, acc = path.T
    jerk_max = x[psc.STATE.jerk_max]
    assert jerk_max == pytest.approx(min(50.0, limits.accel_mss * 2 * math.pi * 20.0 / 5.0))  # PSC_ACCZ_FLTE bound
    assert np.all(vel >= -limits.down_mps - 1e-9) and np.all(vel <= limits.up_mps + 1e-9)
    assert np.max(np.abs(acc)) <= limits.accel_mss + 1e-9
    assert np.max(np.abs(np.diff(acc))) <= jerk_max * DT * (1 + 1e-9)
    assert pos[-1] == pytest.approx(goal_m, abs=1e-6) and abs(vel[-1]) < 1e-6 and abs(acc[-1]) < 1e-6
    assert np.max(np.sign(goal_m) * (pos - goal_m)) < 1e-3  # no overshoot of the goal
    cruise = limits.up_mps if goal_m > 0 else limits.down_mps
    if abs(goal_m) > 10.0:
        assert np.max(np.abs(vel)) == pytest.approx(cruise, rel=1e-6)  # a long leg reaches the speed limit


def test_climb_rate_shaping_reaches_the_pilots_rate_within_the_limits():
    q = psc.PscParams().row()
    x = psc.new_state(q)
    psc.engage(psc.ALT_HOLD_LIMITS, 5.0, 0.0, 0.0, q, x)
    vel, acc = [], []
    for _ in range(round(3.0 / DT)):
        psc.input_climb_rate(0.8, DT, x)
        vel.append(x[psc.STATE.vel_desired])
        acc.append(x[psc.STATE.accel_desired])
    assert vel[-1] == pytest.approx(0.8, abs=1e-6)
    assert max(acc) <= psc.ALT_HOLD_LIMITS.accel_mss + 1e-9
    assert np.max(np.abs(np.diff(acc))) <= x[psc.STATE.jerk_max] * DT * (1 + 1e-9)


def fresh_pid(**gains):
    """A PSC row with the acceleration PID's gains given (the rest zero) and a state whose PIDs reset first."""
    fields = {f"accz_{k}": 0.0 for k in psc.PidGains._fields} | {f"velz_{k}": 0.0 for k in psc.PidGains._fields}
    q = psc.PscParams(**(fields | gains)).row()
    return q, psc.new_state(q)


def test_pid_error_filter_and_integrator_follow_their_closed_forms():
    f_hz, kp, ki, e0 = 20.0, 0.5, 0.1, 100.0
    q, x = fresh_pid(accz_p=kp, accz_i=ki, accz_imax=1e9, accz_flte_hz=f_hz)
    s = psc.STATE.accz
    assert psc.pid_update(0.0, 0.0, DT, False, 1e9, q, psc.PSC.accz, x, s) == 0.0  # the reset takes the raw error
    alpha = DT / (DT + 1.0 / (2 * math.pi * f_hz))
    total = 0.0
    for k in range(1, 200):
        out = psc.pid_update(e0, 0.0, DT, False, 1e9, q, psc.PSC.accz, x, s)
        error = e0 * (1.0 - (1.0 - alpha) ** k)
        total += error
        assert x[s + psc.PID_STATE.error] == pytest.approx(error, rel=1e-9)
        assert x[s + psc.PID_STATE.integrator] == pytest.approx(ki * DT * total, rel=1e-9)
        assert out == pytest.approx(kp * error + ki * DT * total, rel=1e-9)


def test_pid_target_and_derivative_filters_follow_their_closed_forms():
    ft, fd, kd, step = 10.0, 5.0, 0.02, 50.0
    q, x = fresh_pid(accz_d=kd, accz_fltt_hz=ft, accz_fltd_hz=fd)
    s = psc.STATE.accz
    psc.pid_update(0.0, 0.0, DT, False, 0.0, q, psc.PSC.accz, x, s)
    at, ad = (DT / (DT + 1.0 / (2 * math.pi * f)) for f in (ft, fd))
    derivative = 0.0
    for k in range(1, 100):
        out = psc.pid_update(step, 0.0, DT, False, 0.0, q, psc.PSC.accz, x, s)
        target = step * (1.0 - (1.0 - at) ** k)  # no error filter: the error is the filtered target
        derivative += ad * (step * at * (1.0 - at) ** (k - 1) / DT - derivative)
        assert x[s + psc.PID_STATE.target] == pytest.approx(target, rel=1e-9)
        assert out == pytest.approx(kd * derivative, rel=1e-9)


def test_pid_integrators_hold_at_a_limit_as_arduPilot_does():
    q, x = fresh_pid(accz_i=1.0, velz_i=1.0, velz_imax=5.0)
    a, v = psc.STATE.accz, psc.STATE.velz
    x[a + psc.PID_STATE.integrator], x[a + psc.PID_STATE.reset] = 2.0, 0.0
    psc.pid_update(10.0, 0.0, DT, True, 100.0, q, psc.PSC.accz, x, a)    # limited: may not grow
    assert x[a + psc.PID_STATE.integrator] == 2.0
    psc.pid_update(-10.0, 0.0, DT, True, 100.0, q, psc.PSC.accz, x, a)   # but may shrink
    assert x[a + psc.PID_STATE.integrator] < 2.0
    psc.pid_basic_update(1.0, 0.0, DT, False, True, q, psc.PSC.velz, x, v)  # positive side limited, positive error
    assert x[v + psc.PID_STATE.integrator] == 0.0
    for _ in range(5000):
        psc.pid_basic_update(1.0, 0.0, DT, True, False, q, psc.PSC.velz, x, v)  # the other side: grows, to IMAX
    assert x[v + psc.PID_STATE.integrator] == pytest.approx(5.0)


@pytest.mark.parametrize("b", [-1.0, -0.5, -0.01, 0.0, 0.3, 1.0])
def test_throttle_gives_arduSubs_pwm_through_uvsitls_propulsion(b):
    assert psc.vertical_pwm_us(b) == 1500.0 - 400.0 * b
    count = 2
    share = psc.thrust_command_n(b, THRUST.max_n, THRUST.min_n) / count
    row = PROPULSION.pack(Propulsion(count, THRUST.max_n / count, THRUST.min_n / count, motor_dead_band_us=0.0))
    assert pwm_of_share.py_func(share, row) == pytest.approx(psc.vertical_pwm_us(b), abs=1e-9)


def test_the_throttle_filter_is_first_order_at_its_cutoff():
    q = psc.PscParams().row()
    x = psc.new_state(q)
    x[psc.STATE.throttle_in] = 0.75
    alpha = DT / (DT + 1.0 / (2 * math.pi * 2.0))
    for k in range(1, 200):
        b = psc.motors_output(DT, q, x)
        assert b == pytest.approx(0.5 * (1.0 - (1.0 - alpha) ** k), rel=1e-9)
    x[psc.STATE.throttle_in] = -3.0
    for _ in range(2000):
        b = psc.motors_output(DT, q, x)
    assert b == -1.0 and x[psc.STATE.limit_lower] == 1.0 and x[psc.STATE.limit_upper] == 0.0


def fly(step, seconds, plant, z=0.0):
    """Fly the paper's plant at 400 Hz with step(z, v, a) -> thrust (N): depths and thrusts each tick."""
    row, state = plant.row, plant.start_state()
    v = a = 0.0
    depths, thrusts = [], []
    for k in range(round(seconds / DT)):
        u = step(z, v, a)
        z, v, a = integrate(k * DT, z, v, u, DT / 5, 5, row, state)
        depths.append(z)
        thrusts.append(u)
    return np.array(depths), np.array(thrusts)


@pytest.mark.parametrize("goal_m", [3.0, 12.0])
def test_a_guided_dive_reaches_its_depth_and_stays(goal_m):
    q = psc.PscParams().row()
    x = psc.new_state(q)
    psc.engage(psc.GUIDED_LIMITS, 0.0, 0.0, 0.0, q, x)
    psc.set_depth_goal(goal_m, x)
    plant = PlantParams.nominal(VehicleModel(), thrust_min_n=THRUST.min_n, thrust_max_n=THRUST.max_n)
    depths, thrusts = fly(lambda z, v, a: psc.guided_step(z, v, a, DT, THRUST.max_n, THRUST.min_n, q, x), 60.0,
                          plant)
    assert np.all(np.isfinite(depths)) and np.max(depths) < goal_m + 1.0
    assert np.all(thrusts <= THRUST.max_n) and np.all(thrusts >= THRUST.min_n)
    settled = depths[-round(10.0 / DT):]
    assert np.max(np.abs(settled - goal_m)) < 0.02
    assert x[psc.STATE.accz_imax] == pytest.approx(500.0)  # raised to the hover throttle in flight


def test_alt_hold_holds_its_depth_against_a_steady_current():
    q = psc.PscParams().row()
    x = psc.new_state(q)
    psc.engage(psc.ALT_HOLD_LIMITS, 5.0, 0.0, 0.0, q, x)
    plant = PlantParams.nominal(VehicleModel(), current_n=-20.0, thrust_min_n=THRUST.min_n,
                                thrust_max_n=THRUST.max_n)
    depths, _ = fly(lambda z, v, a: psc.althold_step(0.0, z, v, a, DT, THRUST.max_n, THRUST.min_n, q, x), 90.0,
                    plant, z=5.0)
    assert np.max(np.abs(depths - 5.0)) < 1.0
    assert np.max(np.abs(depths[-round(10.0 / DT):] - 5.0)) < 0.02  # the acceleration integrator took the force


@settings(deadline=None)
@given(st.floats(-3.0, 3.0), GAINS)
def test_the_stopping_point_is_where_braking_at_the_limits_stops_within_its_reach(v, p):
    q, x = psc.PscParams(posz_p=p).row(), psc.new_state(psc.PscParams().row())
    psc.set_limits(1.5, 2.5, 1.0, q, x)
    stop = psc.stopping_point(4.0, v, q, x)  # m up, from 4 m deep at v m/s down
    assert -4.0 - psc.STOP_DOWN_MAX_M <= stop <= -4.0 + psc.STOP_UP_MAX_M
    rising, reach = -v, stop + 4.0
    assert reach * rising > 0.0 or abs(rising) < 1e-6  # ahead of where it is, the way it moves
    if abs(reach) < min(psc.STOP_UP_MAX_M, psc.STOP_DOWN_MAX_M):
        assert psc.sqrt_controller(reach, p, 1.0, 0.0) == pytest.approx(rising, rel=1e-9, abs=1e-12)


def test_guided_entered_from_manual_holds_its_stopping_point_pushing_down_until_its_integrator_unwinds():
    """MANUAL drives the motors around the attitude controller, so GUIDED's entry initialises the acceleration
    integrator from a throttle of 0: at its first IMAX (0.1 throttle) towards a dive, which the hold then unwinds
    while the vehicle, at rest at the surface, stays near its stopping point."""
    q = psc.PscParams(accz_p=2.0, accz_i=4.0, accz_ff=0.75, jerk_z=8.0).row()
    x = psc.new_state(q)
    plant, state = PlantParams(), PlantParams().start_state()
    x[psc.STATE.throttle_in] = psc.MANUAL_THROTTLE_IN
    psc.engage(psc.GUIDED_LIMITS, 0.5, 0.0, 0.0, q, x)
    x[psc.STATE.throttle_in] = 0.5  # the motors still at MANUAL's neutral
    integrator = psc.STATE.accz + psc.PID_STATE.integrator
    assert x[integrator] == pytest.approx(-q[psc.PSC.accz + psc.PID.imax])
    stop = psc.stopping_point(0.5, 0.0, q, x)
    assert stop == -0.5
    z, v, a, pushes = 0.5, 0.0, 0.0, []
    for k in range(int(4.0 / DT)):
        u = psc.wpnav_hold_step(stop, z, v, a, DT, THRUST.max_n, THRUST.min_n, q, x)
        pushes.append(u)
        z, v, a = integrate(k * DT, z, v, u, DT / 4, 4, plant.row, state)
    assert max(pushes[:40]) > 5.0  # N, down: the integrator's push in the first 0.1 s
    assert abs(z - 0.5) < 0.05 and abs(np.mean(pushes[-400:]) - pushes[-1]) < 1.0  # held, and settled
    assert abs(x[integrator]) < q[psc.PSC.accz + psc.PID.imax]

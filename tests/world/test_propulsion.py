"""The T200s and their battery in the plant: the measured tables at 12 V and 16 V, the ESC's
dead band, the spin-up, saturation, the pack's sag, and the ideal plant left as it was."""

import math

import numpy as np
import pytest

from firmware_sim.control.energy import GRAVITY, T200_CURVES, T200_REVERSE_CURVES
from firmware_sim.control.planner import plan
from firmware_sim.control.thrusters import motor_pwm_us
from tests.support.ground_station import Gcs
from uvsitl.config import load_config
from uvsitl.world.plant import PlantParams, integrate
from uvsitl.world.propulsion import (PLANT_STATE, PROPULSION, Propulsion, battery_current_a,
                               open_circuit_v, propulsion_step, pwm_of_share, start_state, t200_power_w, t200_thrust_n)
from uvsitl.world.build import plant_from_config

DT = 1e-3
VOLTS = {"t200_12v": 12.0, "t200_16v": 16.0}


def thrusters(**kw) -> Propulsion:
    """Two T200s under the default firmware bounds (100 N down, 79.8 N up)."""
    return Propulsion(**{"thrusters": 2, "share_max_n": 50.0, "share_min_n": -39.9, **kw})


def fly(propulsion: Propulsion, command_n: float, steps: int) -> tuple[float, np.ndarray]:
    """The total thrust after steps steps of DT under a constant command, and the state then."""
    x, q = start_state(propulsion), PROPULSION.pack(propulsion)
    thrust = 0.0
    for _ in range(steps):
        thrust = propulsion_step(command_n, DT, x, q)
    return thrust, x


@pytest.mark.parametrize("curve", sorted(VOLTS))
def test_full_throttle_gives_the_tables_last_points_at_their_voltage(curve):
    volts = VOLTS[curve]
    assert t200_thrust_n(1900.0, volts, 25.0) == pytest.approx(T200_CURVES[curve][0][-1] * GRAVITY)
    assert t200_thrust_n(1100.0, volts, 25.0) == pytest.approx(-T200_REVERSE_CURVES[curve][0][-1] * GRAVITY)


@pytest.mark.parametrize("curve", sorted(VOLTS))
def test_the_power_of_a_thrust_is_the_tables_at_their_voltage(curve):
    for tables, sign in ((T200_CURVES, 1.0), (T200_REVERSE_CURVES, -1.0)):
        for kgf, watts in zip(*tables[curve], strict=True):
            assert t200_power_w(sign * kgf * GRAVITY, VOLTS[curve]) == pytest.approx(watts, abs=1e-9)


def test_between_the_tables_the_thrust_follows_the_voltage_linearly():
    low, high = (t200_thrust_n(1900.0, v, 25.0) for v in (12.0, 16.0))
    assert t200_thrust_n(1900.0, 14.0, 25.0) == pytest.approx((low + high) / 2)
    assert t200_thrust_n(1700.0, 14.0, 25.0) < t200_thrust_n(1700.0, 16.0, 25.0)


def test_the_esc_dead_band_gives_nothing_within_25_us_of_neutral():
    for pwm in (1475.0, 1490.0, 1500.0, 1510.0, 1525.0):
        assert t200_thrust_n(pwm, 16.0, 25.0) == 0.0
    assert t200_thrust_n(1526.0, 16.0, 25.0) > 0.0 > t200_thrust_n(1474.0, 16.0, 25.0)
    # ArduSub's linear mixing: 6.25 N of the 100 N range over two thrusters is the dead band's 25 us
    q = PROPULSION.pack(thrusters())
    assert pwm_of_share(3.0, q) < 1525.0 < pwm_of_share(3.2, q)
    assert fly(thrusters(), 6.0, 2000)[0] == 0.0 < fly(thrusters(), 6.5, 2000)[0]


def test_the_motor_output_steps_over_the_dead_band_so_a_small_command_is_not_lost():
    assert motor_pwm_us(0.0, 25.0) == 1500.0
    assert motor_pwm_us(1e-9, 25.0) == pytest.approx(1525.0) and motor_pwm_us(-1e-9, 25.0) == pytest.approx(1475.0)
    assert motor_pwm_us(1.0, 25.0) == 1900.0 and motor_pwm_us(-2.0, 25.0) == 1100.0
    assert motor_pwm_us(0.5, 0.0) == 1700.0  # ArduSub's plain mapping
    hold_n = 6.0  # the paper vehicle's buoyancy, shared by two thrusters: 3 N each, within ArduSub's plain band
    plain, _ = fly(thrusters(spin_up_s=0.0), hold_n, 1)
    stepped, _ = fly(thrusters(spin_up_s=0.0, motor_dead_band_us=25.0), hold_n, 1)
    assert plain == 0.0
    voltage_v = start_state(thrusters())[PLANT_STATE.voltage_v]
    full_n = 2 * t200_thrust_n(1900.0, voltage_v, 25.0)  # full throttle at the step's voltage
    assert stepped == pytest.approx(hold_n / 100.0 * full_n, rel=1e-9)  # proportional to the command, from zero


def test_the_spin_up_reaches_63_percent_at_its_time_constant():
    p = thrusters(resistance_ohm=0.0, spin_up_s=0.2)
    full = 2 * t200_thrust_n(1900.0, 16.8, 25.0)
    assert fly(p, 100.0, 200)[0] == pytest.approx(full * (1.0 - math.exp(-1.0)), rel=1e-3)
    assert fly(p, 100.0, 600)[0] == pytest.approx(full * (1.0 - math.exp(-3.0)), rel=1e-3)
    assert fly(thrusters(spin_up_s=0.0, resistance_ohm=0.0), 100.0, 1)[0] == pytest.approx(full)


def test_a_command_beyond_the_bounds_saturates_at_what_the_thrusters_give():
    p = thrusters(resistance_ohm=0.0, spin_up_s=0.0)
    most, _ = fly(p, 100.0, 5)
    assert fly(p, 500.0, 5)[0] == most and most == pytest.approx(2 * t200_thrust_n(1900.0, 16.8, 25.0), rel=1e-4)
    assert fly(p, -500.0, 5)[0] == fly(p, -79.8, 5)[0] < 0.0


def test_the_open_circuit_voltage_spans_a_4s_pack():
    assert open_circuit_v(1.0, 4.0) == pytest.approx(16.8) and open_circuit_v(0.0, 4.0) == pytest.approx(12.0)
    assert open_circuit_v(0.5, 4.0) < open_circuit_v(0.6, 4.0)


def test_a_constant_power_load_draws_the_current_of_v_equal_voc_less_i_r():
    for power_w, open_v, r in ((400.0, 16.0, 0.04), (500.0, 14.8, 0.1), (15.0, 12.0, 0.0)):
        current = battery_current_a(power_w, open_v, r)
        assert (open_v - current * r) * current == pytest.approx(power_w)
    most_w = 14.8 ** 2 / (4 * 0.1)  # a pack gives at most Voc^2 / 4R, at half its open-circuit voltage
    assert battery_current_a(2 * most_w, 14.8, 0.1) == pytest.approx(14.8 / 0.2)


def test_under_a_steady_thrust_the_pack_sags_by_i_r_and_the_thrust_with_it():
    r = 0.04
    thrust, x = fly(thrusters(resistance_ohm=r), 100.0, 3000)
    state = PLANT_STATE.unpack(x)
    assert state.voltage_v == pytest.approx(open_circuit_v(state.charge, 4.0) - state.current_a * r)
    power = 2 * t200_power_w(state.thrust_each_n, state.voltage_v) + 15.0
    assert state.voltage_v * state.current_a == pytest.approx(power, rel=1e-3)  # the step's power, at last step's voltage
    assert state.current_a > 40.0 and state.voltage_v < 16.8 - 1.5
    stiff, _ = fly(thrusters(resistance_ohm=0.0), 100.0, 3000)
    assert thrust < 0.95 * stiff
    assert x[PLANT_STATE.charge] < 1.0


def test_the_battery_drains_by_the_charge_drawn():
    p = thrusters(capacity_ah=0.5)
    x, q = start_state(p), PROPULSION.pack(p)
    drawn_c = 0.0
    for _ in range(5000):
        propulsion_step(46.0, DT, x, q)
        drawn_c += x[PLANT_STATE.current_a] * DT
    assert (1.0 - x[PLANT_STATE.charge]) * 0.5 * 3600.0 == pytest.approx(drawn_c, rel=1e-9) and drawn_c > 50.0


def test_the_config_gives_the_sitl_thrusters_and_simulate_the_ideal_plant(config):
    ideal, real = plant_from_config(config), plant_from_config(config, ideal_thrusters=False)
    assert ideal.propulsion.thrusters == 0 and real.propulsion.thrusters == config["energy"]["thrusters"]
    assert real.propulsion.share_max_n == config.thrust().max_n / 2 and math.isinf(real.thrust_max_n)
    assert PlantParams.from_row(real.row).row.tobytes() == real.row.tobytes()
    assert load_config(overrides=["thrusters.ideal=true"])["thrusters"]["ideal"] is True


def test_integrate_with_thrusters_carries_their_state_and_the_ideal_plant_ignores_it(config):
    real, ideal = plant_from_config(config, ideal_thrusters=False), plant_from_config(config)
    x = real.start_state()
    z, v, _ = integrate(0.0, 1.0, 0.0, 60.0, DT, 500, real.row, x)
    assert x[PLANT_STATE.thrust_each_n] > 0.0 and x[PLANT_STATE.charge] < 1.0 and v > 0.0
    before = x.copy()
    ideal_run = integrate(0.0, 1.0, 0.0, 60.0, DT, 500, ideal.row, x)
    assert np.array_equal(x, before) and ideal_run[1] > v  # at once the full 60 N: faster than spinning up
    z_step, v_step, _ = integrate(0.0, 1.0, 0.0, 60.0, DT, 250, real.row, y := real.start_state())
    assert integrate(0.25, z_step, v_step, 60.0, DT, 250, real.row, y)[:2] == (z, v)


def test_a_guided_dive_over_udp_arrives_with_the_default_thrusters_on(running, config):
    """A real `uvsitl run` with the shipped defaults (T200s, ESC dead band, spin-up, sagging battery)."""
    assert config["thrusters"]["ideal"] is False
    planned = plan(0.0, 0.0, 6.0, config.vehicle(), config.thrust(), config.planner()).t_end
    with running(speedup=20) as sitl, Gcs(sitl) as gcs:
        gcs.dive(6.0, position_hz=50.0)
        start = gcs.wait("GLOBAL_POSITION_INT").time_boot_ms / 1000.0
        arrived = gcs.wait("GLOBAL_POSITION_INT", lambda m: abs(m.relative_alt / 1000.0 + 6.0) < 0.05,
                           timeout=planned / 5 + 10.0)
        assert arrived.time_boot_ms / 1000.0 - start < planned + 2.0
        hold = [-m.relative_alt / 1000.0 for m in gcs.collect(1.0, ["GLOBAL_POSITION_INT"])]
        assert len(hold) > 20 and max(abs(d - 6.0) for d in hold) < 0.05

"""The thrusters' physical limits: the plant saturates at what the configured T200s give, the
firmware and the config refuse bounds beyond it, and the paper's peak thrust stays reachable."""

import math

import pytest

from firmware_sim.control.energy import GRAVITY, T200_CURVES, T200_REVERSE_CURVES, PowerModel
from firmware_sim.control.thrusters import thrust_limits_n
from tests.support.firmware_rig import Rig
from tests.support.ground_station import Gcs
from uvsitl.config import ConfigError, load_config
from uvsitl.world.plant import PlantParams, acceleration, integrate, rk4_step, with_current
from uvsitl.world.build import plant_from_config

PAPER_PEAK_N = 74.55        # docs/paper.md, Figures reproduced: Plan I with 75 % uncertainty


@pytest.mark.parametrize("curve", sorted(T200_CURVES))
def test_the_limits_are_the_tables_last_points_times_the_thrusters(curve):
    lo, hi = thrust_limits_n(PowerModel(curve=curve, thrusters=3))
    assert hi == pytest.approx(3 * GRAVITY * T200_CURVES[curve][0][-1])
    assert lo == pytest.approx(-3 * GRAVITY * T200_REVERSE_CURVES[curve][0][-1])
    assert -lo < hi                                   # a T200 pushes less in reverse
    assert thrust_limits_n(PowerModel(curve="power_law")) == (-math.inf, math.inf)


def test_the_default_vehicle_reaches_the_papers_peak_thrust(config):
    lo, hi = plant_from_config(config).thrust_min_n, plant_from_config(config).thrust_max_n
    assert hi > PAPER_PEAK_N and config.thrust().max_n <= hi and config.thrust().min_n >= lo


def test_every_plant_kernel_applies_at_most_the_physical_thrust(config):
    p = plant_from_config(config)
    lo, hi, row, x = p.thrust_min_n, p.thrust_max_n, p.row, p.start_state()
    for command, delivered in ((500.0, hi), (-500.0, lo), (30.0, 30.0)):
        assert acceleration(1.0, 2.0, 0.2, command, row) == acceleration(1.0, 2.0, 0.2, delivered, row)
        assert rk4_step(1.0, 2.0, 0.2, command, 1e-3, row) == rk4_step(1.0, 2.0, 0.2, delivered, 1e-3, row)
        assert integrate(1.0, 2.0, 0.2, command, 1e-3, 5, row, x) == integrate(1.0, 2.0, 0.2, delivered, 1e-3, 5,
                                                                              row, x)


def test_a_current_is_not_limited_by_the_thrusters(config):
    p = plant_from_config(config)
    x = p.start_state()
    pushed = integrate(0.0, 2.0, 0.0, 500.0, 1e-3, 5, with_current(p.row, 50.0), x)
    assert pushed == integrate(0.0, 2.0, 0.0, p.thrust_max_n + 50.0, 1e-3, 5, PlantParams.nominal(
        config.vehicle()).row, x)


@pytest.mark.parametrize("overrides, key, text", [
    (["thrust.max=150"], "max", "thrust.max 150 N above the thrusters' 103.0 N (2 x t200_16v)"),
    (["thrust.min=-100"], "min", "thrust.min -100 N below the thrusters' -79.8 N (2 x t200_16v in reverse)"),
    (["energy.curve=t200_12v"], "max", "thrust.max 100 N above the thrusters' 72.8 N (2 x t200_12v)"),
])
def test_config_bounds_beyond_the_thrusters_are_a_one_line_error(overrides, key, text):
    with pytest.raises(ConfigError) as err:
        load_config(overrides=overrides)
    assert text in str(err.value) and "\n" not in str(err.value)


def test_more_thrusters_allow_more_thrust():
    lo, hi = thrust_limits_n(load_config(overrides=["energy.thrusters=4", "thrust.max=150"]).power())
    assert hi > 150.0


def test_param_set_beyond_the_thrusters_is_refused_naming_the_limit():
    rig = Rig()
    lo, hi = thrust_limits_n(rig.config.power)
    rig.set_param("THR_MAX", 150.0)
    rig.set_param("THR_MIN", -100.0)
    assert rig.ap.param_values()["THR_MAX"] <= hi and rig.ap.param_values()["THR_MIN"] >= lo
    assert f"THR_MAX 150 N above the thrusters' {hi:.1f} N" in rig.texts()
    assert f"THR_MIN -100 N below the thrusters' {lo:.1f} N" in rig.texts()


def test_param_set_thr_max_150_over_mavlink_keeps_it_within_the_thrusters(running):
    _, hi = thrust_limits_n(PowerModel())
    with running() as sitl, Gcs(sitl) as gcs:
        assert gcs.set_param("THR_MAX", 150.0) <= hi
        text = f"THR_MAX 150 N above the thrusters' {hi:.1f} N"
        if text not in gcs.texts:                   # it may have come before the PARAM_VALUE
            gcs.wait("STATUSTEXT", lambda m: m.text == text)

"""Depth from pressure; the alpha-beta velocity filter the firmware uses with pressure alone; the inertial
filter it uses when the reading has an accelerometer."""

import random
import statistics

import pytest

from firmware_sim.estimation.depth_estimate import INERTIAL, DepthEstimator, DepthSensorConfig, depth_from_pressure

CFG = DepthSensorConfig()
RHO_G = CFG.water_density_kgm3 * CFG.gravity_mps2


def pressure(depth_m: float) -> float:
    return CFG.surface_pressure_pa + RHO_G * depth_m


def test_pressure_converts_to_depth_with_the_configured_hydrostatics():
    assert depth_from_pressure(CFG.surface_pressure_pa, CFG) == 0.0
    assert depth_from_pressure(pressure(12.0), CFG) == pytest.approx(12.0)
    salty = DepthSensorConfig(water_density_kgm3=1025.0)
    assert depth_from_pressure(pressure(10.0), salty) == pytest.approx(10.0 * 1000.0 / 1025.0)


def test_the_filter_tracks_a_noisy_descent_and_estimates_its_velocity():
    rng = random.Random(3)
    est = DepthEstimator(CFG)
    rate, speed, noise_pa = 400, 0.5, 100.0          # 100 Pa is about 1 cm of water
    depth_errors, raw_errors, speeds = [], [], []
    for k in range(rate * 10):
        t = k / rate
        true = 1.0 + speed * t
        reading = pressure(true) + rng.gauss(0.0, noise_pa)
        est.update(t, reading, None)
        if t > 5.0:
            depth_errors.append(est.depth_m - true)
            raw_errors.append(depth_from_pressure(reading, CFG) - true)
            speeds.append(est.velocity_mps)
    assert abs(statistics.mean(speeds) - speed) < 0.01
    assert statistics.pstdev(speeds) < 0.05
    assert abs(statistics.mean(depth_errors)) < 0.005
    assert statistics.pstdev(depth_errors) < 0.5 * statistics.pstdev(raw_errors)


def test_a_perfect_velocity_is_used_as_given_and_stale_readings_hold_the_estimate():
    est = DepthEstimator(CFG)
    est.update(0.0, pressure(2.0), 0.3)
    est.update(0.01, pressure(2.003), 0.3)
    assert est.depth_m == pytest.approx(2.003) and est.velocity_mps == 0.3
    est.hold(0.02)
    assert est.depth_m == pytest.approx(2.003)
    est.update(0.03, pressure(2.009), 0.3)
    assert est.depth_m == pytest.approx(2.009)


def test_the_estimator_uses_the_accelerometer_when_the_reading_has_one():
    est = DepthEstimator(DepthSensorConfig(inertial_tc_s=1.0))
    est.update(0.0, 101325.0, None, 0.0, 0.0)
    assert est.source == INERTIAL
    est.update(0.0025, 101325.0, None, 1.0, 0.0)  # the same sample: only the accelerometer moves the estimate
    assert est.velocity_mps == pytest.approx(0.0025) and est.depth_m == pytest.approx(0.5 * 0.0025 ** 2)


def test_through_a_pressure_dropout_the_inertial_estimate_dead_reckons_on_the_accelerometer():
    """AP_InertialNav integrates the accelerometer whether or not a baro sample came: a descent at 0.5 m/s
    dropping out for 1 s goes on in the estimate (the learnt bias cancelled), then the sensor's return is fused."""
    est = DepthEstimator(DepthSensorConfig(inertial_tc_s=1.0))
    rate, speed, bias = 400, 0.5, 0.03
    for k in range(rate * 20):  # 20 TC: the correction has learnt the bias
        t = k / rate
        est.update(t, pressure(speed * t), None, bias, t)
    t_out, depth_out, velocity_out = t, est.depth_m, est.velocity_mps
    for k in range(1, rate + 1):
        est.hold(t_out + k / rate, bias)
    assert est.source == INERTIAL
    assert est.velocity_mps == pytest.approx(velocity_out, abs=1e-3)
    assert est.depth_m == pytest.approx(depth_out + speed * 1.0, abs=1e-3)
    unlearnt = DepthEstimator(DepthSensorConfig(inertial_tc_s=1.0))
    unlearnt.update(0.0, pressure(0.0), None, bias, 0.0)
    for k in range(1, rate + 1):
        unlearnt.hold(k / rate, bias)
    assert unlearnt.depth_m == pytest.approx(bias / 2.0, rel=0.01)  # an unlearnt bias drifts as b t^2 / 2
    est.update(t_out + 1.0 + 1.0 / rate, pressure(speed * (t_out + 1.0)), None, bias, t_out + 1.0)
    assert est.depth_m == pytest.approx(speed * (t_out + 1.0), abs=2e-3)


def test_without_an_accelerometer_a_dropout_holds_the_estimate():
    est = DepthEstimator(CFG)
    est.update(0.0, pressure(2.0), None)
    est.update(0.01, pressure(2.01), None)
    depth, velocity = est.depth_m, est.velocity_mps
    est.hold(0.02, 0.5)  # an alpha-beta estimate has no inertial prediction to run
    assert (est.depth_m, est.velocity_mps) == (depth, velocity)

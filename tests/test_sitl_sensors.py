"""The depth sensor: hydrostatic pressure, noise only when asked for, velocity withheld when noisy."""

import statistics

import pytest

from uvsitl.sensors import DepthSensor, DepthSensorModel, pressure_pa


def test_pressure_is_hydrostatic(config):
    model = DepthSensorModel.from_section(config["sensors"])
    assert pressure_pa(0.0, model) == model.atmosphere_pa
    assert pressure_pa(10.0, model) == pytest.approx(model.atmosphere_pa + 1000.0 * 9.80665 * 10.0)
    assert pressure_pa(-1.0, model) == model.atmosphere_pa


def test_without_noise_the_reading_is_exact_and_carries_the_velocity(config):
    sensor = DepthSensor(DepthSensorModel.from_section(config["sensors"]))
    reading = sensor.read(1.5, 12.0, 0.3)
    assert reading.time_s == 1.5 and reading.velocity_mps == 0.3 and reading.depth_healthy
    assert reading.pressure_pa == pressure_pa(12.0, sensor.model)
    assert reading.temperature_c == config["sensors"]["temperature_c"]


def test_noise_has_the_configured_spread_is_reproducible_and_hides_the_velocity():
    model = DepthSensorModel(pressure_noise_pa=100.0, seed=3)
    readings = [DepthSensor(model).read(0.0, 5.0, 0.2) for _ in range(2)]
    assert readings[0] == readings[1]
    sensor = DepthSensor(model)
    samples = [sensor.read(i * 0.0025, 5.0, 0.2) for i in range(4000)]
    assert all(s.velocity_mps is None for s in samples)
    errors = [s.pressure_pa - pressure_pa(5.0, model) for s in samples]
    assert abs(statistics.fmean(errors)) < 10.0
    assert 90.0 < statistics.stdev(errors) < 110.0

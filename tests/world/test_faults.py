"""uvsitl.world.faults: the pure mapping from SIM_* values to plant and sensor faults, and its cheap re-reading."""

from __future__ import annotations

import math

import pytest

from firmware_sim.autopilot import Autopilot
from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.vehicle.readings import SensorReading
from uvsitl.world.faults import FaultInjector, FaultSettings, external_force_n, faulty_reading, settings_from_params
from uvsitl.world.sensors import DepthSensor, DepthSensorModel

PA_PER_M = 1000.0 * 9.80665
VEHICLE_N = FirmwareConfig().vehicle.N  # N, the configured net buoyancy: SIM_BUOYANCY's default


def defaults() -> dict[str, float]:
    return Autopilot(FirmwareConfig()).param_values()


@pytest.mark.parametrize(("mask", "mul", "thrusters", "factor"), [
    (0, 0.3, 2, 1.0), (1, 0.3, 2, 0.65), (2, 0.0, 2, 0.5), (3, 0.3, 2, 0.3), (3, 0.0, 2, 0.0), (5, 0.5, 4, 0.75),
])
def test_engine_fail_scales_the_masked_share_of_the_thrust(mask, mul, thrusters, factor):
    p = {**defaults(), "SIM_ENGINE_FAIL": mask, "SIM_ENGINE_MUL": mul}
    assert settings_from_params(p, thrusters, VEHICLE_N).thrust_factor == pytest.approx(factor)


def test_defaults_are_fault_free():
    f = settings_from_params(defaults(), 2, VEHICLE_N)
    assert f == FaultSettings() and not f.moves_plant and not f.touches_sensor


def test_sim_buoyancy_is_the_net_buoyancy_so_its_change_is_against_the_configured_n():
    """ArduPilot's SIM_BUOYANCY is the whole net buoyancy (SIM_Submarine.cpp): its default is vehicle.N, no
    change; 4.5 N below it is a vehicle 4.5 N heavier, a steady 4.5 N down; a payload released adds its weight."""
    assert defaults()["SIM_BUOYANCY"] == VEHICLE_N
    p = {**defaults(), "SIM_BUOYANCY": VEHICLE_N - 4.5}
    assert settings_from_params(p, 2, VEHICLE_N).buoyancy_n == pytest.approx(-4.5)
    assert external_force_n(0.0, 10.0, settings_from_params(p, 2, VEHICLE_N)) == pytest.approx(14.5)
    assert settings_from_params(p, 2, VEHICLE_N, released_n=4.5).buoyancy_n == pytest.approx(0.0)


def test_the_force_is_delivered_thrust_plus_steady_current_plus_gust():
    f = FaultSettings(thrust_factor=0.5, current_n=3.0, gust_n=2.0, gust_period_s=8.0)
    assert external_force_n(0.0, 40.0, f) == pytest.approx(23.0)
    assert external_force_n(2.0, 40.0, f) == pytest.approx(25.0)       # a quarter period: gust at its peak
    assert external_force_n(6.0, 40.0, f) == pytest.approx(21.0)


def test_glitch_is_a_height_so_the_depth_reads_shallower():
    p = {**defaults(), "SIM_BARO_GLITCH": 0.4}
    f = settings_from_params(p, 2, VEHICLE_N)
    true = SensorReading(1.0, 101325.0 + PA_PER_M * 5.0, 15.0, 0.1)
    out = faulty_reading(true, true, f, PA_PER_M, 0.0)
    assert (out.pressure_pa - 101325.0) / PA_PER_M == pytest.approx(4.6)
    assert out.velocity_mps == 0.1 and out.depth_healthy


def test_dropout_and_freeze_repeat_the_held_reading():
    held = SensorReading(1.0, 150000.0, 15.0, 0.2)
    true = SensorReading(2.0, 160000.0, 15.0, 0.3)
    dropped = faulty_reading(true, held, FaultSettings(dropout=True), PA_PER_M, 0.0)
    frozen = faulty_reading(true, held, FaultSettings(freeze=True, leak=True), PA_PER_M, 0.0)
    assert (dropped.time_s, dropped.pressure_pa, dropped.depth_healthy) == (2.0, 150000.0, False)
    assert (frozen.pressure_pa, frozen.velocity_mps, frozen.depth_healthy, frozen.leak) == (150000.0, None, True, True)


def test_noise_withholds_the_perfect_velocity():
    true = SensorReading(1.0, 150000.0, 15.0, 0.2)
    out = faulty_reading(true, true, FaultSettings(noise_m=0.1), PA_PER_M, 0.05)
    assert out.velocity_mps is None and out.pressure_pa == pytest.approx(150000.0 + 0.05 * PA_PER_M)


class CountingParams:
    """A parameter source that counts how often the full table is read."""

    def __init__(self) -> None:
        self.values, self.version, self.reads = defaults(), 0, 0

    def params_version(self) -> int:
        return self.version

    def param_values(self) -> dict[str, float]:
        self.reads += 1
        return dict(self.values)


def test_the_injector_rereads_the_table_only_when_its_version_moves():
    source = CountingParams()
    injector = FaultInjector(DepthSensor(DepthSensorModel()), source, 2, VEHICLE_N)
    for k in range(100):
        injector.read(k * 0.01, 2.0, 0.0)
        assert injector.force_n(10.0, k * 0.01) == 10.0
    assert source.reads == 1
    source.values["SIM_CUR_N"], source.version = 4.0, 1
    assert injector.force_n(10.0, 1.0) == 10.0  # the force follows the reading its thrust was commanded from
    injector.read(1.0, 2.0, 0.0)
    assert injector.force_n(10.0, 1.0) == 14.0 and source.reads == 2


def test_a_freeze_holds_the_last_delivered_reading_until_released():
    source = CountingParams()
    injector = FaultInjector(DepthSensor(DepthSensorModel()), source, 2, VEHICLE_N)
    before = injector.read(0.0, 2.0, 0.0)
    source.values["SIM_BARO_FREEZE"], source.version = 1, 1
    stuck = [injector.read(0.01 * k, 2.0 + k, 1.0).pressure_pa for k in range(1, 5)]
    assert stuck == [before.pressure_pa] * 4
    source.values["SIM_BARO_FREEZE"], source.version = 0, 2
    assert math.isclose(injector.read(1.0, 7.0, 0.0).pressure_pa, 101325.0 + PA_PER_M * 7.0)


@pytest.mark.parametrize("ideal", [True, False], ids=["ideal sensor", "realistic sensor"])
def test_a_freeze_after_a_compiled_span_holds_the_spans_last_reading(ideal):
    """A span's last tick is not read by the injector (hold_after_span): a freeze that starts at the next read
    holds what that read would have given, the read made then; a span before it that no fault followed is
    never read."""
    model = DepthSensorModel(ideal=ideal)
    source, sensor = CountingParams(), DepthSensor(model)
    injector = FaultInjector(sensor, source, 2, VEHICLE_N)
    injector.read(0.0, 2.0, 0.0)
    injector.hold_after_span(0.5, 2.5, 0.1, 0.02)  # a span the next one made void (no read in between)
    injector.hold_after_span(1.0, 3.0, 0.2, 0.05)
    expected = DepthSensor(model).read(1.0, 3.0, 0.2, 0.05).pressure_pa
    source.values["SIM_BARO_FREEZE"], source.version = 1, 1
    assert [injector.read(1.0 + 0.0025 * k, 3.0 + k, 0.2).pressure_pa for k in range(1, 4)] == [expected] * 3

"""The depth sensor: hydrostatic pressure; the ideal sensor exact with the true velocity; realistic by default,
and a real unpaced SITL dive on it reports the depth its pressure samples say."""

import math
import socket
import statistics
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.ground_station import POSITION_MASK
from uvsitl.world.sensors import DepthSensor, DepthSensorModel, pressure_pa


def command(cmd: int, *params: float):
    p = [float(x) for x in params] + [0.0] * (7 - len(params))
    return mavlink2.MAVLink_command_long_message(1, 1, cmd, 0, *p)


def test_pressure_is_hydrostatic(config):
    model = DepthSensorModel.from_section(config["sensors"], 400)
    assert pressure_pa(0.0, model) == model.atmosphere_pa
    assert pressure_pa(10.0, model) == pytest.approx(model.atmosphere_pa + 1000.0 * 9.80665 * 10.0)
    assert pressure_pa(-1.0, model) == model.atmosphere_pa


def test_the_ideal_sensor_is_exact_and_carries_the_velocity(config):
    sensor = DepthSensor(DepthSensorModel.from_section(config.with_overrides(["sensors.ideal=true"])["sensors"], 400))
    reading = sensor.read(1.5, 12.0, 0.3, 0.7)
    assert reading.time_s == 1.5 and reading.velocity_mps == 0.3 and reading.depth_healthy
    assert reading.pressure_pa == pressure_pa(12.0, sensor.model)
    assert reading.accel_mps2 is None and reading.pressure_time_s is None
    assert reading.temperature_c == config["sensors"]["temperature_c"]


def test_the_shipped_sensors_are_realistic(config):
    """`uvsitl run` flies the Bar30 and the accelerometer by default: no perfect velocity reaches the firmware."""
    sensor = DepthSensor(DepthSensorModel.from_section(config["sensors"], 400))
    reading = sensor.read(1.5, 12.0, 0.3, 0.7)
    assert not sensor.model.ideal and reading.velocity_mps is None and reading.accel_mps2 is not None


def test_a_12_m_dive_at_speedup_max_with_the_default_sensors_reports_the_depth_the_pressure_says(running, config,
                                                                                                tmp_path):
    """A real `uvsitl run --speedup max` on the shipped (realistic) sensors flies a GUIDED 12 m dive; its tlog
    says afterwards what the vehicle reported. While it holds, the reported depth (GLOBAL_POSITION_INT, the
    estimate) agrees with the mean of the Bar30's samples (SCALED_PRESSURE2, unbiased: the truth within
    0.6 cm / sqrt(n)) and with the goal. Commands are sent without waiting for replies (repeating them changes
    nothing), so no station has to decode the flood; the test then waits for the run to end at its --duration."""
    tlog = tmp_path / "dive.tlog"
    packer = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    lat, lon, *_ = config["position"]["home"]          # the vehicle's own place, where ArduSub flies a target
    commands = [command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1), command(mavlink2.MAV_CMD_DO_SET_MODE, 1, 4),
                mavlink2.MAVLink_set_position_target_global_int_message(
                    0, 1, 1, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, POSITION_MASK, round(lat * 1e7),
                    round(lon * 1e7), -12.0, 0, 0, 0, 0, 0, 0, 0, 0)]
    with running("--speedup", "max", "--set", "failsafe.gcs_enable=0", "--duration", "3000", tlog=tlog) as sitl:
        host, _, port = sitl.ready["mavlink"].partition(":")[2].rpartition(":")
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as station:
            for _ in range(3):
                for msg in commands:
                    station.sendto(msg.pack(packer), (host, int(port)))
                time.sleep(0.05)
        assert sitl.wait() == 0  # the run ends by itself, at its --duration
    log = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    plan_arrival_s, estimates, pressures, last_ms = None, [], [], 0
    while (m := log.recv_match(type=["STATUSTEXT", "GLOBAL_POSITION_INT", "SCALED_PRESSURE2"])) is not None:
        last_ms = getattr(m, "time_boot_ms", last_ms)
        if m.get_type() == "STATUSTEXT":
            if m.text.startswith("Plan 12.00 m"):
                plan_arrival_s = float(m.text.rsplit("t=", 1)[1])
        elif plan_arrival_s is not None and m.time_boot_ms / 1000.0 > plan_arrival_s + 10.0:
            if m.get_type() == "GLOBAL_POSITION_INT":
                estimates.append(-m.relative_alt / 1000.0)
            else:
                pressures.append((m.press_abs * 100.0 - 101325.0) / (1000.0 * 9.80665))
    assert last_ms >= 2_999_000  # the tlog holds the whole run, to its 3000 s
    assert plan_arrival_s is not None and plan_arrival_s < 2000.0
    assert len(estimates) > 1000 and len(pressures) > 1000
    truth_m = statistics.fmean(pressures)
    sensors = config["sensors"]
    bar30_m = (math.hypot(sensors["pressure_noise_pa"], sensors["pressure_step_pa"] / math.sqrt(12.0))
               / (1000.0 * 9.80665))  # 5.8 mm: the noise and the 0.1 mbar steps
    assert statistics.pstdev(pressures) == pytest.approx(bar30_m, rel=0.2)  # the Bar30's noise, as configured
    assert statistics.pstdev(estimates) == pytest.approx(0.0012, rel=0.3)  # the estimate's (docs/sitl.md)
    assert abs(truth_m - 12.0) < 0.01
    assert abs(statistics.fmean(estimates) - truth_m) < 0.002
    assert max(abs(d - truth_m) for d in estimates) < 0.01  # mm ticks of relative_alt, the estimate's own noise
